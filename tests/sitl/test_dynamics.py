"""The full model against closed forms, hand-derived signs, eq 20 and scipy's DOP853."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from quadlib import frames
from quadlib.vehicle import load_vehicle
from sitl import dynamics
from sitl.dynamics import RigidBody
from sitl.world import Contact, SimVehicle

P = load_vehicle()
HOVER = P.hover_rotor_speed_rad_s
G = P.gravity_m_s2


def test_hover_holds_position_for_ten_seconds():
    v = SimVehicle(P, start_position_m=(1.0, -2.0, 2.0))
    v.advance((HOVER,) * 4, 10.0)
    drift = math.dist(v.x[0:3], (1.0, -2.0, 2.0))
    assert drift < 1e-9
    assert v.contact is Contact.AIRBORNE


def test_free_fall_from_ten_metres_follows_the_parabola_until_impact():
    v = SimVehicle(P, start_position_m=(0.0, 0.0, 10.0))
    t_hit = math.sqrt(2 * 10.0 / G)
    for k in range(1, int(t_hit / 0.004)):
        v.advance((0.0,) * 4, 0.004)
        t = k * 0.004
        assert v.x[2] == pytest.approx(10.0 - G * t * t / 2, abs=1e-9)
    v.advance((0.0,) * 4, 0.1)
    assert v.contact is Contact.CRASHED  # 14 m/s is far over the 2 m/s crash speed
    assert v.impact_speed_m_s == pytest.approx(G * t_hit, rel=1e-3)
    frozen = list(v.x)
    v.advance((HOVER * 1.4,) * 4, 1.0)
    assert list(v.x[0:13]) == frozen[0:13]


@pytest.mark.parametrize("rotor, axis, sign", [
    (0, 1, -1),  # rotor 1 (front) up: nose up, q̇ < 0 (θ > 0 is nose down)
    (2, 1, +1),  # rotor 3 (back)
    (1, 0, -1),  # rotor 2 (−y): right side up, ṗ < 0
    (3, 0, +1),  # rotor 4 (+y)
])
def test_single_rotor_increase_tilts_the_way_the_layout_says(rotor, axis, sign):
    body = RigidBody.from_params(P)
    omega = [HOVER] * 4
    omega[rotor] += 10.0
    d = dynamics.derivative(body, dynamics.initial_state((0, 0, 5)), omega)
    ang = d[10:13]
    inertia = (P.Ix_kg_m2, P.Iy_kg_m2)[axis]
    want = sign * P.arm_length_m * P.thrust_coeff_n_s2 * ((HOVER + 10) ** 2 - HOVER ** 2) / inertia
    assert ang[axis] == pytest.approx(want, rel=1e-12)
    yaw_sign = -1 if rotor in (0, 2) else +1  # 1 and 3 spin CCW: their drag yaws the body CW
    want_r = yaw_sign * P.drag_coeff_n_m_s2 * ((HOVER + 10) ** 2 - HOVER ** 2) / P.Iz_kg_m2
    assert ang[2] == pytest.approx(want_r, rel=1e-12)


def _euler_rates(x):
    phi, theta, _ = frames.euler_zyx_from_quat(*x[6:10])
    p, q, r = x[10:13]
    return np.array([p + (q * math.sin(phi) + r * math.cos(phi)) * math.tan(theta),
                     q * math.cos(phi) - r * math.sin(phi),
                     (q * math.sin(phi) + r * math.cos(phi)) / math.cos(theta)])


def _world_vel(x):
    R = np.array(frames.rotation_from_quat(*x[6:10])).reshape(3, 3)
    return R @ np.array(x[3:6])


def full_model_accelerations(x, omega):
    """(φ̈, θ̈, ψ̈, z̈, ẍ, ÿ) of the full model by central differences of its own flow."""
    body = RigidBody.from_params(P)
    h = 1e-6
    d = np.array(dynamics.derivative(body, x, omega))
    xp = list(np.array(x) + h * d)
    xm = list(np.array(x) - h * d)
    eta = (_euler_rates(xp) - _euler_rates(xm)) / (2 * h)
    lin = (_world_vel(xp) - _world_vel(xm)) / (2 * h)
    return np.array([eta[0], eta[1], eta[2], lin[2], lin[0], lin[1]])


def eq20_accelerations(x, omega):
    """(ẋ2, ẋ4, ẋ6, ẋ8, ẋ10, ẋ12) of the paper's control model, eq 20–23."""
    phi, theta, psi = frames.euler_zyx_from_quat(*x[6:10])
    dphi, dtheta, dpsi = _euler_rates(x)
    c, d, l = P.thrust_coeff_n_s2, P.drag_coeff_n_m_s2, P.arm_length_m
    Ix, Iy, Iz, JR, m = P.Ix_kg_m2, P.Iy_kg_m2, P.Iz_kg_m2, P.rotor_inertia_kg_m2, P.mass_kg
    s = [o * o for o in omega]
    U1, U2, U3, U4 = c * sum(s), c * (s[3] - s[1]), c * (s[2] - s[0]), d * (s[1] + s[3] - s[0] - s[2])
    Om = omega[1] + omega[3] - omega[0] - omega[2]
    ux = math.cos(phi) * math.sin(theta) * math.cos(psi) + math.sin(phi) * math.sin(psi)
    uy = math.cos(phi) * math.sin(theta) * math.sin(psi) - math.sin(phi) * math.cos(psi)
    return np.array([(Iy - Iz) / Ix * dtheta * dpsi - JR / Ix * Om * dtheta + l / Ix * U2,
                     (Iz - Ix) / Iy * dphi * dpsi + JR / Iy * Om * dphi + l / Iy * U3,
                     (Ix - Iy) / Iz * dphi * dtheta + U4 / Iz,
                     -G + math.cos(phi) * math.cos(theta) / m * U1,
                     ux * U1 / m, uy * U1 / m])


def _state(euler, rates, vel_body=(0.3, -0.2, 0.1)):
    x = dynamics.initial_state((0, 0, 5))
    x[6:10] = frames.quat_from_euler_zyx(*euler)
    x[3:6] = vel_body
    x[10:13] = rates
    return x


OMEGA = (HOVER - 6.0, HOVER + 3.0, HOVER - 2.0, HOVER + 6.0)


def test_full_model_agrees_with_eq20_at_small_angles_and_rates():
    x = _state((0.001, -0.0008, 0.3), (0.002, -0.001, 0.0015))
    full, simple = full_model_accelerations(x, OMEGA), eq20_accelerations(x, OMEGA)
    assert np.all(np.abs(full - simple) <= 0.01 * np.abs(simple) + 1e-6)


def test_full_model_departs_from_eq20_at_large_angles_and_rates():
    x = _state((0.7, -0.6, 0.3), (2.5, -2.0, 3.0))
    full, simple = full_model_accelerations(x, OMEGA), eq20_accelerations(x, OMEGA)
    assert np.max(np.abs(full - simple) / (np.abs(simple) + 1e-3)) > 0.2


def test_gyroscopic_moment_is_minus_omega_cross_rotor_momentum():
    """Equal opposite rotors (no U2, U3) but Ω ≠ 0: only eq 17 and Coriolis act on ṗ, q̇.

    The rigid body gives ṗ = +J_R Ω q / Ix, the opposite sign of eq 20's a2 Ω x4 with
    a2 = −J_R/Ix (README: "Gyroscopic sign"); the magnitude is 0.3 % of U2's authority."""
    body = RigidBody.from_params(P)
    omega = (HOVER - 20.0, HOVER + 20.0, HOVER - 20.0, HOVER + 20.0)
    Om = omega[1] + omega[3] - omega[0] - omega[2]
    x = _state((0.0, 0.0, 0.0), (0.2, 0.1, 0.0), vel_body=(0, 0, 0))
    d = dynamics.derivative(body, x, omega)
    JR = P.rotor_inertia_kg_m2
    assert d[10] == pytest.approx(+JR * Om * 0.1 / P.Ix_kg_m2, rel=1e-9)
    assert d[11] == pytest.approx(-JR * Om * 0.2 / P.Iy_kg_m2, rel=1e-9)


def _command(k):
    """A 5 s manoeuvre: doublets on every axis, held per 4 ms control period."""
    t = k * 0.004
    return (HOVER * (1 + 0.02 * math.sin(3 * t)), HOVER * (1 + 0.015 * math.cos(2 * t)),
            HOVER * (1 - 0.01 * math.sin(5 * t)), HOVER * (1 + 0.01 * math.sin(t)))


def test_rk4_matches_dop853_over_a_five_second_manoeuvre():
    body = RigidBody.from_params(P)
    x = dynamics.initial_state((0.0, 0.0, 20.0))
    y = np.array(x)
    for k in range(1250):
        cmd = _command(k)
        for _ in range(4):
            x = dynamics.rk4_step(body, x, cmd, 0.001)
        sol = solve_ivp(lambda t, s: dynamics.derivative(body, s, cmd), (0, 0.004), y,
                        method="DOP853", rtol=1e-10, atol=1e-12)
        y = sol.y[:, -1]
    assert math.dist(x[0:3], y[0:3]) < 1e-6
    assert math.dist(x[0:3], (0.0, 0.0, 20.0)) > 0.5  # it did move


def test_torque_free_body_with_cog_offset_and_products_keeps_its_invariants():
    """No gravity, no rotors: energy ½νᵀMν, world momentum and CoG angular momentum hold."""
    p = P.replace(gravity_m_s2=0.0, Ixy_kg_m2=4e-4, Ixz_kg_m2=-3e-4, Iyz_kg_m2=2e-4,
                  cog_offset_m=(0.01, -0.02, 0.03))
    body = RigidBody.from_params(p)
    x = dynamics.initial_state((0, 0, 0))
    x[3:6] = (0.4, -0.3, 0.2)
    x[10:13] = (1.5, -2.0, 3.0)
    M = body.M
    rg = np.array(p.cog_offset_m)
    Ig = M[3:, 3:] + p.mass_kg * np.array([[0, -rg[2], rg[1]], [rg[2], 0, -rg[0]], [-rg[1], rg[0], 0]]) @ \
        np.array([[0, -rg[2], rg[1]], [rg[2], 0, -rg[0]], [-rg[1], rg[0], 0]])

    def invariants(s):
        nu = np.array(s[3:9])
        nu = np.array(s[3:6] + s[10:13])
        R = np.array(frames.rotation_from_quat(*s[6:10])).reshape(3, 3)
        v, w = np.array(s[3:6]), np.array(s[10:13])
        v_cg = v + np.cross(w, rg)
        return 0.5 * nu @ M @ nu, R @ (p.mass_kg * v_cg), R @ (Ig @ w)

    e0, p0, h0 = invariants(x)
    for _ in range(5000):
        x = dynamics.rk4_step(body, x, (0.0,) * 4, 0.001)
    e1, p1, h1 = invariants(x)
    assert e1 == pytest.approx(e0, rel=1e-9)
    assert np.allclose(p1, p0, rtol=0, atol=1e-10)
    assert np.allclose(h1, h0, rtol=0, atol=1e-9)


def test_compiled_rk4_gives_the_plain_python_bits_with_every_term_on():
    """sitl.kernel (numba) against dynamics.rk4_step: products of inertia, CoG offset, motor
    lag, linear and quadratic drag in wind, 3 s of tumbling flight — equal to the last bit."""
    from quadlib.vehicle import Disturbances
    from sitl import kernel

    p = P.replace(Ixy_kg_m2=4e-4, Ixz_kg_m2=-1e-4, cog_offset_m=(0.01, -0.02, 0.03), motor_time_constant_s=0.03,
                  disturbances=Disturbances(drag_linear_n_s_m=0.1, drag_quadratic_n_s2_m2=0.05))
    body = RigidBody.from_params(p)
    x = dynamics.initial_state((0, 0, 5))
    x[10:13], x[3:6] = [0.3, -0.2, 0.1], [0.2, 0.1, -0.3]
    xa, wind, cmd = np.array(x), np.array([0.5, -0.2, 0.1]), np.array([230.0, 220.0, 228.0, 224.0])
    for _ in range(3000):
        x = dynamics.rk4_step(body, x, tuple(cmd), 0.001, tuple(wind))
        kernel.rk4_step(xa, cmd, 0.001, kernel.body_constants(body), wind)
    assert np.array_equal(np.array(x), xa)
