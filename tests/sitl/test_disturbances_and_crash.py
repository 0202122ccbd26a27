"""GIVEN the simulator (in process for the physics, as its own process over UDP for what it
reports) WHEN the vehicle file turns on state noise or quadratic drag, or the vehicle
touches the ground upside down THEN a reset re-seeds the noise so two flights report the
same samples (and another ``seed`` other samples), quadratic drag follows its closed
forms, and an upside-down touchdown is a crash — even a slow one — reported by STATUSTEXT
and ODOMETRY quality = −1, after which the vehicle is frozen."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from quadlib.simlink import f32s
from quadlib.vehicle import DEFAULT_VEHICLE, Disturbances, load_vehicle
from sitl.world import Contact, SimVehicle
from tests.mavpeer import Peer, start_sim, stop

P = load_vehicle()
M, G = P.mass_kg, P.gravity_m_s2
HOVER = P.hover_rotor_speed_rad_s
HOVER_CMD = HOVER / P.max_rotor_speed_rad_s
NOISE = {"noise_position_std_m": 0.01, "noise_velocity_std_m_s": 0.02, "noise_attitude_std_rad": 0.005,
         "noise_rate_std_rad_s": 0.01}


def vehicle_file(tmp_path, name, disturbances: dict = None, **top) -> str:
    text = DEFAULT_VEHICLE.read_text()
    for key, value in top.items():
        old = next(line for line in text.splitlines() if line.startswith(f"{key}:"))
        text = text.replace(old, f"{key}: {value}")
    if disturbances:
        text += "disturbances:\n" + "".join(f"  {k}: {v}\n" for k, v in disturbances.items())
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return str(path)


# -- noise, re-seeded by a reset --------------------------------------------------------

REST_STEPS = 60


def open_loop(k, sample):
    """Rest on the ground, then climb: commands that never look at the (noisy) state."""
    return (0.0,) * 4 if k < REST_STEPS else (0.8,) * 4


def noisy_flights(instance, path, steps=120):
    """(first flight, flight after a reset) of the simulator with vehicle file ``path``."""
    sim = start_sim(instance, "--vehicle", path, "--start-ned", "0,3,0")
    peer = Peer(instance)
    try:
        first = peer.fly(open_loop, steps)
        again = peer.fly(open_loop, steps, first=peer.reset_sim())
    finally:
        peer.close()
        stop(sim)
    return first, again


def test_a_reset_reseeds_the_noise_so_two_flights_report_identical_samples_and_another_seed_differs(tmp_path,
                                                                                                     instance):
    first, again = noisy_flights(instance, vehicle_file(tmp_path, "seed4", {**NOISE, "seed": 4}))
    assert [s.time_usec for s in first] == [k * 4000 for k in range(len(first))]
    assert again == first                       # every float of every sample, and the landed flags
    # the noise is really on: at rest on the ground the reports scatter around (N, E, D) = (0, 3, 0)
    rest = np.array([s.pos_ned_m for s in first[:REST_STEPS]])
    assert np.std(rest - (0.0, 3.0, 0.0)) == pytest.approx(NOISE["noise_position_std_m"], rel=0.3)
    assert first[-1].pos_ned_m[2] < -0.05       # and it climbed
    other, _ = noisy_flights(instance, vehicle_file(tmp_path, "seed5", {**NOISE, "seed": 5}))
    assert [s.time_usec for s in other] == [s.time_usec for s in first]
    assert sum(a.pos_ned_m != b.pos_ned_m for a, b in zip(first, other)) == len(first)


# -- quadratic drag ---------------------------------------------------------------------

K = 0.05   # drag_quadratic_n_s2_m2, N·s²/m²


def drag_vehicle(**d):
    return SimVehicle(P.replace(disturbances=Disturbances(drag_quadratic_n_s2_m2=K, **d)),
                      start_position_m=(0.0, 0.0, 1000.0))


def test_quadratic_drag_decelerates_a_coasting_vehicle_as_v0_over_1_plus_k_v0_t_over_m():
    """Level, thrust = weight, 5 m/s East in still air: m v̇ = −k v²."""
    v0 = 5.0
    v = drag_vehicle()
    v.x[3] = v0                                   # body x is East at yaw 0
    for k in range(1, 11):
        v.advance((HOVER,) * 4, 0.3)
        t = 0.3 * k
        assert v.x[3] == pytest.approx(v0 / (1 + K * v0 * t / M), abs=1e-9)
        assert v.x[0] == pytest.approx(M / K * math.log(1 + K * v0 * t / M), abs=1e-9)
    assert v.x[3] < 0.6 * v0


def test_quadratic_drag_gives_a_falling_vehicle_the_terminal_velocity_sqrt_mg_over_k():
    """Rotors off, from rest: m v̇ = −m g + k v² → v = −v_t tanh(g t / v_t), v_t = √(m g / k)."""
    vt = math.sqrt(M * G / K)
    v = drag_vehicle()
    for k in range(1, 9):
        v.advance((0.0,) * 4, 1.0)
        t = float(k)
        assert v.x[5] == pytest.approx(-vt * math.tanh(G * t / vt), abs=1e-8)
        assert v.x[2] == pytest.approx(1000.0 - vt * vt / G * math.log(math.cosh(G * t / vt)), abs=1e-7)
    assert -v.x[5] == pytest.approx(vt, rel=1e-3)      # 8 s in, at the terminal velocity


def test_quadratic_drag_acts_on_the_velocity_relative_to_the_air():
    """Hovering in a steady 2 m/s wind from the West: the air speed u = w − v decays as
    w / (1 + k w t / m), so the vehicle is carried East at v = w − that."""
    w = 2.0
    v = drag_vehicle(wind_ned_m_s=(0.0, w, 0.0))
    for k in range(1, 11):
        v.advance((HOVER,) * 4, 0.5)
        t = 0.5 * k
        assert v.x[3] == pytest.approx(w - w / (1 + K * w * t / M), abs=1e-9)
        assert v.x[0] == pytest.approx(w * t - M / K * math.log(1 + K * w * t / M), abs=1e-9)


# -- the upside-down crash --------------------------------------------------------------

@pytest.mark.parametrize("quaternion, contact", [
    ((1.0, 0.0, 0.0, 0.0), Contact.LANDED),      # upright: a gentle touchdown
    ((0.0, 1.0, 0.0, 0.0), Contact.CRASHED),     # rolled over by π: a crash
    ((math.cos(1.0), math.sin(1.0), 0.0, 0.0), Contact.CRASHED),   # rolled 2 rad (115°): past 90°, a crash
])
def test_touching_the_ground_upside_down_is_a_crash_even_at_walking_pace(quaternion, contact):
    v = SimVehicle(P, start_position_m=(0.0, 0.0, 0.02))   # 2 cm up: it touches at √(2 g h) = 0.63 m/s
    v.x[6:10] = quaternion
    v.advance((0.0,) * 4, 0.5)
    assert math.sqrt(2 * G * 0.02) < P.crash_speed_m_s
    assert v.contact is contact and v.x[2] == 0.0


def roll_over():
    """A lockstep script that climbs, rolls the vehicle over and cuts the motors so it
    falls on its back; full thrust (which a frozen vehicle must ignore) once it crashed."""
    phase = ["climb"]

    def script(k, s):
        w, x, y, z = s.q_ned_frd
        down_down = 1 - 2 * (x * x + y * y)        # R33 of FRD → NED: +1 upright, −1 on its back
        if s.crashed:
            phase[0] = "crashed"
        elif phase[0] == "climb" and -s.pos_ned_m[2] > 1.0:
            phase[0] = "roll"
        elif phase[0] == "roll" and down_down < 0:
            phase[0] = "brake"
        elif phase[0] == "brake" and s.rates_frd_rad_s[0] <= 0:
            phase[0] = "off"
        return {"climb": (1.0,) * 4, "roll": (0.5, 0.0, 0.5, 1.0), "brake": (0.5, 1.0, 0.5, 0.0),
                "off": (0.0,) * 4, "crashed": (1.0,) * 4}[phase[0]]
    return script


def raw_states(peer, seconds=0.5):
    """ODOMETRY messages re-sent by the simulator while we stay silent, decoded by pymavlink alone."""
    codec = mavlink.MAVLink(None)
    codec.robust_parsing = True
    found, texts = [], []
    peer.sock.settimeout(seconds)
    try:
        while len(found) < 3:
            data, _ = peer.sock.recvfrom(65536)
            for m in codec.parse_buffer(data) or []:
                if m.get_type() == "ODOMETRY":
                    found.append(m)
                elif m.get_type() == "STATUSTEXT":
                    texts.append(m.text)
    except TimeoutError:
        pass
    return found, texts


def test_an_upside_down_touchdown_is_a_crash_reported_by_statustext_and_quality_minus_1_then_frozen(tmp_path,
                                                                                                    instance):
    # a crash speed no fall here can reach: only the attitude can make this touchdown a crash
    sim = start_sim(instance, "--vehicle", vehicle_file(tmp_path, "tough", crash_speed_m_s=50.0))
    peer = Peer(instance)
    try:
        samples = peer.fly(roll_over(), 500)
        resent, _ = raw_states(peer)
    finally:
        peer.close()
        err = stop(sim)
    # started without --start-yaw-deg: the default heading, 90° (East, the paper's ψ = 0)
    assert samples[0].q_ned_frd == f32s((math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)))
    crash = next(i for i, s in enumerate(samples) if s.crashed)
    before, at = samples[crash - 1], samples[crash]
    w, x, y, z = before.q_ned_frd
    assert 1 - 2 * (x * x + y * y) < 0                   # on its back just before the ground
    assert before.pos_ned_m[2] > -0.1 and abs(before.vel_ned_m_s[2]) < 50.0
    assert all(not s.crashed for s in samples[:crash]) and all(s.crashed for s in samples[crash:])
    texts = [m.text for m in peer.other if m.get_type() == "STATUSTEXT"]
    assert any(t.startswith(f"SIM: crash at t={at.time_usec / 1e6:.3f}s") for t in texts), texts
    # frozen: full thrust for the rest of the run moves nothing, while time goes on
    after = samples[crash:]
    assert len(after) > 50 and [s.time_usec for s in after] == [at.time_usec + 4000 * j for j in range(len(after))]
    assert all(s.pos_ned_m == at.pos_ned_m and s.q_ned_frd == at.q_ned_frd for s in after)
    assert all(s.vel_ned_m_s == (0.0, 0.0, 0.0) and s.rates_frd_rad_s == (0.0, 0.0, 0.0) for s in after)
    assert at.pos_ned_m[2] == 0.0
    assert resent and all(m.quality == -1 for m in resent)
    assert resent[-1].time_usec == samples[-1].time_usec and resent[-1].q == list(at.q_ned_frd)
    assert "Traceback" not in err
