"""Low-latency waiting for the lockstep peer's next datagram.

Blocking in recv() costs a scheduler wake-up per datagram, which on this kind of virtual
machine is several hundred microseconds — most of a lockstep step. The peer usually
answers within a few tens of microseconds, so we first poll without blocking, yielding
the CPU between polls (other runnable processes, such as a second simulator pair, get
it), and only then block. The spin is bounded, so an idle link costs no CPU.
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
