"""Process lifetime helpers: the simulator's and the flight controller's (stop, pin, exit),
and waiting on a child process through Ctrl-C (gcs, harness)."""
from __future__ import annotations

import os
import select
import sys
import signal
import threading
import time


def on_stop(stop, with_parent: bool) -> None:
    """``stop()`` on SIGTERM and SIGINT, and, with ``with_parent``, when our parent dies."""
    handler = lambda *_: stop()  # noqa: E731
    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)
    if with_parent:
        exit_with_parent(stop)


# the process that asked for us when that is not our parent: a fork server's child (quadlib.forkserver)
LAUNCHER: int | None = None


def exit_with_parent(stop, period_s: float = 0.5) -> None:
    """Call ``stop()`` once the process that started us is gone (we are re-parented; or,
    forked by a fork server, the process that asked it), so a killed ground station leaves
    no orphan simulator or flight controller."""
    parent = os.getppid()
    if LAUNCHER is not None:
        try:
            gone = os.pidfd_open(LAUNCHER)      # readable once it has ended
        except ProcessLookupError:
            gone = None

        def watch_launcher():
            if gone is not None:
                select.select([gone], [], [])
            stop()
        threading.Thread(target=watch_launcher, daemon=True, name="exit-with-parent").start()
        return

    def watch():
        while os.getppid() == parent:
            time.sleep(period_s)
        stop()
    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()


def pin_to_cpu(cpu: int) -> None:
    """Run this process on CPU ``cpu`` only; ValueError naming the CPUs allowed otherwise."""
    allowed = sorted(os.sched_getaffinity(0))
    if cpu not in allowed:
        raise ValueError(f"--cpu {cpu} is not one of this machine's CPUs ({', '.join(map(str, allowed))})")
    os.sched_setaffinity(0, {cpu})


def exit_now(code: int | None) -> None:
    """Leave with ``code`` once stdout and stderr are flushed, skipping the interpreter's
    teardown (numba's and llvmlite's finalizers: about half a second of CPU, wanted by the
    ground station drawing its figures as a pair stops). For the simulator's and the flight
    controller's ``main`` only: nothing of theirs is left to write then, every flight log was
    written and closed when its flight ended."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code or 0)


def wait_through_interrupt(proc) -> int:
    """The exit status of child ``proc`` (a subprocess.Popen), waiting on through Ctrl-C:
    the child got the SIGINT too and stops in its own way (its pairs stopped, its one line
    said) instead of being killed a quarter of a second later, as subprocess.call would.
    130 when it was interrupted, 1 when a signal other than SIGINT killed it."""
    interrupted = False
    while True:
        try:
            code = proc.wait()
            break
        except KeyboardInterrupt:
            interrupted = True
    if code < 0:
        return 130 if code == -signal.SIGINT else 1
    return 130 if interrupted and code != 0 else code
