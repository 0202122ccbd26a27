"""Backstepping control of Baldini et al. (2017) §3.2, eq 42 (after Bouabdallah &
Siegwart 2005), on the eq 20 model. Frame: the paper's z-up world (no NED here).

``u1`` and ``u_channel`` are the law, written once: compiled, they are what the lockstep
step (fc.compiled_step) flies; ``altitude``/``attitude`` are the Controller interface
over them.
"""
from __future__ import annotations

import math

from fc.control import types
from fc.control.gains import BacksteppingGains
from fc.control.model import ControlModel
from fc.control.types import AttitudeRef, State, fmax, wrap_pi
from quadlib.jit import cache_follows, njit

INITIAL_MEMORY = None  # memoryless


@njit(cache=True)
def u1(x1, x3, x7, x8, zd, zd_dot, zd_ddot, alpha7, alpha8, m, g):
    """U1 = m/(cos x1 cos x3) (z7 + g − α7 (z8 + α7 z7) − α8 z8 + ẍ7d), z7 = x7d − x7,
    z8 = x8 − ẋ7d − α7 z7, clamped at 0 (eq 42)."""
    z7 = zd - x7
    z8 = x8 - zd_dot - alpha7 * z7
    U1 = m / (math.cos(x1) * math.cos(x3)) * (z7 + g - alpha7 * (z8 + alpha7 * z7) - alpha8 * z8 + zd_ddot)
    return fmax(0.0, U1)


@njit(cache=True)
def u_channel(z_a, rate, ref_dot, ref_ddot, f1, f2, alpha_a, alpha_b, b):
    """One attitude channel of eq 42: with z_a = x_d − x (angle error) and
    z_b = ẋ − ẋd − α_a z_a, U = (z_a − f(x) − α_a (z_b + α_a z_a) − α_b z_b + ẍd) / b, where
    the model's coupling f(x) = f1 + f2 (roll: a1 x4 x6 + a2 x4 Ω; pitch: a3 x2 x6 + a4 x2 Ω;
    yaw: a5 x2 x4 + 0)."""
    z_b = rate - ref_dot - alpha_a * z_a
    return (z_a - f1 - f2 - alpha_a * (z_b + alpha_a * z_a) - alpha_b * z_b + ref_ddot) / b


def altitude(state: State, ref: AttitudeRef, gains: BacksteppingGains, model: ControlModel, memory, dt):
    x = state.x
    zd, zd_dot, zd_ddot = ref.z
    return u1(x[0], x[2], x[6], x[7], zd, zd_dot, zd_ddot, gains.alpha7, gains.alpha8, model.m, model.g), memory


def attitude(state: State, ref: AttitudeRef, gains: BacksteppingGains, model: ControlModel, memory, dt):
    """(U2, U3, U4) of eq 42."""
    x, Om, md, g = state.x, state.Omega_rad_s, model, gains
    phid, phid_dot, phid_ddot = ref.phi
    thd, thd_dot, thd_ddot = ref.theta
    psid, psid_dot, psid_ddot = ref.psi
    U2 = u_channel(phid - x[0], x[1], phid_dot, phid_ddot, md.a1 * x[3] * x[5], md.a2 * x[3] * Om,
                   g.alpha1, g.alpha2, md.b1)
    U3 = u_channel(thd - x[2], x[3], thd_dot, thd_ddot, md.a3 * x[1] * x[5], md.a4 * x[1] * Om,
                   g.alpha3, g.alpha4, md.b2)
    U4 = u_channel(wrap_pi(psid - x[4]), x[5], psid_dot, psid_ddot, md.a5 * x[1] * x[3], 0.0,
                   g.alpha5, g.alpha6, md.b3)
    return (U2, U3, U4), memory


cache_follows(__name__, types)   # the compiled functions here inline these modules' code
