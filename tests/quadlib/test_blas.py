"""GIVEN numpy's and scipy's bundled OpenBLAS, which choose their kernels by the CPU (SkylakeX's
on an AVX-512 CPU, Haswell's on an AVX2 one, rounding differently), and numpy's own loops,
which take AVX-512 code on an AVX-512 CPU WHEN a quadtune process starts — the FC, the
simulator, the ground station, the in-process loop, or this suite — THEN every OpenBLAS it
loads runs the Haswell kernels (read from the library itself, its get_corename) and no numpy
float64 loop runs AVX-512 code (numpy's own introspection), where the CPU can run them; a
user's own setting stands; numpy imported before quadtune is left to the CPU's choice (too
late to ask); and a fork server serves only askers with its own setting. Each OpenBLAS runs
one thread, on any CPU: a threaded one's helper spun 0.1 s of CPU after each flight's reset,
on the CPU the other pair of a campaign flies on. The bits themselves
are checked by tests/results/test_committed_campaigns.py, which failed on an AVX-512 machine
before the pin (SMC seed 1: 0.8448925115768747 against the recorded 0.8448925358528901).

On a CPU without AVX2 and FMA nothing is asked: the tests of what a process loads then check
that nothing was (a skip would fail the suite, tests/conftest.py)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from quadlib import blas, forkserver
from tests.paths import ROOT

FLAGS = blas.cpu_flags()
CAN_PIN = blas.NEEDS <= FLAGS
AVX512 = CAN_PIN and "avx512f" in FLAGS
ASKED = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "OPENBLAS_NUM_THREADS")

REPORT = """
import json, os
from numpy.lib.introspect import opt_func_info
from quadlib.blas import cores, threads
loops = {f: next(iter(sig.values()))["current"] for f, sig in opt_func_info(signature="float64").items() if sig}
print(json.dumps({"cores": cores(), "threads": threads(), "tasks": len(os.listdir("/proc/self/task")),
                  "loops": loops, "env": {k: os.environ.get(k) for k in %r}}))
""" % (ASKED,)


def loaded(code: str, **env) -> dict:
    """What a new interpreter loaded after ``code``, with neither variable set unless given:
    {"cores": {library: kernels}, "threads": {library: its threads}, "tasks": the process's threads,
    "loops": {numpy float64 function: its current target}, "env"}."""
    e = {k: v for k, v in os.environ.items() if k not in ASKED}
    e.update(env)
    out = subprocess.run([sys.executable, "-c", code + "\nimport scipy.linalg\n" + REPORT], env=e, cwd=ROOT,
                         capture_output=True, text=True, timeout=120, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def avx512_loops(got: dict) -> list:
    return sorted(f for f, target in got["loops"].items() if "V4" in target or "512" in target)


@pytest.mark.parametrize("package", ["fc.autopilot", "sitl.kernel", "gcs.campaign", "harness.closed_loop"])
def test_each_process_asks_for_the_haswell_kernels_numpys_avx2_loops_and_one_thread_before_numpy_loads(package):
    got = loaded(f"import {package}")
    assert len(got["cores"]) >= 1, got   # numpy's and scipy's own, or one shared library
    assert set(got["threads"]) == set(got["cores"]) and set(got["threads"].values()) == {1}, got
    assert got["env"]["OPENBLAS_NUM_THREADS"] == "1"
    if CAN_PIN:
        assert set(got["cores"].values()) == {"Haswell"}, got
        assert got["env"]["OPENBLAS_CORETYPE"] == "Haswell"
    else:
        assert got["env"] == {k: None for k in ASKED[:2]} | {"OPENBLAS_NUM_THREADS": "1"}
    assert avx512_loops(got) == []
    alone = loaded("import numpy")
    assert got["tasks"] == 1, got   # no helper thread at all
    cpus = len(os.sched_getaffinity(0))   # what OpenBLAS counts: the CPUs this process may run on
    if cpus > 1:   # the control: left to itself each OpenBLAS starts a helper thread per further CPU
        assert set(alone["threads"].values()) == {cpus}, alone
        assert alone["tasks"] == 1 + (cpus - 1) * len(alone["threads"]), alone
    if AVX512:   # left to itself numpy takes AVX-512 loops here, OpenBLAS its SkylakeX kernels
        assert avx512_loops(alone) and "Haswell" not in alone["cores"].values(), alone


def test_this_suite_runs_the_kernels_and_loops_it_asked_for():
    """This process flies the committed results in process (tests/results): its conftest
    imported quadlib before numpy, so it runs what it asked for, as its children do."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from numpy.lib.introspect import opt_func_info
    if CAN_PIN:
        assert set(blas.cores().values()) == {os.environ["OPENBLAS_CORETYPE"]}, blas.cores()
    if os.environ.get("NPY_DISABLE_CPU_FEATURES") == blas.numpy_avx512() == "X86_V4":
        assert avx512_loops({"loops": {f: next(iter(sig.values()))["current"]
                                       for f, sig in opt_func_info(signature="float64").items() if sig}}) == []


def test_a_users_own_settings_stand():
    got = loaded("import fc.control.outer", OPENBLAS_CORETYPE="Sandybridge", NPY_DISABLE_CPU_FEATURES="X86_V3",
                 OPENBLAS_NUM_THREADS="2")
    assert got["env"] == {"OPENBLAS_CORETYPE": "Sandybridge", "NPY_DISABLE_CPU_FEATURES": "X86_V3",
                          "OPENBLAS_NUM_THREADS": "2"}
    assert set(got["threads"].values()) == {min(2, len(os.sched_getaffinity(0)))}   # OpenBLAS caps it at the CPUs
    if CAN_PIN:
        assert set(got["cores"].values()) == {"Sandybridge"}


def test_pin_asks_only_what_the_cpu_can_run_and_only_before_numpy():
    haswell, avx512 = frozenset({"avx", "avx2", "fma"}), frozenset({"avx", "avx2", "fma", "avx512f"})
    one = {"OPENBLAS_NUM_THREADS": "1"}
    env = {}
    assert blas.pin(env, haswell, numpy_loaded=False) == {"OPENBLAS_CORETYPE": "Haswell"} | one == env
    env = {}
    assert blas.pin(env, avx512, numpy_loaded=False) == {"OPENBLAS_CORETYPE": "Haswell",
                                                          "NPY_DISABLE_CPU_FEATURES": blas.numpy_avx512()} | one == env
    assert blas.numpy_avx512() == ("X86_V4" if tuple(int(x) for x in __import__("numpy").__version__.split(".")[:2])
                                   >= (2, 4) else "AVX512F AVX512_SKX AVX512_ICL AVX512_SPR")
    env = {}
    assert blas.pin(env, frozenset({"avx", "sse2"}), numpy_loaded=False) == one == env         # no AVX2
    assert blas.pin(env, frozenset({"avx2"}), numpy_loaded=False) == one == env                 # no FMA
    env = {}
    assert blas.pin(env, avx512, numpy_loaded=True) == {} == env                                  # too late
    env = {"OPENBLAS_CORETYPE": "", "NPY_DISABLE_CPU_FEATURES": ""}                               # empty: unset
    assert blas.pin(env, avx512, numpy_loaded=False)["OPENBLAS_CORETYPE"] == "Haswell"
    env = {"OPENBLAS_CORETYPE": "Zen", "OPENBLAS_NUM_THREADS": "4"}
    assert blas.pin(env, haswell, numpy_loaded=False) == {"OPENBLAS_CORETYPE": "Zen", "OPENBLAS_NUM_THREADS": "4"}


def test_numpy_imported_first_is_left_to_the_cpu_and_nothing_is_asked():
    e = {k: v for k, v in os.environ.items() if k not in ASKED}
    out = subprocess.run([sys.executable, "-c", "import numpy, os; import quadlib.blas as b; "
                          "print(b.pin(), os.environ.get('OPENBLAS_CORETYPE'), os.environ.get('OPENBLAS_NUM_THREADS'))"],
                         env=e, cwd=ROOT, capture_output=True, text=True, timeout=60, check=True).stdout
    assert out.split() == ["{}", "None", "None"]


def test_a_fork_server_serves_only_askers_with_its_own_blas_and_numpy_settings():
    mine = forkserver._import_env({"OPENBLAS_CORETYPE": "Haswell", "NPY_DISABLE_CPU_FEATURES": "X86_V4", "HOME": "/x"})
    assert mine == {"OPENBLAS_CORETYPE": "Haswell", "NPY_DISABLE_CPU_FEATURES": "X86_V4"}
    assert forkserver._import_env({"OPENBLAS_CORETYPE": "SkylakeX", "NPY_DISABLE_CPU_FEATURES": "X86_V4"}) != mine


def test_cpu_flags_are_read_from_the_flags_line(tmp_path):
    f = tmp_path / "cpuinfo"
    f.write_text("processor\t: 0\nmodel name\t: X\nflags\t\t: fpu sse2 avx avx2 fma\n\nprocessor\t: 1\n")
    assert blas.cpu_flags(str(f)) == {"fpu", "sse2", "avx", "avx2", "fma"}
    assert blas.cpu_flags(str(tmp_path / "missing")) == frozenset()
