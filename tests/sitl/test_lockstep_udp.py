"""GIVEN the simulator process WHEN a scripted peer drives it over real UDP THEN lockstep
holds, losses and pacing change no bit, reset restores the start, junk is survived."""
from __future__ import annotations

import math
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from quadlib import simlink
from quadlib.simlink import f32, sim_port
from quadlib.vehicle import load_vehicle
from sitl import telemetry
from sitl.world import SimVehicle
from tests.mavpeer import Peer, start_sim, stop

HOVER = load_vehicle().hover_rotor_speed_rad_s / load_vehicle().max_rotor_speed_rad_s


def script(k, sample):
    """Lift off, then a roll and yaw doublet: exercises ground, thrust and all moments."""
    if k < 60:
        return (0.8, 0.8, 0.8, 0.8)
    if k < 120:
        return (HOVER, HOVER * 0.99, HOVER, HOVER * 1.01)
    return (HOVER * 1.005, HOVER, HOVER * 1.005, HOVER)


def in_process(steps: int):
    """The same script against sitl.world directly: the reference trajectory."""
    v = SimVehicle(load_vehicle())
    rng = telemetry.noise_generator(v)
    out = [telemetry.sample(v, 0, rng)]
    for k in range(steps):
        controls = [f32(c) for c in script(k, out[-1])]  # what a float32 MAVLink field carries
        v.advance(telemetry.rotor_command(v, controls), 0.004)
        out.append(telemetry.sample(v, (k + 1) * 4000, rng))
    return out


@pytest.fixture
def sim(request):
    procs = []

    def launch(instance, *extra):
        p = start_sim(instance, *extra)
        procs.append(p)
        return p
    yield launch
    for p in procs:
        stop(p)


def fly(instance, steps, loss=0.0):
    peer = Peer(instance, loss=loss, seed=7)
    try:
        return peer.fly(script, steps)
    finally:
        peer.close()


def test_lockstep_matches_in_process_world_bit_for_bit(sim, instance):
    sim(instance)
    got = fly(instance, 200)
    want = in_process(200)
    assert [s.time_usec for s in got] == [k * 4000 for k in range(201)]
    assert got == want
    assert got[-1].pos_ned_m[2] < -0.05  # it lifted off (NED z negative is up)


@pytest.mark.parametrize("pin", [(), ("--cpu", "0")], ids=["spinning", "blocking-in-recv"])
def test_five_percent_loss_both_ways_gives_identical_trajectory(sim, instance, pin):
    proc = sim(instance, "--loss", "0.05", "--loss-seed", "3", "--resend-ms", "3", *pin)
    got = fly(instance, 200, loss=0.05)
    assert got == in_process(200)
    err = stop(proc)
    assert "dropped_in" in err and "dropped_out" in err and "resent" in err


def test_speedup_one_paces_to_wall_clock_without_changing_bits(sim, instance):
    sim(instance, "--speedup", "1")
    peer = Peer(instance, seed=7)
    try:
        first = peer.connect()
        t0 = time.monotonic()
        got = peer.fly(script, 125, first=first)  # 0.5 s of simulated time after the first state
        wall = time.monotonic() - t0
    finally:
        peer.close()
    assert got == in_process(125)
    assert 0.49 <= wall <= 1.0    # real time: not faster, and not more than twice as slow under load


def test_reset_returns_initial_state(sim, instance):
    sim(instance)
    peer = Peer(instance)
    first = peer.connect()
    samples = peer.fly(script, 80, first=first)
    assert samples[-1] != first
    again = peer.reset_sim()
    assert again == first
    assert any(m.get_type() == "COMMAND_ACK" and m.result == 0 for m in peer.other)
    assert peer.fly(script, 80, first=again) == samples
    peer.close()


@pytest.mark.parametrize("pin", [(), ("--cpu", "0")], ids=["spinning", "blocking-in-recv"])
def test_garbage_and_bad_controls_are_survived_and_reported_once(sim, instance, pin):
    proc = sim(instance, *pin)
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for n in range(50):
        junk.sendto(bytes([0xFD, n, 0, 0, 0]) + bytes(range(n)), ("127.0.0.1", sim_port(instance)))
        junk.sendto(b"\x00" * n, ("127.0.0.1", sim_port(instance)))
    peer = Peer(instance)
    nan_first = lambda k, s: (math.nan, math.inf, -3.0, 7.0) if k < 5 else script(k, s)  # noqa: E731
    samples = peer.fly(nan_first, 20)
    peer.close()
    assert len(samples) == 21 and proc.poll() is None
    err = stop(proc)
    assert err.count("malformed datagram") == 1
    assert err.count("non-finite rotor command") == 1
    assert err.count("outside [0, 1] clamped") == 1


def test_bad_vehicle_file_is_refused_naming_the_key(tmp_path, instance):
    bad = tmp_path / "bad.yaml"
    text = (load_vehicle.__globals__["DEFAULT_VEHICLE"]).read_text().replace("mass_kg: 0.65", "mass_kg: -1")
    bad.write_text(text)
    proc = start_sim(instance, "--vehicle", str(bad), wait=False)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 2
    assert err.strip().count("\n") == 0 and "mass_kg" in err and "negative" in err


def test_a_second_peer_cannot_reset_step_or_steal_a_vehicle_in_flight(sim, instance):
    """GIVEN a peer flying the simulator WHEN another process sends a reset, controls and a
    heartbeat THEN the reset gets COMMAND_ACK DENIED, the controls step nothing, the state
    stream stays with the flying peer, and its trajectory is the clean one; once the flight
    has been idle for DRIVER_HOLD_S, the other may reset it."""
    from sitl.server import DRIVER_HOLD_S

    proc = sim(instance)
    flyer, other = Peer(instance), Peer(instance)
    try:
        first = flyer.connect()
        half = flyer.fly(script, 60, first=first)
        other.send(bytes(other.mav.command_long_encode(simlink.SIM_SYSTEM_ID, simlink.SIM_COMPONENT_ID,
                                                       mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0,
                                                       1, 0, 0, 0, 0, 0, 0).pack(other.mav)), lossy=False)
        other.send(simlink.encode_controls(other.mav, half[-1].time_usec, (1.0, 1.0, 1.0, 1.0)), lossy=False)
        other.send(bytes(other.mav.heartbeat_encode(6, 8, 0, 0, 0).pack(other.mav)), lossy=False)
        ack = None
        end = time.monotonic() + 2
        while ack is None and time.monotonic() < end:
            try:
                data, _ = other.sock.recvfrom(65536)
            except socket.timeout:
                continue
            ack = next((m for m in simlink.parse_datagram(other.mav, data)[0] if m.get_type() == "COMMAND_ACK"), None)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_DENIED
        rest = flyer.fly(lambda k, smp: script(k + 60, smp), 60, first=half[-1])
        assert half + rest[1:] == in_process(120)
        time.sleep(DRIVER_HOLD_S + 0.2)
        assert other.reset_sim() == first
    finally:
        flyer.close()
        other.close()
    assert "is flying the vehicle" in stop(proc)
