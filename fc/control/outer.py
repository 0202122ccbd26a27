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

from fc.control.gains import OuterLoopGains
from fc.control.model import ControlModel
from fc.control.types import Reference, State

# The divisor m/U1 of eq 41 is taken with U1 at least half the weight, so a momentary
# thrust dip (SMC's U1 can reach zero above the reference) cannot ask for a huge tilt.
MIN_U1_FRACTION_OF_WEIGHT = 0.5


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
        P, G = self.P, self.G
        y1 = P[0] * y + P[1] * yd + G[0] * r
        yd1 = P[2] * y + P[3] * yd + G[1] * r
        return y1, yd1, self.w * self.w * (r - y1) - 2.0 * self.w * yd1


def desired_tilt(state: State, ref: Reference, U1: float, gains: OuterLoopGains, model: ControlModel):
    """Raw (φd, θd) in rad from eq 41–42, clamped to ±max_tilt_rad."""
    x = state.x
    ax = ref.acc_m_s2[0] + gains.kd * (ref.vel_m_s[0] - x[9]) + gains.kp * (ref.pos_m[0] - x[8])
    ay = ref.acc_m_s2[1] + gains.kd * (ref.vel_m_s[1] - x[11]) + gains.kp * (ref.pos_m[1] - x[10])
    k = model.m / max(U1, MIN_U1_FRACTION_OF_WEIGHT * model.m * model.g)
    s, c = math.sin(x[4]), math.cos(x[4])
    phi = k * (s * ax - c * ay)
    theta = k * (c * ax + s * ay)
    lim = gains.max_tilt_rad
    return min(max(phi, -lim), lim), min(max(theta, -lim), lim)
