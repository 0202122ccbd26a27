"""Sliding mode control of Baldini et al. (2017) §3.1, eq 25–38, on the eq 20 model.

Errors e_i = x_i − x_id; surfaces S = K e + ė; switching U = −β sat(S/ε) with the
boundary layer of eq 30–31. Frame: the paper's z-up world (no NED here).
"""
from __future__ import annotations

import math

from fc.control.gains import SMCGains
from fc.control.model import ControlModel
from fc.control.types import AttitudeRef, State, wrap_pi


def sat(s: float) -> float:
    """eq 30: s inside the unit band, its sign outside."""
    if s > 1.0:
        return 1.0
    if s < -1.0:
        return -1.0
    return s


INITIAL_MEMORY = None  # memoryless


def altitude(state: State, ref: AttitudeRef, gains: SMCGains, model: ControlModel, memory, dt):
    """U1 = −β1 sat(S7/ε4), β1 = |K4 e8 − g − ẍ7d| / (cos x1 cos x3 / m) + σ4 (eq 38).

    U1 < 0 (above the reference and climbing) is clamped to 0: rotors cannot push down.
    Inside the boundary layer the law holds hover with S7 = −ε4 m g / β1, i.e. an
    altitude offset of about −ε4/K4 · m g / (m g + σ4) below the reference, as written.
    """
    x = state.x
    zd, zd_dot, zd_ddot = ref.z
    e7 = x[6] - zd
    e8 = x[7] - zd_dot
    S7 = gains.K4 * e7 + e8
    gx = math.cos(x[0]) * math.cos(x[2]) / model.m
    beta1 = abs(gains.K4 * e8 - model.g - zd_ddot) / gx + gains.sigma4
    return max(0.0, -beta1 * sat(S7 / gains.eps4)), memory


def attitude(state: State, ref: AttitudeRef, gains: SMCGains, model: ControlModel, memory, dt):
    """(U2, U3, U4) of eq 38 for roll, pitch and yaw."""
    x = state.x
    Om = state.Omega_rad_s
    phid, phid_dot, phid_ddot = ref.phi
    thd, thd_dot, thd_ddot = ref.theta
    psid, psid_dot, psid_ddot = ref.psi
    e1, e2 = x[0] - phid, x[1] - phid_dot
    S1 = gains.K1 * e1 + e2
    beta2 = abs(gains.K1 * e2 + model.a1 * x[3] * x[5] + model.a2 * Om * x[3] - phid_ddot) / model.b1 + gains.sigma1
    U2 = -beta2 * sat(S1 / gains.eps1)
    e3, e4 = x[2] - thd, x[3] - thd_dot
    S3 = gains.K2 * e3 + e4
    beta3 = abs(gains.K2 * e4 + model.a3 * x[1] * x[5] + model.a4 * Om * x[1] - thd_ddot) / model.b2 + gains.sigma2
    U3 = -beta3 * sat(S3 / gains.eps2)
    e5, e6 = wrap_pi(x[4] - psid), x[5] - psid_dot
    S5 = gains.K3 * e5 + e6
    beta4 = abs(gains.K3 * e6 + model.a5 * x[1] * x[3] - psid_ddot) / model.b3 + gains.sigma3
    U4 = -beta4 * sat(S5 / gains.eps3)
    return (U2, U3, U4), memory
