"""The control step as one compiled call: the FC's NED edge (fc.vehicle_state.state_x),
the altitude law, the outer loop, the command filter, the attitude law and the mixer —
each the very function the readable Controller path calls (fc.control.smc, backstepping,
pid, outer, mixer), so there is one text per formula and the two paths give the same
bits. What is here is only the array layout and the glue; fc.step calls ``step`` when
numba is there.

Arrays: ``consts(controller)`` packs model, outer loop, filter and gains (layout below);
``step(k, inp, out)`` reads the sample, last commands, reference and memory from ``inp``
and writes U, commands, memory and the control state to ``out``.
"""
from __future__ import annotations

import dataclasses
import math
from collections import namedtuple

import numpy as np

from fc import vehicle_state
from fc.control import backstepping, gains, mixer, outer, pid, smc, types
from fc.control.gains import GAINS_TYPES
from fc.control.types import wrap_pi
from quadlib import frames, params
from quadlib.jit import COMPILED, cache_follows, njit
from quadlib.params import CONTROLLERS, REF_ANALYTIC

# law ids: CTRL_TYPE's numbering (quadlib.params.CONTROLLERS), as floats in the consts array
LAW_ID = {name: float(i) for i, name in enumerate(CONTROLLERS)}
PID, BACKSTEPPING, SMC = LAW_ID["pid"], LAW_ID["backstepping"], LAW_ID["smc"]
ANALYTIC = float(REF_ANALYTIC)
# consts layout (REF_MODE: POS_REF_MODE, 0 command filter, 1 analytic references)
(LAW, M, G, C, D, OMAX, W, A1, A2, A3, A4, A5, B1, B2, B3, KP, KD, TILT, FW, P0, P1, P2, P3, G0, G1, DT,
 REF_MODE) = range(27)
GAINS = 27                  # then the law's gains, in the order of its gains dataclass


def _slots(law: str):
    """Where each gain of ``law`` sits in consts, named by the gains' own field names."""
    names = [f.name for f in dataclasses.fields(GAINS_TYPES[law]) if f.name != "outer_loop"]
    return namedtuple(f"{law.capitalize()}Slots", names)(*range(GAINS, GAINS + len(names)))


SMC_GAIN, BS_GAIN, PID_GAIN = _slots("smc"), _slots("backstepping"), _slots("pid")
LAW_GAINS = {"smc": SMC_GAIN._fields, "backstepping": BS_GAIN._fields, "pid": PID_GAIN._fields}
# inp layout: sample, last commands, the reference's position and its four derivatives (one
# block of 15, as fc.executor.Plan.fill writes it), yaw, memory (filter valid flag, filter, law)
POS, VEL, Q, RATES, LAST, RPOS, RVEL, RACC, RJERK, RSNAP, YAW, YAWR, YAWA, FVALID, FILT, LMEM, N_IN = (
    0, 3, 6, 10, 13, 17, 20, 23, 26, 29, 32, 33, 34, 35, 36, 40, 48)
# out layout: U, commands (float32 values), filter, law memory, x1..x12, Ω, fault (1 state, 2 reference)
U_, CMD, OFILT, OLMEM, X, OMEGA, FAULT, N_OUT = 0, 4, 8, 12, 20, 32, 33, 34


def consts(controller) -> np.ndarray:
    """The float64 constants of one Controller (model coefficients as its properties give them)."""
    m, o, f = controller.model, controller.gains.outer_loop, controller._filter
    k = np.zeros(GAINS + len(LAW_GAINS[controller.name]))
    k[:GAINS] = (LAW_ID[controller.name], m.m, m.g, m.c, m.d, m.omega_max, m.omega_max ** 2, m.a1, m.a2, m.a3,
                 m.a4, m.a5, m.b1, m.b2, m.b3, o.kp, o.kd, o.tilt_max, f.w, *f.P, *f.G, controller.dt_s,
                 o.ref_mode)
    k[GAINS:] = [getattr(controller.gains, name) for name in LAW_GAINS[controller.name]]
    return k


@njit(cache=True)
def _control_state(inp, k, x):
    """x1..x12 into ``x``; returns Ω (eq 23) of the last commands."""
    s = vehicle_state.state_x(inp[POS], inp[POS + 1], inp[POS + 2], inp[VEL], inp[VEL + 1], inp[VEL + 2],
                inp[Q], inp[Q + 1], inp[Q + 2], inp[Q + 3], inp[RATES], inp[RATES + 1], inp[RATES + 2])
    for j in range(12):
        x[j] = s[j]
    c1, c2, c3, c4 = inp[LAST], inp[LAST + 1], inp[LAST + 2], inp[LAST + 3]
    return k[OMAX] * (c2 + c4 - c1 - c3)


@njit(cache=True)
def _altitude(k, x, zd, zd_dot, zd_ddot, mem):
    law, m, g = k[LAW], k[M], k[G]
    if law == SMC:
        g_ = SMC_GAIN
        return smc.u1(x[0], x[2], x[6], x[7], zd, zd_dot, zd_ddot, k[g_.K4], k[g_.eps4], k[g_.sigma4], m, g)
    if law == BACKSTEPPING:
        return backstepping.u1(x[0], x[2], x[6], x[7], zd, zd_dot, zd_ddot, k[BS_GAIN.alpha7], k[BS_GAIN.alpha8], m, g)
    p_ = PID_GAIN
    U1, mem[0], mem[1] = pid.u1(x[0], x[2], x[6], zd, k[p_.P_z], k[p_.I_z], k[p_.D_z], k[p_.N], mem[0], mem[1],
                                k[DT], m, g)
    return U1


@njit(cache=True)
def _attitude(k, x, Om, phid, phid_dot, phid_ddot, thd, thd_dot, thd_ddot, psid, psid_dot, psid_ddot, mem, U):
    law = k[LAW]
    a1, a2, a3, a4, a5, b1, b2, b3 = k[A1], k[A2], k[A3], k[A4], k[A5], k[B1], k[B2], k[B3]
    if law == SMC:
        s_ = SMC_GAIN
        U[1] = smc.u_channel(x[0] - phid, x[1] - phid_dot, a1 * x[3] * x[5], a2 * Om * x[3], phid_ddot,
                             k[s_.K1], k[s_.eps1], k[s_.sigma1], b1)
        U[2] = smc.u_channel(x[2] - thd, x[3] - thd_dot, a3 * x[1] * x[5], a4 * Om * x[1], thd_ddot,
                             k[s_.K2], k[s_.eps2], k[s_.sigma2], b2)
        U[3] = smc.u_channel(wrap_pi(x[4] - psid), x[5] - psid_dot, a5 * x[1] * x[3], 0.0, psid_ddot,
                             k[s_.K3], k[s_.eps3], k[s_.sigma3], b3)
    elif law == BACKSTEPPING:
        b_ = BS_GAIN
        U[1] = backstepping.u_channel(phid - x[0], x[1], phid_dot, phid_ddot, a1 * x[3] * x[5], a2 * x[3] * Om,
                                      k[b_.alpha1], k[b_.alpha2], b1)
        U[2] = backstepping.u_channel(thd - x[2], x[3], thd_dot, thd_ddot, a3 * x[1] * x[5], a4 * x[1] * Om,
                                      k[b_.alpha3], k[b_.alpha4], b2)
        U[3] = backstepping.u_channel(wrap_pi(psid - x[4]), x[5], psid_dot, psid_ddot, a5 * x[1] * x[3], 0.0,
                                      k[b_.alpha5], k[b_.alpha6], b3)
    else:
        p_, dt = PID_GAIN, k[DT]
        N = k[p_.N]
        e1, e3, e5 = phid - x[0], thd - x[2], wrap_pi(psid - x[4])
        U[1], mem[2], mem[3] = pid.channel(k[p_.P_phi], k[p_.I_phi], k[p_.D_phi], N, e1, mem[2], mem[3], dt)
        U[2], mem[4], mem[5] = pid.channel(k[p_.P_theta], k[p_.I_theta], k[p_.D_theta], N, e3, mem[4], mem[5], dt)
        U[3], mem[6], mem[7] = pid.channel(k[p_.P_psi], k[p_.I_psi], k[p_.D_psi], N, e5, mem[6], mem[7], dt)


@njit(cache=True)
def _sum3(a, i):
    """a[i] + a[i + 1] + a[i + 2], left to right (as Python's sum of a 3-tuple)."""
    t = 0.0
    for j in range(3):
        t += a[i + j]
    return t


@njit(cache=True)
def step(k, inp, out):
    """One control period; out[FAULT] != 0 means a non-finite input (the plain path answers it)."""
    x = out[X:X + 12]
    Om = _control_state(inp, k, x)
    out[OMEGA] = Om
    s = 0.0
    for j in range(12):
        s += x[j]
    if not math.isfinite(s + Om):
        out[FAULT] = 1.0
        return
    # the sums in Reference.finite()'s order, so an overflow faults on both paths alike
    s = _sum3(inp, RPOS) + _sum3(inp, RVEL)
    s = s + _sum3(inp, RACC) + inp[YAW] + inp[YAWR] + inp[YAWA]
    s = s + _sum3(inp, RJERK)
    if not math.isfinite(s + _sum3(inp, RSNAP)):
        out[FAULT] = 2.0
        return
    out[FAULT] = 0.0
    mem = out[OLMEM:OLMEM + 8]
    mem[:] = inp[LMEM:LMEM + 8]
    zd, zd_dot, zd_ddot = inp[RPOS + 2], inp[RVEL + 2], inp[RACC + 2]
    U = out[U_:U_ + 4]
    U1 = _altitude(k, x, zd, zd_dot, zd_ddot, mem)
    U[0] = U1
    if k[REF_MODE] == ANALYTIC:
        phid, phid_dot, phid_ddot, thd, thd_dot, thd_ddot = outer.tilt_analytic(
            x[0], x[1], x[2], x[3], x[4], x[5], x[8], x[9], x[10], x[11],
            inp[RPOS], inp[RVEL], inp[RACC], inp[RJERK], inp[RSNAP],
            inp[RPOS + 1], inp[RVEL + 1], inp[RACC + 1], inp[RJERK + 1], inp[RSNAP + 1],
            U1, k[KP], k[KD], k[TILT], k[M], k[G])
    else:
        phi_raw, theta_raw = outer.tilt(x[8], x[9], x[10], x[11], x[4], inp[RPOS], inp[RVEL], inp[RACC],
                                        inp[RPOS + 1], inp[RVEL + 1], inp[RACC + 1], U1, k[KP], k[KD], k[TILT],
                                        k[M], k[G])
        if inp[FVALID] != 0.0:
            f0, f1, f2, f3 = inp[FILT], inp[FILT + 1], inp[FILT + 2], inp[FILT + 3]
        else:
            f0, f1, f2, f3 = phi_raw, 0.0, theta_raw, 0.0
        phid, phid_dot, phid_ddot = outer.filter_step(k[P0], k[P1], k[P2], k[P3], k[G0], k[G1], k[FW], f0, f1,
                                                      phi_raw)
        thd, thd_dot, thd_ddot = outer.filter_step(k[P0], k[P1], k[P2], k[P3], k[G0], k[G1], k[FW], f2, f3,
                                                   theta_raw)
    _attitude(k, x, Om, phid, phid_dot, phid_ddot, thd, thd_dot, thd_ddot, inp[YAW], inp[YAWR], inp[YAWA], mem, U)
    out[OFILT], out[OFILT + 1], out[OFILT + 2], out[OFILT + 3] = phid, phid_dot, thd, thd_dot
    S1, S2, S3, S4 = mixer.saturated(U[0], U[1], U[2], U[3], k[C], k[D], k[W])
    sq = mixer.speeds_squared(S1, S2, S3, S4, k[C], k[D])
    for j in range(4):
        out[CMD + j] = np.float32(mixer.command(sq[j], k[OMAX]))


@njit(cache=True)
def period(k, inp, out, row, t, seq):
    """A flight's control period (fc.flight.Flight.step): ``step``, then, unless it faulted,
    the log row (quadlib.flightlog.COLUMNS, as Flight's plain path writes it) and what the
    next period reads back — commands, filter (now valid) and law memory — carried into
    ``inp``. Returns out[FAULT]."""
    step(k, inp, out)
    if out[FAULT] != 0.0:
        return out[FAULT]
    x = out[X:X + 12]
    row[0] = t
    row[1], row[2], row[3], row[4], row[5], row[6] = x[8], x[10], x[6], x[9], x[11], x[7]
    row[7], row[8], row[9] = x[0], x[2], x[4]
    row[10], row[11], row[12] = inp[RATES], -inp[RATES + 1], -inp[RATES + 2]    # FRD → FLU body rates
    for j in range(9):
        row[13 + j] = inp[RPOS + j]
    row[22] = inp[YAW]
    for j in range(4):
        row[23 + j] = out[U_ + j]
        row[27 + j] = out[CMD + j]
        inp[LAST + j] = out[CMD + j]
        inp[FILT + j] = out[OFILT + j]
    row[31] = seq
    inp[FVALID] = 1.0
    for j in range(8):
        inp[LMEM + j] = out[OLMEM + j]
    return 0.0


def warm_up() -> None:
    """Compile (or load from the cache) before a process opens its sockets."""
    if COMPILED:
        for law, n in (("smc", 12), ("backstepping", 8), ("pid", 13)):
            k = np.ones(GAINS + n)
            k[LAW] = LAW_ID[law]
            inp = np.zeros(N_IN)
            inp[Q] = 1.0
            step(k, inp, np.zeros(N_OUT))
            period(k, inp, np.zeros(N_OUT), np.zeros(32), 0.0, 0.0)


# the compiled functions here inline these modules' code, and freeze constants made from
# quadlib.params (the law ids, REF_ANALYTIC) and fc.control.gains (the gain slots)
cache_follows(__name__, backstepping, mixer, outer, pid, smc, types, vehicle_state, frames, params, gains)
