"""GIVEN ``python -m sitl`` started with the flags the README lists — --physics-hz,
--control-hz, --start-ned, --start-yaw-deg, --resend-ms — WHEN a scripted lockstep peer
drives it over UDP THEN each has its documented effect, checked against hand
computations: the first ODOMETRY is at the start position and heading, states are
stamped one control period apart, the RK4 step follows --physics-hz (a pure yaw spin-up
against its closed form: exact to float32 at 1 kHz, visibly off at 10 Hz), and a silent
peer gets the current state again every --resend-ms. Two simulator processes in all."""
from __future__ import annotations

import math
import socket
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from quadlib.simlink import f32s
from quadlib.vehicle import load_vehicle
from tests.mavpeer import Peer, start_sim, stop
from tests.pairs import claimed

P = load_vehicle()
C, D, IZ, M, G = P.thrust_coeff_n_s2, P.drag_coeff_n_m_s2, P.Iz_kg_m2, P.mass_kg, P.gravity_m_s2
START_NED, START_YAW_DEG = (1.0, 2.0, -50.0), 30.0
CONTROL_HZ = 10.0
RESEND_MS = 100.0
COMMON = ("--control-hz", f"{CONTROL_HZ:g}", "--start-ned", ",".join(f"{v:g}" for v in START_NED),
          "--start-yaw-deg", f"{START_YAW_DEG:g}")


@pytest.fixture(scope="module")
def coarse():
    """RK4 at 10 Hz (one step per 100 ms period) and a 100 ms re-send."""
    with claimed() as instance:
        sim = start_sim(instance, "--physics-hz", "10", "--resend-ms", f"{RESEND_MS:g}", *COMMON)
        try:
            yield instance
        finally:
            stop(sim)


@pytest.fixture(scope="module")
def fine():
    """RK4 at 1 kHz (a hundred steps per period)."""
    with claimed() as instance:
        sim = start_sim(instance, "--physics-hz", "1000", *COMMON)
        try:
            yield instance
        finally:
            stop(sim)


def heading_quaternion(heading_rad: float) -> np.ndarray:
    """FRD → NED quaternion (w, x, y, z) of a level vehicle heading ``heading_rad`` from North."""
    return np.array([math.cos(heading_rad / 2), 0.0, 0.0, math.sin(heading_rad / 2)])


def test_start_ned_and_start_yaw_deg_set_the_first_state(coarse):
    peer = Peer(coarse)
    try:
        s = peer.reset_sim()
    finally:
        peer.close()
    assert s.time_usec == 0 and not s.landed                 # 50 m up: in the air
    assert s.pos_ned_m == f32s(START_NED) and s.vel_ned_m_s == (0.0, 0.0, 0.0)
    assert s.q_ned_frd == f32s(tuple(heading_quaternion(math.radians(START_YAW_DEG))))


# Rotors 2 and 4 at Ω_max, 1 and 3 stopped: yaw torque N = d (Ω2² + Ω4²) about body z-up, and
# thrust 2 c Ω_max² straight up; no other moment acts (ω ∥ z_B ∥ rotor momentum). So the
# heading (clockwise from North, NED) falls as ψ0 − ½ (N / Iz) t², and the height rises with
# constant acceleration (2 c Ω_max² − m g) / m. Controls are Ω/Ω_max.
SPIN = (0.0, 1.0, 0.0, 1.0)
ALPHA = 2 * D * P.max_rotor_speed_rad_s ** 2 / IZ
CLIMB = (2 * C * P.max_rotor_speed_rad_s ** 2 - M * G) / M


def spin_up(instance, periods=10):
    peer = Peer(instance)
    try:
        return peer.fly(lambda k, s: SPIN, periods, first=peer.reset_sim())
    finally:
        peer.close()


def attitude_error(samples) -> float:
    worst = 0.0
    for s in samples:
        t = s.time_usec * 1e-6
        want = heading_quaternion(math.radians(START_YAW_DEG) - 0.5 * ALPHA * t * t)
        got = np.array(s.q_ned_frd)
        worst = max(worst, min(np.abs(got - want).max(), np.abs(got + want).max()))
    return worst


def height_error(samples) -> float:
    return max(abs(-s.pos_ned_m[2] - (-START_NED[2] + 0.5 * CLIMB * (s.time_usec * 1e-6) ** 2)) for s in samples)


def test_control_hz_sets_the_period_each_answer_advances(coarse, fine):
    for instance in (coarse, fine):
        samples = spin_up(instance)
        assert [s.time_usec for s in samples] == [round(k * 1e6 / CONTROL_HZ) for k in range(11)]


def test_physics_hz_sets_the_rk4_step(coarse, fine):
    """One second of spin-up: 5.9 rad of heading change, 11.8 rad/s at the end."""
    exact, coarse_err = attitude_error(spin_up(fine)), attitude_error(spin_up(coarse))
    assert exact < 1e-6           # 1 ms steps: the closed form to float32's resolution (measured 2.7e-8)
    assert coarse_err > 1e-4      # one 100 ms step per period: RK4's own error shows (measured 7.9e-4)
    # the height is a parabola, which RK4 integrates exactly at any step
    assert height_error(spin_up(fine)) < 1e-5 and height_error(spin_up(coarse)) < 1e-5


def test_resend_ms_is_the_silence_after_which_the_state_is_sent_again(coarse):
    """Five re-sends to a peer that stays silent after its reset command: they cannot all
    have come sooner than five --resend-ms after that command (the default, 10 ms, would
    bring them within 50 ms). A late reader only makes the span longer."""
    resends = 5
    peer = Peer(coarse)
    codec = mavlink.MAVLink(None)
    got, t_last = 0, None
    try:
        t_command = time.monotonic()
        first = peer.reset_sim()           # the reset's own t = 0 state
        peer.sock.settimeout(0.05)
        deadline = time.monotonic() + 20
        while got < resends and time.monotonic() < deadline:      # say nothing, count what comes
            try:
                data, _ = peer.sock.recvfrom(65536)
            except socket.timeout:
                continue
            if any(m.get_type() == "ODOMETRY" and m.time_usec == 0 for m in codec.parse_buffer(data) or []):
                got, t_last = got + 1, time.monotonic()
    finally:
        peer.close()
    assert first.time_usec == 0 and got == resends       # it does re-send while we are silent
    assert t_last - t_command >= resends * RESEND_MS / 1000
