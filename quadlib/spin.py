"""Low-latency waiting for the lockstep peer's next datagram.

Blocking in recv() costs a scheduler wake-up per datagram, which on this kind of virtual
machine is several hundred microseconds — most of a lockstep step. The peer usually
answers within a few tens of microseconds, so we first poll without blocking, yielding
the CPU between polls (other runnable processes, such as a second simulator pair, get
it), and only then block. The spin is bounded, so an idle link costs no CPU.

That is for a simulator and a flight controller on different CPUs. Pinned to one CPU
(``--cpu``, what gcs.processes.Pair does by default) they never spin (spin 0): in lockstep
only one of them has work at any moment, the CPU never idles, and a blocked peer is
woken on the same CPU at once. Measured on this 2-vCPU VM, a figure-8 then takes 0.39 s
instead of 0.45 s spinning across two CPUs, and the second CPU is free for a second pair:
a spinning peer slows the sibling vCPU's work by up to 40 %.
"""
from __future__ import annotations

import os
import socket
import time

SPIN_S = float(os.environ.get("QUADTUNE_SPIN_S", "0.0005"))


def recv_spinning(sock: socket.socket, spin_s: float = SPIN_S):
    """(data, addr) if a datagram arrives within ``spin_s``, else None. ``sock`` must be
    non-blocking (with a timeout set, CPython would wait despite MSG_DONTWAIT)."""
    end = time.perf_counter() + spin_s
    while True:
        try:
            return sock.recvfrom(65536, socket.MSG_DONTWAIT)
        except (BlockingIOError, ConnectionRefusedError):
            pass
        if time.perf_counter() > end:
            return None
        os.sched_yield()
