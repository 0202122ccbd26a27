"""Process lifetime helpers shared by the simulator and the flight controller."""
from __future__ import annotations

import os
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


def exit_with_parent(stop, period_s: float = 0.5) -> None:
    """Call ``stop()`` once the process that started us is gone (we are re-parented),
    so a killed ground station leaves no orphan simulator or flight controller."""
    parent = os.getppid()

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
