"""The same numerics on every x86-64 machine, so that a flight's (and a campaign's) bits do
not depend on the CPU they run on.

numpy and scipy each bundle OpenBLAS, which chooses its kernels for the CPU when it loads:
on a CPU with AVX-512 its SkylakeX kernels, on one with AVX2 (and not AVX-512) Haswell's. They
round differently. The command filter's discretisation (fc.control.outer: scipy's ``expm`` of
a 2 × 2 and ``np.linalg.solve`` of a 2 × 2) differed in the last bit for 3,069 and 11,014 of
12,020 (ω_f, period) pairs between the two (``OPENBLAS_CORETYPE`` set either way, on one
AVX-512 machine), and a flight from other filter constants ends elsewhere: SMC seed 1's
committed best scored 0.8448925115768747 with the SkylakeX kernels, 0.8448925358528901 (the
recorded fitness) with Haswell's. numpy's own loops choose too: on an AVX-512 CPU its
``exp``, ``log``, ``arccos``, ``arctan2`` and ``power`` of arrays take AVX-512 code that differs
in the last bit from the AVX2 code for a few per cent of inputs (the tilt and yaw of a flight
log, the objective's limits; Optuna and cma inside). Every committed result was flown with
Haswell's kernels and, we take it, numpy's AVX2 loops (the machines chose Haswell's kernels,
which OpenBLAS does on AVX2 CPUs without AVX-512).

``pin()`` (run by ``import quadlib``, which fc, sitl, gcs and harness import before anything
else) asks, before numpy loads, for OpenBLAS's Haswell kernels on a CPU that can run them (AVX2
and FMA: ``OPENBLAS_CORETYPE``) and, on an AVX-512 CPU, for numpy's AVX2 loops
(``NPY_DISABLE_CPU_FEATURES``); the processes this one starts inherit both. A variable the user
set (non-empty) stands. Nothing is asked when numpy was imported first (too late: a script that
imports numpy before quadtune gets the CPU's own choice), and on a CPU without AVX2 or another
architecture, where the last bits may differ from the committed ones. ``cores()`` reads the
kernels each loaded OpenBLAS actually took.

It also asks OpenBLAS for one thread (``OPENBLAS_NUM_THREADS=1``), on any CPU. Our matrices
are 2 × 2 to 12 × 12, and a threaded OpenBLAS wakes its helper threads for some of them
(``np.linalg.solve`` of the command filter, at every flight's reset) and they then spin for
about 0.1 s before they sleep: an FC's helper took 2.7 s of CPU in 25 figure-8 flights on one
pair (15.9 s, session 15), on the CPU the other pair of a two-worker campaign flies on, since
only the main thread is pinned. How many threads split a product can also change its last
bits, and that number would be the machine's core count. OpenBLAS reads this variable before
``OMP_NUM_THREADS`` and ``GOTO_NUM_THREADS``, so a user's value of those is overridden; one
of ``OPENBLAS_NUM_THREADS`` stands. ``threads()`` reads each loaded OpenBLAS's own count."""
from __future__ import annotations

import os
import sys

CORETYPE = "Haswell"
NEEDS = frozenset({"avx2", "fma"})   # what the Haswell kernels execute
THREADS = "1"
_CORENAME = ("openblas_get_corename", "scipy_openblas_get_corename", "scipy_openblas_get_corename64_")
_THREADS = ("openblas_get_num_threads", "scipy_openblas_get_num_threads", "scipy_openblas_get_num_threads64_")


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


def numpy_avx512() -> str:
    """numpy's names for its AVX-512 loops, as NPY_DISABLE_CPU_FEATURES takes them, for the
    installed version (read from its numpy/version.py without importing numpy, nor
    importlib.metadata: 30 ms of every process's start; 2.4 groups them as X86_V4)."""
    import importlib.util
    import re
    try:
        spec = importlib.util.find_spec("numpy")
        with open(os.path.join(os.path.dirname(spec.origin), "version.py")) as f:
            major, minor = (int(x) for x in re.search(r'^version = "(\d+)\.(\d+)', f.read(), re.M).groups())
    except (AttributeError, OSError, TypeError, ValueError):
        return ""
    return "X86_V4" if (major, minor) >= (2, 4) else "AVX512F AVX512_SKX AVX512_ICL AVX512_SPR"


def pin(environ=None, flags=None, numpy_loaded=None) -> dict:
    """Before numpy loads: OpenBLAS's Haswell kernels and numpy's AVX2 loops, where the CPU
    allows, and one OpenBLAS thread; {variable: value} of the three as they now stand (unset:
    the CPU's or the library's own choice). ``environ``, ``flags`` (the CPU's) and
    ``numpy_loaded``: this process's, unless given."""
    environ = os.environ if environ is None else environ
    if numpy_loaded is None:
        numpy_loaded = "numpy" in sys.modules
    names = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "OPENBLAS_NUM_THREADS")
    if not numpy_loaded:
        if not environ.get(names[2]):
            environ[names[2]] = THREADS
        flags = cpu_flags() if flags is None else flags
        if NEEDS <= flags and not environ.get(names[0]):
            environ[names[0]] = CORETYPE
        if NEEDS <= flags and "avx512f" in flags and not environ.get(names[1]):
            value = numpy_avx512()
            if value:
                environ[names[1]] = value
    return {k: environ[k] for k in names if environ.get(k)}


def cores() -> dict[str, str]:
    """{library file: the kernels it runs} for each OpenBLAS loaded in this process (Linux)."""
    return {name: value.decode().strip() for name, value in _ask_each(_CORENAME, "c_char_p").items()}


def threads() -> dict[str, int]:
    """{library file: its thread count} for each OpenBLAS loaded in this process (Linux)."""
    return _ask_each(_THREADS, "c_int")


def _ask_each(functions: tuple, restype: str) -> dict:
    """{library file: what the first of ``functions`` it exports returns} for each OpenBLAS
    mapped into this process."""
    import ctypes
    try:
        with open("/proc/self/maps") as f:
            maps = [line.rstrip("\n").split(maxsplit=5) for line in f]
    except OSError:
        return {}
    paths = sorted({m[5] for m in maps if len(m) == 6 and m[5].startswith("/") and os.path.exists(m[5])
                    and "openblas" in os.path.basename(m[5]).lower()})
    found = {}
    for p in paths:
        try:
            lib = ctypes.CDLL(p)
        except OSError:
            continue
        for name in functions:
            fn = getattr(lib, name, None)
            if fn is not None:
                fn.restype = getattr(ctypes, restype)
                found[os.path.basename(p)] = fn()
                break
    return found
