"""The same OpenBLAS kernels on every x86-64 machine, so that a flight's bits do not depend on
the CPU it runs on.

numpy and scipy each bundle OpenBLAS, which chooses its kernels for the CPU when it loads:
on a CPU with AVX-512 its SkylakeX kernels, on one with AVX2 (and not AVX-512) Haswell's. They
round differently. The command filter's discretisation (fc.control.outer: scipy's ``expm`` of
a 2 × 2 and ``np.linalg.solve`` of a 2 × 2) differed in the last bit for 3,069 and 11,014 of
12,020 (ω_f, period) pairs between the two (``OPENBLAS_CORETYPE`` set either way, on one
AVX-512 machine), and a flight from other filter constants ends elsewhere: SMC seed 1's
committed best scored 0.8448925115768747 with the SkylakeX kernels, 0.8448925358528901 (the
recorded fitness) with Haswell's. CMA-ES (``cma``) and the others do their linear algebra
through the same libraries. Every committed result was flown with Haswell's kernels.

``pin()`` (run by ``import quadlib``, which fc, sitl, gcs and harness import before anything
else) sets ``OPENBLAS_CORETYPE=Haswell`` before numpy loads, on a CPU that can run them (AVX2
and FMA); the processes this one starts inherit it. It does nothing when the variable is set
already (the user's choice stands), when numpy was imported first (too late: a script that
imports numpy before quadtune gets OpenBLAS's own choice), or on a CPU without AVX2 or another
architecture, where the last bits may differ from the committed ones. ``cores()`` reads the
kernels each loaded OpenBLAS actually took."""
from __future__ import annotations

import os
import sys

CORETYPE = "Haswell"
NEEDS = frozenset({"avx2", "fma"})   # what the Haswell kernels execute
_CORENAME = ("openblas_get_corename", "scipy_openblas_get_corename", "scipy_openblas_get_corename64_")


def cpu_flags(path: str = "/proc/cpuinfo") -> frozenset:
    """The CPU's feature flags as Linux lists them (empty elsewhere)."""
    try:
        with open(path) as f:
            for line in f:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


def pin() -> str | None:
    """Ask OpenBLAS for the Haswell kernels before numpy loads it; the core type now asked for
    (None: OpenBLAS chooses)."""
    if "OPENBLAS_CORETYPE" not in os.environ and "numpy" not in sys.modules and NEEDS <= cpu_flags():
        os.environ["OPENBLAS_CORETYPE"] = CORETYPE
    return os.environ.get("OPENBLAS_CORETYPE")


def cores() -> dict[str, str]:
    """{library file: the kernels it runs} for each OpenBLAS loaded in this process (Linux)."""
    import ctypes
    try:
        with open("/proc/self/maps") as f:
            paths = sorted({line.split()[-1] for line in f if "openblas" in line.rsplit("/", 1)[-1].lower()})
    except OSError:
        return {}
    found = {}
    for p in paths:
        lib = ctypes.CDLL(p)
        for name in _CORENAME:
            fn = getattr(lib, name, None)
            if fn is not None:
                fn.restype = ctypes.c_char_p
                found[os.path.basename(p)] = fn().decode().strip()
                break
    return found
