"""Backstepping control of Baldini et al. (2017) §3.2, eq 42 (after Bouabdallah &
Siegwart 2005), on the eq 20 model. Frame: the paper's z-up world (no NED here)."""
from __future__ import annotations

import math

from fc.control.gains import BacksteppingGains
from fc.control.model import ControlModel
from fc.control.types import AttitudeRef, State, wrap_pi


INITIAL_MEMORY = None  # memoryless


def altitude(state: State, ref: AttitudeRef, gains: BacksteppingGains, model: ControlModel, memory, dt):
    """U1 = m/(cos x1 cos x3) (z7 + g − α7 (z8 + α7 z7) − α8 z8 + ẍ7d), clamped at 0 (eq 42)."""
    x = state.x
    zd, zd_dot, zd_ddot = ref.z
    a7, a8 = gains.alpha7, gains.alpha8
    z7 = zd - x[6]
    z8 = x[7] - zd_dot - a7 * z7
    U1 = model.m / (math.cos(x[0]) * math.cos(x[2])) * (z7 + model.g - a7 * (z8 + a7 * z7) - a8 * z8 + zd_ddot)
    return max(0.0, U1), memory


def attitude(state: State, ref: AttitudeRef, gains: BacksteppingGains, model: ControlModel, memory, dt):
    """(U2, U3, U4) of eq 42."""
    x = state.x
    Om = state.Omega_rad_s
    g = gains
    phid, phid_dot, phid_ddot = ref.phi
    thd, thd_dot, thd_ddot = ref.theta
    psid, psid_dot, psid_ddot = ref.psi
    z1 = phid - x[0]
    z2 = x[1] - phid_dot - g.alpha1 * z1
    U2 = (z1 - model.a1 * x[3] * x[5] - model.a2 * x[3] * Om - g.alpha1 * (z2 + g.alpha1 * z1)
          - g.alpha2 * z2 + phid_ddot) / model.b1
    z3 = thd - x[2]
    z4 = x[3] - thd_dot - g.alpha3 * z3
    U3 = (z3 - model.a3 * x[1] * x[5] - model.a4 * x[1] * Om - g.alpha3 * (z4 + g.alpha3 * z3)
          - g.alpha4 * z4 + thd_ddot) / model.b2
    z5 = wrap_pi(psid - x[4])
    z6 = x[5] - psid_dot - g.alpha5 * z5
    U4 = (z5 - model.a5 * x[1] * x[3] - g.alpha5 * (z6 + g.alpha5 * z5) - g.alpha6 * z6 + psid_ddot) / model.b3
    return (U2, U3, U4), memory
