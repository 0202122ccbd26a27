"""Position outer loop of eq 39–42, shared by the three controllers.

The desired horizontal acceleration is a PD law with feed-forward (eq 42's reading),
ẍ_c = ẍd + kd (ẋd − ẋ) + kp (xd − x), mapped to attitude references by eq 41,
(φd, θd) = (m / U1) [[sin ψ, −cos ψ], [cos ψ, sin ψ]] (ẍ_c, ÿ_c).

SMC and backstepping also need φ̇d, φ̈d, θ̇d, θ̈d. POS_REF_MODE chooses where they come from.

- 0, command filter (the default): each raw reference passes through a critically damped
  second-order filter ÿ = ωf² (r − y) − 2 ωf ẏ, discretised exactly (zero-order hold on r
  at the control period), whose state (y, ẏ) and ÿ are the consistent triple the inner
  loops track. The filter's lag (2/ωf, 67 ms at the default 30 rad/s) is far shorter than
  the outer loop's time constant (about 1 s), but it is a lag: the loops track a late φd.
- 1, analytic (``tilt_analytic``): eq 41 differentiated twice along the flight, so the
  triple is (φd, φ̇d, φ̈d) of the raw command itself, without lag. ẍc needs the vehicle's
  acceleration and jerk, which come from the control model (eq 20, 5–7) at the present
  state and U1; what that neglects is listed in ``tilt_analytic``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from fc.control import types
from fc.control.gains import OuterLoopGains
from fc.control.model import ControlModel
from fc.control.types import Reference, State, fmax, fmin
from quadlib.jit import cache_follows, njit

# The divisor m/U1 of eq 41 is taken with U1 at least half the weight, so a momentary
# thrust dip (SMC's U1 can reach zero above the reference) cannot ask for a huge tilt.
MIN_U1_FRACTION_OF_WEIGHT = 0.5


@njit(cache=True)
def filter_step(P0, P1, P2, P3, G0, G1, w, y, yd, r):
    """(y, ẏ) → (y⁺, ẏ⁺, ÿ⁺) after one period with input r held: [y⁺, ẏ⁺] = Φ [y, ẏ] + Γ r,
    ÿ⁺ = ω² (r − y⁺) − 2 ω ẏ⁺ (Φ = P0..P3 row-major, Γ = G0, G1)."""
    y1 = P0 * y + P1 * yd + G0 * r
    yd1 = P2 * y + P3 * yd + G1 * r
    return y1, yd1, w * w * (r - y1) - 2.0 * w * yd1


class CommandFilter:
    """Exact ZOH discretisation of the second-order filter for one control period."""

    def __init__(self, omega_rad_s: float, dt_s: float):
        w = omega_rad_s
        A = np.array([[0.0, 1.0], [-w * w, -2.0 * w]])
        B = np.array([0.0, w * w])
        Phi = expm(A * dt_s)
        Gamma = np.linalg.solve(A, (Phi - np.eye(2)) @ B)
        self.w = w
        self.P = tuple(Phi.ravel().tolist())
        self.G = tuple(Gamma.tolist())

    def step(self, y: float, yd: float, r: float) -> tuple[float, float, float]:
        """(y, ẏ) → (y⁺, ẏ⁺, ÿ⁺) after one period with input r held."""
        return filter_step(*self.P, *self.G, self.w, y, yd, r)


@njit(cache=True)
def accel_command(p, v, pd, vd, ad, kp, kd):
    """ẍc = ẍd + kd (ẋd − ẋ) + kp (xd − x) on one horizontal axis (eq 42's reading), m/s²."""
    return ad + kd * (vd - v) + kp * (pd - p)


@njit(cache=True)
def tilt_gain(U1, m, g):
    """m / U1 of eq 41, rad·s²/m, with U1 floored at half the weight."""
    return m / fmax(U1, MIN_U1_FRACTION_OF_WEIGHT * m * g)


@njit(cache=True)
def rotate(k, s, c, ax, ay):
    """eq 41: (φ, θ) = k [[sin ψ, −cos ψ], [cos ψ, sin ψ]] (ax, ay), s = sin ψ, c = cos ψ."""
    return k * (s * ax - c * ay), k * (c * ax + s * ay)


@njit(cache=True)
def tilt(x, vx, y, vy, psi, xd, vxd, axd, yd, vyd, ayd, U1, kp, kd, max_tilt_rad, m, g):
    """Raw (φd, θd) in rad of eq 41–42, each clamped to ±max_tilt_rad:
    ẍc = ẍd + kd (ẋd − ẋ) + kp (xd − x) (and ÿc), (φd, θd) = (m / U1) R(ψ) (ẍc, ÿc) with
    the rows (sin ψ, −cos ψ) and (cos ψ, sin ψ), U1 floored at half the weight."""
    ax = accel_command(x, vx, xd, vxd, axd, kp, kd)
    ay = accel_command(y, vy, yd, vyd, ayd, kp, kd)
    k = tilt_gain(U1, m, g)
    phi, theta = rotate(k, math.sin(psi), math.cos(psi), ax, ay)
    return fmin(fmax(phi, -max_tilt_rad), max_tilt_rad), fmin(fmax(theta, -max_tilt_rad), max_tilt_rad)


@njit(cache=True)
def tilt_analytic(x1, x2, x3, x4, x5, x6, x, vx, y, vy, xd, vxd, axd, jxd, sxd, yd, vyd, ayd, jyd, syd,
                  U1, kp, kd, max_tilt_rad, m, g):
    """(φd, φ̇d, φ̈d, θd, θ̇d, θ̈d) in rad, rad/s, rad/s²: eq 41 and its first two time
    derivatives along the flight (POS_REF_MODE 1).

    Inputs: x1..x6 = φ, φ̇, θ, θ̇, ψ, ψ̇ of the state (rad, rad/s); x, ẋ, y, ẏ (m, m/s);
    the reference's position, velocity, acceleration, jerk and snap on x and y (m, m/s,
    m/s², m/s³, m/s⁴); U1 (N) of this step; kp (1/s²), kd (1/s); m (kg), g (m/s²).

    With ẍc = ẍd + kd (ẋd − ẋ) + kp (xd − x),
        d/dt ẍc = x⃛d + kd (ẍd − ẍ) + kp (ẋd − ẋ),   d²/dt² ẍc = x⁗d + kd (x⃛d − x⃛) + kp (ẍd − ẍ),
    and the same for y, where the vehicle's acceleration and jerk are the model's (eq 5–7,
    eq 20): ẍ = (U1/m) ux, ÿ = (U1/m) uy with ux = cφ sθ cψ + sφ sψ, uy = cφ sθ sψ − sφ cψ,
    x⃛ = (U1/m) (∂ux/∂φ φ̇ + ∂ux/∂θ θ̇ + ∂ux/∂ψ ψ̇) and the same for y. With
    (φ, θ) = k R(ψ)(ax, ay) and k, ψ̇ constant over the step:
        φ̇d = k R(ψ)ȧ|φ + ψ̇ θd,            θ̇d = k R(ψ)ȧ|θ − ψ̇ φd,
        φ̈d = k R(ψ)ä|φ + 2 ψ̇ k R(ψ)ȧ|θ − ψ̇² φd,   θ̈d = k R(ψ)ä|θ − 2 ψ̇ k R(ψ)ȧ|φ − ψ̇² θd.

    What it neglects or holds, each a choice:
    - U̇1 = 0: the thrust's rate is not known before the next step (the altitude law's
      output is not differentiated), so the vehicle's jerk has no U̇1 ux term;
    - the factor k = m/U1 of eq 41 (U1 floored at half the weight, as in ``tilt``) is held
      constant: its rate is not differentiated into φ̇d, φ̈d;
    - ψ and ψ̇ come from the state, and ψ̈ = 0 (yaw is held, and U4 is not yet computed);
    - the vehicle's acceleration is the control model's at the raw U1 of this step (not
      floored, not the mixer's saturated thrust), drag and wind are not in it;
    - where the tilt clamp (max_tilt_rad) holds an axis, that axis' rate and acceleration
      are 0: the angle does not move while it is clamped.
    The angles are ``tilt``'s, bit for bit.
    """
    k = tilt_gain(U1, m, g)
    s, c = math.sin(x5), math.cos(x5)
    ax = accel_command(x, vx, xd, vxd, axd, kp, kd)
    ay = accel_command(y, vy, yd, vyd, ayd, kp, kd)
    phi, theta = rotate(k, s, c, ax, ay)
    # the vehicle's acceleration and jerk by the model, U̇1 = 0
    cf, sf, ct, st = math.cos(x1), math.sin(x1), math.cos(x3), math.sin(x3)
    f = U1 / m
    ux = cf * st * c + sf * s
    uy = cf * st * s - sf * c
    ux_dot = (-sf * st * c + cf * s) * x2 + cf * ct * c * x4 - uy * x6
    uy_dot = (-sf * st * s - cf * c) * x2 + cf * ct * s * x4 + ux * x6
    acc_x, acc_y, jerk_x, jerk_y = f * ux, f * uy, f * ux_dot, f * uy_dot
    ax_dot = jxd + kd * (axd - acc_x) + kp * (vxd - vx)
    ay_dot = jyd + kd * (ayd - acc_y) + kp * (vyd - vy)
    ax_ddot = sxd + kd * (jxd - jerk_x) + kp * (axd - acc_x)
    ay_ddot = syd + kd * (jyd - jerk_y) + kp * (ayd - acc_y)
    r1_phi, r1_theta = rotate(k, s, c, ax_dot, ay_dot)
    r2_phi, r2_theta = rotate(k, s, c, ax_ddot, ay_ddot)
    phi_dot = r1_phi + x6 * theta
    theta_dot = r1_theta - x6 * phi
    phi_ddot = r2_phi + 2.0 * x6 * r1_theta - x6 * x6 * phi
    theta_ddot = r2_theta - 2.0 * x6 * r1_phi - x6 * x6 * theta
    phi_c = fmin(fmax(phi, -max_tilt_rad), max_tilt_rad)
    theta_c = fmin(fmax(theta, -max_tilt_rad), max_tilt_rad)
    if phi_c != phi:
        phi_dot, phi_ddot = 0.0, 0.0
    if theta_c != theta:
        theta_dot, theta_ddot = 0.0, 0.0
    return phi_c, phi_dot, phi_ddot, theta_c, theta_dot, theta_ddot


def desired_tilt(state: State, ref: Reference, U1: float, gains: OuterLoopGains, model: ControlModel):
    """Raw (φd, θd) in rad from eq 41–42, clamped to ±max_tilt_rad."""
    x, p, v, a = state.x, ref.pos_m, ref.vel_m_s, ref.acc_m_s2
    return tilt(x[8], x[9], x[10], x[11], x[4], p[0], v[0], a[0], p[1], v[1], a[1], U1, gains.kp, gains.kd,
                gains.tilt_max, model.m, model.g)


def analytic_attitude(state: State, ref: Reference, U1: float, gains: OuterLoopGains, model: ControlModel):
    """((φd, φ̇d, φ̈d), (θd, θ̇d, θ̈d)) of ``tilt_analytic`` (POS_REF_MODE 1), rad, rad/s, rad/s²."""
    x, p, v, a, j, sn = state.x, ref.pos_m, ref.vel_m_s, ref.acc_m_s2, ref.jerk_m_s3, ref.snap_m_s4
    r = tilt_analytic(x[0], x[1], x[2], x[3], x[4], x[5], x[8], x[9], x[10], x[11],
                      p[0], v[0], a[0], j[0], sn[0], p[1], v[1], a[1], j[1], sn[1],
                      U1, gains.kp, gains.kd, gains.tilt_max, model.m, model.g)
    return r[0:3], r[3:6]


cache_follows(__name__, types)   # the compiled functions here inline these modules' code
