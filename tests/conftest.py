"""Session set-up: compile the simulator's and the flight controller's kernels once, into
numba's cache (in xdist's controller before the workers start, or in pytest itself with -n 0),
before any process would compile them on its own (a cold compile is about 45 s of CPU each:
on a clean clone two workers and two fork servers compiling side by side cost minutes);
and a fork server per worker
(quadlib.forkserver, named in $QUADTUNE_FORKSERVER), from which the simulators and flight
controllers the tests and their ``gcs`` commands start are forked instead of each importing
numba and scipy anew. And Ctrl-C reaches the processes the tests start."""
from __future__ import annotations

import os
import signal

import pytest

from quadlib import forkserver   # imports nothing heavy: the server's work is in its own process

# A suite started as a background job of a non-interactive shell (`.ci/run &`, nohup) inherits
# SIGINT ignored, and so would every `gcs` it starts: Python then never raises KeyboardInterrupt
# and the Ctrl-C tests (launch, fly) wait in vain. A handler of our own is reset to the default
# at exec, so the children get a working SIGINT.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


# The fork server's socket is named in the environment now, before any test module (or a
# conftest below, loaded first when its directory is what pytest was given) copies os.environ;
# the server itself starts in pytest_configure, in each process that runs tests (an xdist
# worker, or pytest with -n 0; a worker's own conftest names its own). Until it listens, and in
# xdist's controller, which starts none, spawn() finds nothing there and starts a new interpreter.
os.environ[forkserver.ENV_VAR] = forkserver.private_socket("quadtune-tests-fork-")
_server = None


def pytest_configure(config):
    global _server
    from fc import autopilot
    from sitl import kernel

    if not hasattr(config, "workerinput"):       # the controller, or pytest itself: compile, or load the cache
        kernel.warm_up()
        autopilot.warm_up()
    if getattr(config.option, "numprocesses", None) and not hasattr(config, "workerinput"):
        return                                   # xdist's controller runs no test
    from gcs.processes import PRELOAD

    _server = forkserver.Server(list(PRELOAD), env={**os.environ, "PYTHONUNBUFFERED": "1"},
                                path=os.environ[forkserver.ENV_VAR])


def pytest_unconfigure(config):
    if _server is not None:
        _server.stop()
    forkserver.remove_private(os.environ[forkserver.ENV_VAR])


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    from fc import autopilot
    from sitl import kernel

    kernel.warm_up()                             # from the cache pytest_configure wrote
    autopilot.warm_up()
    if _server is not None:
        assert _server.ready(), "the fork server did not start (python -m quadlib.forkserver)"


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
