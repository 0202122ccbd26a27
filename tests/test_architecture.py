"""GIVEN the source tree THEN the house stands as the README draws it, read from every
import statement (function-level ones too): the three processes share only MAVLink and
quadlib (gcs/ never imports fc/, sitl/ or harness/; sitl/ and fc/ never each other), the
control laws have no I/O and no NED, quadlib imports none of them, and no module imports
itself round a circle. harness/ alone may see everything."""
from __future__ import annotations

import ast

import pytest

from tests.paths import ROOT

PACKAGES = ("quadlib", "sitl", "fc", "gcs", "harness")


def module_name(path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imports() -> dict[str, set[str]]:
    """{module: the project modules it imports} for every .py file of the packages;
    ``from a.b import c`` counts as importing a.b.c when that is a module, else a.b."""
    files = {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}
    graph = {}
    for name, path in files.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                for a in node.names:
                    sub = f"{node.module}.{a.name}"
                    found.add(sub if sub in files else node.module)
        graph[name] = {m for m in found if m in files and m != name}
    return graph


GRAPH = imports()


@pytest.mark.parametrize("pkg, forbidden", [
    ("gcs", ("fc", "sitl", "harness")),
    ("sitl", ("fc", "gcs", "harness")),
    ("fc", ("sitl", "gcs", "harness")),
    ("quadlib", ("fc", "sitl", "gcs", "harness")),
])
def test_processes_share_only_quadlib(pkg, forbidden):
    bad = sorted(f"{m} imports {t}" for m, ts in GRAPH.items() if m.split(".")[0] == pkg
                 for t in ts if t.split(".")[0] in forbidden)
    assert bad == []


def test_the_control_laws_have_no_io_and_no_ned():
    bad = []
    for path in sorted((ROOT / "fc" / "control").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            bad += [f"{path.name} imports {n}" for n in names
                    if n.split(".")[0] in ("socket", "pymavlink", "select", "time") or n in (
                        "quadlib.frames", "quadlib.simlink", "fc.vehicle_state")]
    assert bad == []


def test_no_import_circles():
    cycles = []
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for t in sorted(GRAPH[m]):
            if state.get(t) == 1:
                cycles.append(" → ".join(path[path.index(t):] + [t]))
            elif t not in state:
                visit(t, path + [t])
        state[m] = 2
    for m in sorted(GRAPH):
        if m not in state:
            visit(m, [m])
    assert cycles == []
