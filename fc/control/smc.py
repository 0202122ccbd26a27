"""Sliding mode control of Baldini et al. (2017) §3.1, eq 25–38, on the eq 20 model.

Errors e_i = x_i − x_id; surfaces S = K e + ė; switching U = −β sat(S/ε) with the
boundary layer of eq 30–31. Frame: the paper's z-up world (no NED here).

``u1`` and ``u_channel`` are the law, written once: compiled, they are what the lockstep
step (fc.compiled_step) flies; ``altitude``/``attitude`` are the Controller interface
over them.
"""
from __future__ import annotations

import math

from fc.control import types
from fc.control.gains import SMCGains
from fc.control.model import ControlModel
from fc.control.types import AttitudeRef, State, fmax, wrap_pi
from quadlib.jit import cache_follows, njit

INITIAL_MEMORY = None  # memoryless


@njit(cache=True)
def sat(s: float) -> float:
    """eq 30: s inside the unit band, its sign outside."""
    if s > 1.0:
        return 1.0
    if s < -1.0:
        return -1.0
    return s


@njit(cache=True)
def u1(x1, x3, x7, x8, zd, zd_dot, zd_ddot, K4, eps4, sigma4, m, g):
    """U1 = −β1 sat(S7/ε4), S7 = K4 e7 + e8, β1 = |K4 e8 − g − ẍ7d| / (cos x1 cos x3 / m) + σ4
    (eq 38). U1 < 0 (above the reference and climbing) is clamped to 0: rotors cannot push
    down. Inside the boundary layer the law holds hover with S7 = −ε4 m g / β1, i.e. an
    altitude offset of about −ε4/K4 · m g / (m g + σ4) below the reference, as written."""
    e7 = x7 - zd
    e8 = x8 - zd_dot
    S7 = K4 * e7 + e8
    gx = math.cos(x1) * math.cos(x3) / m
    beta1 = abs(K4 * e8 - g - zd_ddot) / gx + sigma4
    return fmax(0.0, -beta1 * sat(S7 / eps4))


@njit(cache=True)
def u_channel(e, e_dot, f1, f2, ref_ddot, K, eps, sigma, b):
    """One attitude channel of eq 38: U = −β sat(S/ε), S = K e + ė,
    β = |K ė + f(x) − ẍd| / b + σ, with the model's coupling f(x) = f1 + f2 (roll:
    a1 x4 x6 + a2 Ω x4; pitch: a3 x2 x6 + a4 Ω x2; yaw: a5 x2 x4 + 0)."""
    S = K * e + e_dot
    beta = abs(K * e_dot + f1 + f2 - ref_ddot) / b + sigma
    return -beta * sat(S / eps)


def altitude(state: State, ref: AttitudeRef, gains: SMCGains, model: ControlModel, memory, dt):
    x = state.x
    zd, zd_dot, zd_ddot = ref.z
    return u1(x[0], x[2], x[6], x[7], zd, zd_dot, zd_ddot, gains.K4, gains.eps4, gains.sigma4, model.m, model.g), memory


def attitude(state: State, ref: AttitudeRef, gains: SMCGains, model: ControlModel, memory, dt):
    """(U2, U3, U4) of eq 38 for roll, pitch and yaw."""
    x, Om, md, g = state.x, state.Omega_rad_s, model, gains
    phid, phid_dot, phid_ddot = ref.phi
    thd, thd_dot, thd_ddot = ref.theta
    psid, psid_dot, psid_ddot = ref.psi
    U2 = u_channel(x[0] - phid, x[1] - phid_dot, md.a1 * x[3] * x[5], md.a2 * Om * x[3], phid_ddot,
                   g.K1, g.eps1, g.sigma1, md.b1)
    U3 = u_channel(x[2] - thd, x[3] - thd_dot, md.a3 * x[1] * x[5], md.a4 * Om * x[1], thd_ddot,
                   g.K2, g.eps2, g.sigma2, md.b2)
    U4 = u_channel(wrap_pi(x[4] - psid), x[5] - psid_dot, md.a5 * x[1] * x[3], 0.0, psid_ddot,
                   g.K3, g.eps3, g.sigma3, md.b3)
    return (U2, U3, U4), memory


cache_follows(__name__, types)   # the compiled functions here inline these modules' code
