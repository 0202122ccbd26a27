"""PID control of Baldini et al. (2017) §3.3 on the eq 20 model (z-up frame, no NED).

Each channel is U = (P + I/s + D N/(1 + N/s)) e with e = x_d − x, discretised at the
control period: backward-Euler integral, and the derivative filter D N s/(s + N) realised
as D N (e − f) with ḟ = N (e − f), integrated exactly over a period (f ← a f + (1 − a) e,
a = exp(−N dt)). f starts at the first error (None in memory), so the first step has no
derivative kick.

Deviation from the paper, stated: U1 adds the hover feed-forward m g / (cos φ cos θ).
The paper writes none, which leaves the integrator alone to lift the weight; with it all
three controllers start from the same hover thrust and PSO compares laws, not wind-up.
Memory: (integral, filter) for z, φ, θ, ψ, in that order.
"""
from __future__ import annotations

import math

from fc.control import types
from fc.control.gains import PIDGains
from fc.control.model import ControlModel
from fc.control.types import AttitudeRef, State, fmax, wrap_pi
from quadlib.jit import cache_follows, njit


INITIAL_MEMORY = (0.0, None) * 4


@njit(cache=True)
def channel(P, I, D, N, e, integral, filt, dt):
    """(U, integral, filter) of one channel after one period; ``filt`` NaN: the first step
    (the filter starts at e, so there is no derivative kick). Written once: the compiled
    step (fc.compiled_step) flies this text."""
    if math.isnan(filt):
        filt = e
    integral = integral + e * dt
    u = P * e + I * integral + D * N * (e - filt)
    a = math.exp(-N * dt)
    return u, integral, a * filt + (1.0 - a) * e


@njit(cache=True)
def u1(x1, x3, x7, zd, P_z, I_z, D_z, N, integral, filt, dt, m, g):
    """(U1, integral, filter): U1 = m g / (cos φ cos θ) + PID(e7), e7 = zd − z; clamped at 0."""
    u, i, f = channel(P_z, I_z, D_z, N, zd - x7, integral, filt, dt)
    ff = m * g / (math.cos(x1) * math.cos(x3))
    return fmax(0.0, ff + u), i, f


def _nan(f):
    return math.nan if f is None else f


def altitude(state: State, ref: AttitudeRef, gains: PIDGains, model: ControlModel, memory, dt):
    x = state.x
    U1, i, f = u1(x[0], x[2], x[6], ref.z[0], gains.P_z, gains.I_z, gains.D_z, gains.N, memory[0],
                  _nan(memory[1]), dt, model.m, model.g)
    return U1, (i, f) + tuple(memory[2:])


def attitude(state: State, ref: AttitudeRef, gains: PIDGains, model: ControlModel, memory, dt):
    """U2, U3, U4 from the roll, pitch and yaw errors e1, e3, e5."""
    x = state.x
    e1, e3, e5 = ref.phi[0] - x[0], ref.theta[0] - x[2], wrap_pi(ref.psi[0] - x[4])
    g = gains
    U2, i1, f1 = channel(g.P_phi, g.I_phi, g.D_phi, g.N, e1, memory[2], _nan(memory[3]), dt)
    U3, i3, f3 = channel(g.P_theta, g.I_theta, g.D_theta, g.N, e3, memory[4], _nan(memory[5]), dt)
    U4, i5, f5 = channel(g.P_psi, g.I_psi, g.D_psi, g.N, e5, memory[6], _nan(memory[7]), dt)
    return (U2, U3, U4), (memory[0], memory[1], i1, f1, i3, f3, i5, f5)


cache_follows(__name__, types)   # the compiled functions here inline these modules' code
