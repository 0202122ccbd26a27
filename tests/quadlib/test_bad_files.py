"""GIVEN a corpus of broken files made from every shipped one (binary, cut short, each value
at every depth replaced by null, text, lists, NaN, inf, huge numbers, booleans, each key
deleted, an unknown key added at every level) THEN every loader — missions in YAML, .plan
and .waypoints, vehicles, gains, search bounds — either loads the file or refuses it with
one line naming the file: never another exception (a traceback for the user)."""
from __future__ import annotations

import copy
import json
import math
import random
import subprocess
import sys

import pytest
import yaml

from fc.control.gains import load_gains
from gcs import missionfile
from gcs.campaign import load_bounds
from quadlib.config import ConfigError
from quadlib.params import CONTROLLERS
from quadlib.vehicle import DEFAULT_VEHICLE, load_vehicle
from tests.paths import FIGURE8, ROOT

BAD_VALUES = [None, "text", "", [], {}, [1, 2, 3], math.nan, math.inf, -math.inf, -1e308, True, 10 ** 400, -7]


def paths(tree, prefix=()):
    """Every key path into nested dicts and lists (lists: their first three entries)."""
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield prefix + (k,)
            yield from paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree[:3]):
            yield prefix + (i,)
            yield from paths(v, prefix + (i,))


def variants(tree):
    """Broken copies of a parsed file: each value replaced, each key deleted, unknown keys added."""
    for p in paths(tree):
        for bad in BAD_VALUES:
            t = copy.deepcopy(tree)
            node = t
            for k in p[:-1]:
                node = node[k]
            node[p[-1]] = bad
            yield t
        t = copy.deepcopy(tree)
        node = t
        for k in p[:-1]:
            node = node[k]
        del node[p[-1]]
        yield t
        if isinstance(node, dict):
            t = copy.deepcopy(tree)
            node = t
            for k in p[:-1]:
                node = node[k]
            node["zz_typo"] = 1.0
            yield t
    for bad in BAD_VALUES:
        yield bad


def raw_variants(text: str, seed: int):
    rng = random.Random(seed)
    yield bytes(rng.randrange(256) for _ in range(400))
    yield b"\xff\xfe" + text.encode()[:100]
    yield b""
    for cut in (1, len(text) // 3, len(text) // 2, len(text) - 2):
        yield text[:cut].encode()


class Corpus:
    """Writes each case to a file with the right suffix and records what the loader did."""

    def __init__(self, tmp_path, suffix):
        self.dir, self.suffix, self.n = tmp_path, suffix, 0
        self.loaded = self.refused = 0
        self.crashes: list[str] = []

    def run(self, loader, content):
        self.n += 1
        path = self.dir / f"case{self.n}{self.suffix}"
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        try:
            loader(path)
            self.loaded += 1
        except ConfigError as exc:
            msg = str(exc)
            if "\n" in msg or not msg.startswith(str(path)):
                self.crashes.append(f"case {self.n}: a refusal that does not name the file in one line: {msg!r}")
            self.refused += 1
        except Exception as exc:  # noqa: BLE001 — the point: any other exception is a defect
            self.crashes.append(f"case {self.n} ({path.read_bytes()[:80]!r}...): {type(exc).__name__}: {exc}")

    def check(self, at_least: int):
        assert self.crashes == [], f"{len(self.crashes)} of {self.n} broken files crashed the loader: {self.crashes[:5]}"
        assert self.n >= at_least and self.refused > 0


def yaml_corpus(tmp_path, source, loader, at_least):
    text = source.read_text()
    c = Corpus(tmp_path, ".yaml")
    for v in variants(yaml.safe_load(text)):
        c.run(loader, yaml.safe_dump(v, allow_unicode=True) if not isinstance(v, bytes) else v)
    for raw in raw_variants(text, 1):
        c.run(loader, raw)
    c.check(at_least)
    return c


def test_mission_yaml_corpus(tmp_path):
    yaml_corpus(tmp_path, FIGURE8, missionfile.load, 150)


def test_vehicle_file_corpus(tmp_path):
    yaml_corpus(tmp_path, DEFAULT_VEHICLE, load_vehicle, 200)


@pytest.mark.parametrize("law", CONTROLLERS)
def test_gains_file_corpus(tmp_path, law):
    yaml_corpus(tmp_path, ROOT / "fc" / "gains" / f"{law}.yaml", lambda p: load_gains(law, p), 100)


@pytest.mark.parametrize("law", CONTROLLERS)
def test_bounds_file_corpus(tmp_path, law):
    yaml_corpus(tmp_path, ROOT / "gcs" / "bounds" / f"{law}.yaml", lambda p: load_bounds(law, p), 80)


def test_plan_corpus(tmp_path):
    good = tmp_path / "good.plan"
    missionfile.export_plan(missionfile.load(FIGURE8), good)
    text = good.read_text()
    tree = json.loads(text)
    tree["mission"]["items"] = tree["mission"]["items"][:3] + tree["mission"]["items"][-1:]
    c = Corpus(tmp_path, ".plan")
    for v in variants(tree):
        c.run(missionfile.load, json.dumps(v))
    for raw in raw_variants(text, 2):
        c.run(missionfile.load, raw)
    c.check(400)


def test_waypoints_corpus(tmp_path):
    good = tmp_path / "good.waypoints"
    missionfile.export_waypoints(missionfile.load(FIGURE8), good)
    lines = good.read_text().splitlines()[:5]
    c = Corpus(tmp_path, ".waypoints")
    for n in range(len(lines)):
        fields = lines[n].split("\t")
        for j in range(len(fields)):
            for bad in ("nan", "inf", "-inf", "x", "", "1e400", "-1", "3.5", "99999999999999999999"):
                f = list(fields)
                f[j] = bad
                c.run(missionfile.load, "\n".join(lines[:n] + ["\t".join(f)] + lines[n + 1:]) + "\n")
        c.run(missionfile.load, "\n".join(lines[:n] + [lines[n] + "\t1"] + lines[n + 1:]))
        c.run(missionfile.load, "\n".join(lines[:n] + lines[n + 1:]))
    for raw in raw_variants("\n".join(lines), 3):
        c.run(missionfile.load, raw)
    c.check(300)


@pytest.mark.parametrize("argv", [
    ("gcs", "fly", "BAD.yaml"), ("gcs", "fly", "BAD.plan"), ("gcs", "fly", "BAD.waypoints"),
    ("gcs", "export", "BAD.yaml", "--format", "plan", "-o", "OUT.plan"),
    ("gcs", "fly", str(FIGURE8), "--controller", "pid", "--gains", "BAD.yaml"),
    ("gcs", "tune", "--controller", "pid", "--bounds", "BAD.yaml", "--out", "OUT"),
    ("sitl", "--vehicle", "BAD.yaml"), ("fc", "--gains", "BAD.yaml"),
])
def test_a_binary_file_on_the_command_line_gets_one_line_and_status_2(tmp_path, argv):
    rng = random.Random(4)
    bad = b"\xff" + bytes(rng.randrange(256) for _ in range(300))
    args = []
    for a in argv[1:]:
        if a.startswith("BAD"):
            (tmp_path / a).write_bytes(bad)
            a = str(tmp_path / a)
        elif a.startswith("OUT"):
            a = str(tmp_path / a)
        args.append(a)
    r = subprocess.run([sys.executable, "-m", argv[0], *args], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "not a text file" in r.stderr and "Traceback" not in r.stderr
