"""Position outer loop of eq 39–42, shared by the three controllers.

The desired horizontal acceleration is a PD law with feed-forward (eq 42's reading),
ẍ_c = ẍd + kd (ẋd − ẋ) + kp (xd − x), mapped to attitude references by eq 41,
(φd, θd) = (m / U1) [[sin ψ, −cos ψ], [cos ψ, sin ψ]] (ẍ_c, ÿ_c).

SMC and backstepping also need φ̇d, φ̈d, θ̇d, θ̈d. They come from a documented command
filter rather than being set to zero: each raw reference passes through a critically
damped second-order filter ÿ = ωf² (r − y) − 2 ωf ẏ, discretised exactly (zero-order
hold on r at the control period), whose state (y, ẏ) and ÿ are the consistent triple
the inner loops track. The filter's lag (2/ωf, 67 ms at the default 30 rad/s) is far
shorter than the outer loop's time constant (about 1 s).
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
def tilt(x, vx, y, vy, psi, xd, vxd, axd, yd, vyd, ayd, U1, kp, kd, max_tilt_rad, m, g):
    """Raw (φd, θd) in rad of eq 41–42, each clamped to ±max_tilt_rad:
    ẍc = ẍd + kd (ẋd − ẋ) + kp (xd − x) (and ÿc), (φd, θd) = (m / U1) R(ψ) (ẍc, ÿc) with
    the rows (sin ψ, −cos ψ) and (cos ψ, sin ψ), U1 floored at half the weight."""
    ax = axd + kd * (vxd - vx) + kp * (xd - x)
    ay = ayd + kd * (vyd - vy) + kp * (yd - y)
    k = m / fmax(U1, MIN_U1_FRACTION_OF_WEIGHT * m * g)
    s, c = math.sin(psi), math.cos(psi)
    phi = k * (s * ax - c * ay)
    theta = k * (c * ax + s * ay)
    return fmin(fmax(phi, -max_tilt_rad), max_tilt_rad), fmin(fmax(theta, -max_tilt_rad), max_tilt_rad)


def desired_tilt(state: State, ref: Reference, U1: float, gains: OuterLoopGains, model: ControlModel):
    """Raw (φd, θd) in rad from eq 41–42, clamped to ±max_tilt_rad."""
    x, p, v, a = state.x, ref.pos_m, ref.vel_m_s, ref.acc_m_s2
    return tilt(x[8], x[9], x[10], x[11], x[4], p[0], v[0], a[0], p[1], v[1], a[1], U1, gains.kp, gains.kd,
                gains.tilt_max, model.m, model.g)


cache_follows(__name__, types)   # the compiled functions here inline these modules' code
