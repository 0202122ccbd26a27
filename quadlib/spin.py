"""Low-latency waiting for the lockstep peer's next datagram.

Blocking in recv() costs a scheduler wake-up per datagram, which on this kind of virtual
machine is several hundred microseconds — most of a lockstep step. The peer usually
answers within a few tens of microseconds, so we first poll without blocking, yielding
the CPU between polls (other runnable processes, such as a second simulator pair, get
it), and only then block. The spin is bounded, so an idle link costs no CPU.

That is for a simulator and a flight controller on different CPUs. Pinned to one CPU
(``--cpu``, what gcs.processes.Pair does by default) they never spin: in lockstep only one
of them has work at any moment, the CPU never idles, and a blocked peer is woken on the
same CPU at once. They then block in recvfrom itself (``block_in_recv``: the timeout is
the kernel's SO_RCVTIMEO, one system call per datagram instead of poll + select + recv;
a loopback round trip between two processes on one CPU costs 7.5 µs that way, 12–20 µs
through select). Measured on this 2-vCPU VM, a figure-8 then takes about 0.35 s instead
of 0.45 s spinning across two CPUs, and the second CPU is free for a second pair: a
spinning peer slows the sibling vCPU's work by up to 40 %.
"""
from __future__ import annotations

import os
import socket
import struct
import time

SPIN_S = float(os.environ.get("QUADTUNE_SPIN_S", "0.0005"))


def spin_for(cpu: int | None) -> float:
    """How long to spin before blocking: SPIN_S, or 0 (wait inside recvfrom) for a process
    pinned to ``cpu`` beside its peer."""
    return SPIN_S if cpu is None else 0.0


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


def block_in_recv(sock: socket.socket, timeout_s: float) -> None:
    """Make ``sock`` blocking, its recvfrom (and sendto) giving up after ``timeout_s``.
    Use ``recv_blocking`` to wait and the MSG_DONTWAIT flag to drain without waiting."""
    sock.setblocking(True)
    tv = struct.pack("ll", int(timeout_s), round((timeout_s % 1.0) * 1e6))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, tv)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDTIMEO, tv)


def recv_blocking(sock: socket.socket):
    """(data, addr), or None once the timeout of ``block_in_recv`` has passed. Socket
    errors (an ICMP port unreachable from a peer that went away) are raised as OSError."""
    try:
        return sock.recvfrom(65536)
    except BlockingIOError:
        return None
