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


def pytest_sessionfinish(session, exitstatus):
    """A skipped test is a guard that vanished (a missing extra, a path not found): the run
    fails and names them, rather than reporting green with fewer tests."""
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    skipped = reporter.stats.get("skipped", []) if reporter else []
    if skipped and exitstatus == 0:
        reporter.ensure_newline()
        reporter.write_line(f"{len(skipped)} test(s) skipped; every test must run here:", red=True)
        for rep in skipped:
            reporter.write_line(f"  {rep.nodeid}: {rep.longrepr[-1] if isinstance(rep.longrepr, tuple) else rep.longrepr}")
        session.exitstatus = 1
