"""GIVEN the simulator's lockstep server on a real UDP socket, blocking as gcs runs it (pinned
beside its FC), and a flight controller played by this test over loopback WHEN the same
flight — lift-off, manoeuvres, duplicates, stamps from the future, commands out of range, a
stranger's datagrams, a silence that makes it resend, a touchdown and a crash — is flown
with the loop compiled (sitl.kernel.lockstep_serve, the vehicle in still-air flight) and
with the interpreter's loop THEN the FC receives the same bytes in the same order, the
vehicle ends in the same state and the same events are counted; and a stop (a signal to
the process) ends the compiled loop within its bound."""
from __future__ import annotations

import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from quadlib import simlink, udp
from quadlib.vehicle import load_vehicle
from sitl.server import LockstepServer, ServerOptions
from sitl.world import SimVehicle
from tests.sitl.test_compiled_period import commands

pytestmark = pytest.mark.skipif(not udp.AVAILABLE, reason="the compiled loop needs numba's JIT")

P = load_vehicle()
STEPS = 700


def _states(sock, mav, seen=None):
    """The next datagram holding the state (heartbeats, sent by the clock, are skipped) and its
    stamp; every datagram's frames' MAVLink sequence numbers appended to ``seen``, if given
    (a state sent again, the same bytes, once)."""
    while True:
        data = sock.recv(65536)
        msgs, _ = simlink.parse_datagram(mav, data)
        if seen is not None and all(data != d for d, _ in seen[-8:]):
            seen.append((data, [m.get_seq() for m in msgs]))
        odo = [m for m in msgs if m.get_type() == "ODOMETRY"]
        if odo:
            return data, odo[0].time_usec


def fly(serving: bool):
    srv_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    srv_sock.bind(("127.0.0.1", 0))
    srv = LockstepServer(SimVehicle(P, start_position_m=(3.0, 0.0, 0.0)), srv_sock, ServerOptions(spin_s=0.0),
                         log=open("/dev/null", "w"))
    assert srv._serving      # compiled, unpaced: the compiled loop runs unless told not to
    srv._serving = serving
    served = []
    real_serve = srv._serve
    srv._serve = lambda until: served.append(1) or real_serve(until)
    thread = threading.Thread(target=srv.run, kwargs={"max_wall_s": 60.0}, daemon=True)
    thread.start()
    fc, stranger = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    for s in (fc, stranger):
        s.bind(("127.0.0.1", 0))
        s.settimeout(10.0)
    peer = srv_sock.getsockname()
    fc_mav, rx_mav = simlink.new_mavlink(1, 1), simlink.new_mavlink(255, 190)
    got, seen = [], []
    try:
        fc.sendto(bytes(fc_mav.heartbeat_encode(2, 12, 0, 0, 0).pack(fc_mav)), peer)
        data, stamp = _states(fc, rx_mav, seen)
        got.append(data)
        for k in range(STEPS):
            c = (1.0,) * 4 if 430 <= k < 480 else commands(k)
            frame = simlink.encode_controls(fc_mav, stamp, simlink.f32s(c))
            fc.sendto(frame, peer)
            if k % 50 == 7:
                fc.sendto(frame, peer)                                              # a duplicate
            if k % 97 == 3:
                fc.sendto(simlink.encode_controls(fc_mav, stamp + 8000, (0.5,) * 4), peer)   # from the future
            if k == 150:   # a stranger tries to fly it and to reset it: refused
                stranger.sendto(simlink.encode_controls(fc_mav, stamp, (0.0,) * 4), peer)
                stranger.sendto(bytes(fc_mav.command_long_encode(simlink.SIM_SYSTEM_ID, simlink.SIM_COMPONENT_ID,
                                                                 246, 0, 1, 0, 0, 0, 0, 0, 0).pack(fc_mav)), peer)
                refusal, _ = simlink.parse_datagram(rx_mav, stranger.recv(65536))
                assert [m.get_type() for m in refusal] == ["COMMAND_ACK"] and refusal[0].result == 2   # MAV_RESULT_DENIED
            data, stamp = _states(fc, rx_mav, seen)
            got.append(data)
            if k == 300:   # silence: the state comes again after the resend timeout, unchanged
                again, same = _states(fc, rx_mav, seen)
                assert again == data and same == stamp
    finally:
        srv.running = False
        thread.join(timeout=5)
        for s in (fc, stranger, srv_sock):
            s.close()
    assert not thread.is_alive()
    counts = {k: v for k, v in srv.counts.items() if k != "resent"}   # resends follow the wall clock
    seqs = [q for _, frame_seqs in seen for q in frame_seqs]   # a refusal to the stranger takes none of them
    assert all((b - a) % 256 == 1 for a, b in zip(seqs, seqs[1:])), [(k, seqs[k], seqs[k + 1]) for k in range(len(seqs) - 1) if (seqs[k + 1] - seqs[k]) % 256 != 1][:5]
    return got, srv.vehicle.x.copy(), srv.vehicle.contact, counts, srv.mav.seq, len(served), srv.counts["resent"]


def test_the_compiled_loop_sends_the_interpreters_bytes_and_counts_the_same_events():
    fast, plain = fly(True), fly(False)
    assert len(fast[0]) == STEPS + 1 and fast[0] == plain[0]
    assert np.array_equal(fast[1], plain[1]) and fast[2:5] == plain[2:5]
    assert fast[2].name == "CRASHED" and fast[3]["steps"] == STEPS and fast[3]["duplicate"] == 14
    assert {"clamped", "nonfinite", "future", "foreign"} <= fast[3].keys()
    assert fast[6] >= 1 and plain[6] >= 1
    # the compiled loop served the flight: far fewer returns to the interpreter than steps
    assert 0 < fast[5] < STEPS // 4 and plain[5] == 0


def test_a_signal_ends_the_compiled_loop_while_it_waits_in_a_flight(instance):
    """``python -m sitl --cpu 0`` (blocking, as gcs pins it) driven step after step by this
    test, then left waiting for the next controls inside the compiled loop (its resend
    timeout 5 s): SIGTERM interrupts the wait, and the process is gone well before it ends."""
    sim = subprocess.Popen([sys.executable, "-m", "sitl", "--instance", str(instance), "--cpu", "0",
                            "--resend-ms", "5000"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    fc = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    fc.bind(("127.0.0.1", 0))
    fc.settimeout(0.5)
    mav, rx = simlink.new_mavlink(1, 1), simlink.new_mavlink(255, 190)
    peer = ("127.0.0.1", simlink.sim_port(instance))
    try:
        deadline = time.monotonic() + 120
        while True:   # until it listens (its kernels load first)
            fc.sendto(bytes(mav.heartbeat_encode(2, 12, 0, 0, 0).pack(mav)), peer)
            try:
                _, stamp = _states(fc, rx)
                break
            except (TimeoutError, ConnectionRefusedError):
                assert time.monotonic() < deadline and sim.poll() is None, sim.stderr.read()
        fc.settimeout(10.0)
        for steps in range(1, 2001):   # lift-off and a climb: the compiled loop serves them
            fc.sendto(simlink.encode_controls(mav, stamp, (0.8,) * 4), peer)
            _, stamp = _states(fc, rx)
        time.sleep(0.3)                # it waits in recvfrom for controls that do not come
        stopped_at = time.monotonic()
        sim.send_signal(signal.SIGTERM)
        sim.wait(timeout=10)
        took = time.monotonic() - stopped_at
    finally:
        fc.close()
        if sim.poll() is None:
            sim.kill()
            sim.wait()
    assert sim.returncode == 0 and steps == 2000
    assert took < 1.0, f"{took:.3f} s from SIGTERM to exit (the wait's timeout is 5 s)"
