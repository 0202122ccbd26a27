"""GIVEN numpy's and scipy's bundled OpenBLAS, which choose their kernels by the CPU (SkylakeX's
on an AVX-512 CPU, Haswell's on an AVX2 one, rounding differently) WHEN a quadtune process
starts — the FC, the simulator, the ground station, the in-process loop, or this suite — THEN
every OpenBLAS it loads runs the Haswell kernels the committed results were flown with, read
from the library itself (its get_corename); a user's own OPENBLAS_CORETYPE stands; and numpy
imported before quadtune is left to OpenBLAS's choice (too late to ask). The bits themselves
are checked by tests/results/test_committed_campaigns.py, which failed on an AVX-512 machine
before the pin (SMC seed 1: 0.8448925115768747 against the recorded 0.8448925358528901)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from quadlib import blas
from tests.paths import ROOT

CAN_PIN = blas.NEEDS <= blas.cpu_flags()
needs_avx2 = pytest.mark.skipif(not CAN_PIN, reason="this CPU cannot run OpenBLAS's Haswell kernels (no AVX2/FMA)")


def loaded_cores(code: str, **env) -> dict:
    """The kernels of each OpenBLAS a new interpreter loaded after ``code`` (the variable unset
    unless given)."""
    e = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    e.update(env)
    out = subprocess.run([sys.executable, "-c", code + "\nimport json; from quadlib.blas import cores; "
                          "print(json.dumps(cores()))"], env=e, cwd=ROOT, capture_output=True, text=True,
                         timeout=120, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@needs_avx2
def test_this_suite_runs_the_haswell_kernels_in_numpy_and_scipy():
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    cores = blas.cores()
    assert len(cores) == 2 and set(cores.values()) == {"Haswell"}, cores   # numpy's and scipy's own


@needs_avx2
@pytest.mark.parametrize("package", ["fc.autopilot", "sitl.kernel", "gcs.campaign", "harness.closed_loop"])
def test_each_process_asks_for_the_haswell_kernels_before_numpy_loads(package):
    cores = loaded_cores(f"import {package}, scipy.linalg")
    assert len(cores) == 2 and set(cores.values()) == {"Haswell"}, cores


@needs_avx2
def test_a_users_own_coretype_stands():
    assert set(loaded_cores("import fc.control.outer", OPENBLAS_CORETYPE="Sandybridge").values()) == {"Sandybridge"}


def test_numpy_imported_first_is_left_to_openblas_and_nothing_is_asked():
    e = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    out = subprocess.run([sys.executable, "-c", "import numpy, os; import quadlib.blas as b; "
                          "print(b.pin(), os.environ.get('OPENBLAS_CORETYPE'))"],
                         env=e, cwd=ROOT, capture_output=True, text=True, timeout=60, check=True).stdout
    assert out.split() == ["None", "None"]


def test_cpu_flags_are_read_from_the_flags_line(tmp_path):
    f = tmp_path / "cpuinfo"
    f.write_text("processor\t: 0\nmodel name\t: X\nflags\t\t: fpu sse2 avx avx2 fma\n\nprocessor\t: 1\n")
    assert blas.cpu_flags(str(f)) == {"fpu", "sse2", "avx", "avx2", "fma"}
    assert blas.cpu_flags(str(tmp_path / "missing")) == frozenset()
