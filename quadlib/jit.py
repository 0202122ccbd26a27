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
