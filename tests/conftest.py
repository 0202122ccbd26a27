"""Session set-up: compile (or load from numba's cache) the simulator's and the flight
controller's kernels once, before any test starts a process that would otherwise compile
them on its own first start."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    from fc import executor
    from fc.control import kernel as fc_kernel
    from quadlib import wire
    from sitl import kernel as sim_kernel

    sim_kernel.warm_up()
    fc_kernel.warm_up()
    wire.warm_up()
    executor.warm_up()
