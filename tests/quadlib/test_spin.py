"""Waiting for the lockstep peer: blocking inside recvfrom gives up after the kernel's
timeout, hands over a datagram that is there, and still drains without waiting."""
from __future__ import annotations

import socket
import time

import pytest

from quadlib.spin import block_in_recv, recv_blocking, recv_spinning


@pytest.fixture
def pair_of_sockets():
    a, b = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    for s in (a, b):
        s.bind(("127.0.0.1", 0))
    yield a, b
    a.close()
    b.close()


def test_blocking_receive_times_out_then_delivers(pair_of_sockets):
    a, b = pair_of_sockets
    block_in_recv(b, 0.05)
    t0 = time.monotonic()
    assert recv_blocking(b) is None
    assert time.monotonic() - t0 >= 0.045          # it waited (in the kernel) before giving up
    a.sendto(b"state", b.getsockname())
    assert recv_blocking(b) == (b"state", a.getsockname())


def test_a_blocking_socket_still_drains_without_waiting(pair_of_sockets):
    a, b = pair_of_sockets
    block_in_recv(b, 5.0)
    t0 = time.monotonic()
    with pytest.raises(BlockingIOError):
        b.recvfrom(65536, socket.MSG_DONTWAIT)
    assert time.monotonic() - t0 < 4.0             # far below the 5 s timeout: it did not wait


def test_spinning_receive_gives_up_after_its_spin(pair_of_sockets):
    a, b = pair_of_sockets
    b.setblocking(False)
    assert recv_spinning(b, 0.001) is None
    a.sendto(b"x", b.getsockname())
    time.sleep(0.01)
    assert recv_spinning(b, 0.001) == (b"x", a.getsockname())
