"""Ground contact, crash, motor lag and disturbances against closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadlib.vehicle import Disturbances, load_vehicle
from sitl import telemetry
from sitl.world import Contact, SimVehicle

P = load_vehicle()
HOVER = P.hover_rotor_speed_rad_s


@pytest.mark.parametrize("omega", [0.0, 0.9 * HOVER, HOVER])
def test_vehicle_without_enough_thrust_rests_on_the_ground_exactly(omega):
    v = SimVehicle(P, start_position_m=(3.0, 0.0, 0.0), start_yaw_rad=0.4)
    start = list(v.x[0:13])
    v.advance((omega,) * 4, 5.0)
    assert list(v.x[0:13]) == start and v.contact is Contact.LANDED


def test_lifts_off_when_thrust_exceeds_weight():
    v = SimVehicle(P)
    v.advance((1.05 * HOVER,) * 4, 1.0)
    a = 4 * P.thrust_coeff_n_s2 * (1.05 * HOVER) ** 2 / P.mass_kg - P.gravity_m_s2
    assert v.contact is Contact.AIRBORNE
    assert v.x[2] == pytest.approx(0.5 * a * 1.0 ** 2, rel=1e-3)


def test_gentle_touchdown_is_detected_and_does_not_bounce():
    v = SimVehicle(P, start_position_m=(0.0, 0.0, 0.1))
    v.advance((0.95 * HOVER,) * 4, 2.0)  # sinks at ~0.1 g, touches at under 1 m/s
    assert v.contact is Contact.LANDED and v.touchdowns == 1
    assert v.x[2] == 0.0 and list(v.x[3:6]) == [0.0, 0.0, 0.0]
    v.advance((0.95 * HOVER,) * 4, 2.0)
    assert v.x[2] == 0.0 and v.touchdowns == 1


def test_hard_impact_is_a_crash_and_freezes_the_vehicle():
    v = SimVehicle(P, start_position_m=(0.0, 0.0, 1.0))
    v.advance((0.0,) * 4, 1.0)  # hits at √(2 g) = 4.4 m/s
    assert v.contact is Contact.CRASHED
    assert v.impact_speed_m_s == pytest.approx(math.sqrt(2 * P.gravity_m_s2), rel=2e-2)
    s = telemetry.sample(v, 0)
    assert s.crashed and s.landed


def test_motor_lag_is_first_order_with_the_file_time_constant():
    tau = 0.05
    v = SimVehicle(P.replace(motor_time_constant_s=tau), start_position_m=(0, 0, 50.0))
    v.x[13:17] = [HOVER] * 4
    v.advance((HOVER + 40.0,) * 4, 0.1)
    want = HOVER + 40.0 * (1 - math.exp(-0.1 / tau))
    assert v.omega_rotor == pytest.approx((want,) * 4, abs=1e-6)


def test_commands_saturate_to_zero_and_max():
    v = SimVehicle(P)
    assert v.saturate((-5.0, 1e9, math.nan, 100.0)) == (0.0, P.max_rotor_speed_rad_s, 0.0, 100.0)


def test_constant_wind_with_linear_drag_drags_a_hovering_vehicle_exponentially():
    k = 0.2
    d = Disturbances(wind_ned_m_s=(0.0, 2.0, 0.0), drag_linear_n_s_m=k)  # 2 m/s from the West
    v = SimVehicle(P.replace(disturbances=d), start_position_m=(0, 0, 10.0))
    v.advance((HOVER,) * 4, 3.0)
    m = P.mass_kg
    vx = 2.0 * (1 - math.exp(-k * 3.0 / m))
    x = 2.0 * (3.0 - m / k * (1 - math.exp(-k * 3.0 / m)))
    assert v.x[3] == pytest.approx(vx, abs=1e-9)
    assert v.x[0] == pytest.approx(x, abs=1e-9)


def test_gusts_are_seeded_and_have_the_requested_spread():
    def run(seed):
        d = Disturbances(gust_std_m_s=0.5, gust_time_constant_s=0.2, drag_quadratic_n_s2_m2=0.05, seed=seed)
        v = SimVehicle(P.replace(disturbances=d), start_position_m=(0, 0, 10.0))
        gusts = []
        for _ in range(200):
            v.advance((HOVER,) * 4, 0.1)
            gusts.append(v.gust_world_m_s)
        return v.x.copy(), np.array(gusts)

    xa, ga = run(0)
    xb, gb = run(0)
    xc, _ = run(1)
    assert np.array_equal(xa, xb) and not np.array_equal(xa, xc)
    assert np.std(ga) == pytest.approx(0.5, rel=0.15)


def test_true_mass_differing_from_the_file_sinks_at_the_closed_form_rate():
    d = Disturbances(true_mass_scale=1.2)
    v = SimVehicle(P.replace(disturbances=d), start_position_m=(0, 0, 10.0))
    v.advance((HOVER,) * 4, 1.0)  # nominal hover speed holds only 1/1.2 of the weight
    a = P.gravity_m_s2 * (1 / 1.2 - 1)
    assert v.x[2] == pytest.approx(10.0 + 0.5 * a, abs=1e-9)


def test_state_noise_is_seeded_and_scaled():
    d = Disturbances(noise_position_std_m=0.02, seed=5)
    v = SimVehicle(P.replace(disturbances=d), start_position_m=(0, 0, 1.0))
    a = [telemetry.sample(v, 0, telemetry.noise_generator(v)) for _ in range(2)]
    assert a[0] == a[1]
    rng = telemetry.noise_generator(v)
    z = np.array([telemetry.sample(v, 0, rng).pos_ned_m[2] for _ in range(2000)])
    assert np.std(z) == pytest.approx(0.02, rel=0.1) and np.mean(z) == pytest.approx(-1.0, abs=2e-3)


def test_reset_restores_state_and_generators_bit_for_bit():
    d = Disturbances(gust_std_m_s=0.5, drag_linear_n_s_m=0.1, seed=3)
    v = SimVehicle(P.replace(disturbances=d), start_position_m=(0, 0, 0))
    v.advance((1.1 * HOVER,) * 4, 2.0)
    first = list(v.x)
    v.reset()
    v.advance((1.1 * HOVER,) * 4, 2.0)
    assert list(v.x) == first


def test_compiled_state_report_equals_the_plain_one_bit_for_bit():
    """GIVEN random states (attitudes all round the sphere, any velocity and rates) THEN the
    compiled report (sitl.kernel.state_sample) carries the plain path's float32 values."""
    import struct

    rng = np.random.default_rng(5)
    v = SimVehicle(load_vehicle(), start_position_m=(0.0, 0.0, 1.0))
    for _ in range(2000):
        q = rng.normal(size=4)
        v.x[:] = np.concatenate([rng.normal(0, 5, 6), q / np.linalg.norm(q), rng.normal(0, 3, 3), rng.uniform(0, 320, 4)])
        a, b = telemetry.sample(v, 7, None), telemetry.sample_plain(v, 7, None)
        flat = lambda s: (*s.pos_ned_m, *s.vel_ned_m_s, *s.q_ned_frd, *s.rates_frd_rad_s)  # noqa: E731
        assert struct.pack("<13d", *flat(a)) == struct.pack("<13d", *flat(b))
        assert (a.landed, a.crashed, a.time_usec) == (b.landed, b.crashed, b.time_usec)


def test_quadratic_drag_on_a_yawed_vehicle_acts_against_its_world_velocity():
    """Drag is computed in the body frame (Rᵀ of the air velocity): yawed 0.7 rad, level, at
    hover thrust, coasting 5 m/s East in still air, the vehicle still slows along East only,
    as m v̇ = −k v² gives: v = v0 / (1 + k v0 t / m)."""
    k, v0 = 0.05, 5.0
    p = load_vehicle()
    v = SimVehicle(p.replace(disturbances=Disturbances(drag_quadratic_n_s2_m2=k)), start_position_m=(0.0, 0.0, 1000.0),
                   start_yaw_rad=0.7)
    v.x[3] = v0
    hover = (p.hover_rotor_speed_rad_s,) * 4
    for n in range(1, 6):
        v.advance(hover, 0.3)
        assert v.x[3] == pytest.approx(v0 / (1 + k * v0 * 0.3 * n / p.mass_kg), abs=1e-9)
        assert v.x[4] == pytest.approx(0.0, abs=1e-12)
