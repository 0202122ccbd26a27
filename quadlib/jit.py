"""numba's ``njit`` where numba is installed, a pass-through otherwise (``COMPILED`` says
which), so the compiled kernels of the simulator and the flight controller degrade to
plain Python on a broken install instead of failing to import."""
from __future__ import annotations

try:
    from numba import njit
    COMPILED = True
except ImportError:  # pragma: no cover - numba is a dependency
    COMPILED = False

    def njit(*args, **kwargs):
        return (lambda f: f) if not args or not callable(args[0]) else args[0]

__all__ = ["COMPILED", "njit"]


def cache_follows(module_name: str, *sources) -> None:
    """numba trusts a cached function while the file it is written in is unchanged (a
    documented limit of its cache), but a compiled function that calls compiled functions
    of other modules has their code inlined: after an edit of those it would keep running
    the old code from the cache. Call this at the end of such a module with every module
    whose code its functions inline (transitively): a digest of those files is kept beside
    the cache, and when it differs the module's cached entries are dropped
    (Dispatcher.recompile with nothing loaded yet), so the next call compiles afresh."""
    import hashlib
    import os
    import sys
    from pathlib import Path

    module = sys.modules[module_name]
    kernels = [v for v in vars(module).values()
               if hasattr(v, "recompile") and getattr(getattr(v, "py_func", None), "__module__", None) == module_name]
    if not kernels:   # numba absent or disabled: nothing is cached
        return
    digest = hashlib.sha256(b"".join(Path(m.__file__).read_bytes() for m in sources)).hexdigest()
    stamp = Path(kernels[0].stats.cache_path) / f"{module_name}.inlined-sources.sha256"
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    for k in kernels:
        k.recompile()
    try:
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(digest)
        tmp.replace(stamp)
    except OSError:     # a read-only cache: the module compiles on every start, still right
        pass
