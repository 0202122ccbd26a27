"""Session set-up: compile (or load from numba's cache) the simulator's and the flight
controller's kernels once, before any test starts a process that would otherwise compile
them on its own first start."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    from fc import autopilot
    from sitl import kernel

    kernel.warm_up()
    autopilot.warm_up()


@pytest.fixture
def instance():
    """A free simulator/FC instance claimed for this test (never a fixed number)."""
    from tests.pairs import claimed
    with claimed() as i:
        yield i
