"""The control step compiled with numba: fc.vehicle_state.control_state, Controller.update
(altitude law, outer loop, command filter, attitude law) and the mixer, transcribed with
the same expressions in the same order, so the compiled path gives the plain path's bits
(tests compare them on random states, saturating commands and whole flights). The plain
modules stay the readable statement of each law; fc.step picks this one when numba is
there. ``min``/``max`` are CPython's (first argument kept on ties), so even signed zeros
match.

Arrays: ``consts(controller)`` packs model, outer loop, filter and gains (layout below);
``step(k, inp, out)`` reads the sample, last commands, reference and memory from ``inp``
and writes U, commands, memory and the control state to ``out``.
"""
from __future__ import annotations

import math

import numpy as np

from quadlib.jit import COMPILED, njit

LAW_ID = {"pid": 0, "backstepping": 1, "smc": 2}
# consts layout
LAW, M, G, C, D, OMAX, W, A1, A2, A3, A4, A5, B1, B2, B3, KP, KD, TILT, FW, P0, P1, P2, P3, G0, G1, DT = range(26)
GAINS = 26                  # the law's gains, in the order of LAW_GAINS
LAW_GAINS = {
    "smc": ("K1", "K2", "K3", "K4", "eps1", "eps2", "eps3", "eps4", "sigma1", "sigma2", "sigma3", "sigma4"),
    "backstepping": tuple(f"alpha{i}" for i in range(1, 9)),
    "pid": ("P_phi", "I_phi", "D_phi", "P_theta", "I_theta", "D_theta", "P_psi", "I_psi", "D_psi",
            "P_z", "I_z", "D_z", "N"),
}
# inp layout: sample, last commands, reference, memory (filter valid flag, filter, law)
POS, VEL, Q, RATES, LAST, RPOS, RVEL, RACC, YAW, YAWR, YAWA, FVALID, FILT, LMEM, N_IN = (
    0, 3, 6, 10, 13, 17, 20, 23, 26, 27, 28, 29, 30, 34, 42)
# out layout: U, commands (float32 values), filter, law memory, x1..x12, Ω, fault (1 state, 2 reference)
U_, CMD, OFILT, OLMEM, X, OMEGA, FAULT, N_OUT = 0, 4, 8, 12, 20, 32, 33, 34

_S = math.sqrt(0.5)
_TWO_PI = 2.0 * math.pi


def consts(controller) -> np.ndarray:
    """The float64 constants of one Controller (model coefficients as its properties give them)."""
    m, o, f = controller.model, controller.gains.outer_loop, controller._filter
    k = np.zeros(GAINS + len(LAW_GAINS[controller.name]))
    k[:GAINS] = (LAW_ID[controller.name], m.m, m.g, m.c, m.d, m.omega_max, m.omega_max ** 2, m.a1, m.a2, m.a3,
                 m.a4, m.a5, m.b1, m.b2, m.b3, o.kp, o.kd, o.max_tilt_rad, f.w, *f.P, *f.G, controller.dt_s)
    k[GAINS:] = [getattr(controller.gains, name) for name in LAW_GAINS[controller.name]]
    return k


@njit(cache=True)
def _min(a, b):
    return b if b < a else a


@njit(cache=True)
def _max(a, b):
    return b if b > a else a


@njit(cache=True)
def _sat(s):
    if s > 1.0:
        return 1.0
    if s < -1.0:
        return -1.0
    return s


@njit(cache=True)
def _wrap_pi(a):
    return a - _TWO_PI * math.floor((a + math.pi) / _TWO_PI)


@njit(cache=True)
def _channel(P, I, D, N, e, integral, filt, dt):
    if math.isnan(filt):   # None in the plain path's memory: the first step has no derivative kick
        filt = e
    integral = integral + e * dt
    u = P * e + I * integral + D * N * (e - filt)
    a = math.exp(-N * dt)
    return u, integral, a * filt + (1.0 - a) * e


@njit(cache=True)
def _control_state(inp, k, x):
    n, e, d = inp[POS], inp[POS + 1], inp[POS + 2]
    vn, ve, vd = inp[VEL], inp[VEL + 1], inp[VEL + 2]
    qw0, qx0, qy0, qz0 = inp[Q], inp[Q + 1], inp[Q + 2], inp[Q + 3]
    w, qx, qy, qz = _S * (qw0 + qz0), _S * (qx0 + qy0), _S * (qx0 - qy0), _S * (qw0 - qz0)
    p, qr, r = inp[RATES], -inp[RATES + 1], -inp[RATES + 2]
    phi = math.atan2(2.0 * (w * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (w * qy - qz * qx)
    theta = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    psi = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    sp, cp = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    x[0] = phi
    x[1] = p + (qr * sp + r * cp) * math.tan(theta)
    x[2] = theta
    x[3] = qr * cp - r * sp
    x[4] = psi
    x[5] = (qr * sp + r * cp) / ct
    x[6], x[7], x[8], x[9], x[10], x[11] = -d, -vd, e, ve, n, vn
    c1, c2, c3, c4 = inp[LAST], inp[LAST + 1], inp[LAST + 2], inp[LAST + 3]
    return k[OMAX] * (c2 + c4 - c1 - c3)


@njit(cache=True)
def _altitude(k, x, zd, zd_dot, zd_ddot, mem):
    law, m, g = k[LAW], k[M], k[G]
    if law == 2.0:
        K4, eps4, sigma4 = k[GAINS + 3], k[GAINS + 7], k[GAINS + 11]
        e7 = x[6] - zd
        e8 = x[7] - zd_dot
        S7 = K4 * e7 + e8
        gx = math.cos(x[0]) * math.cos(x[2]) / m
        beta1 = abs(K4 * e8 - g - zd_ddot) / gx + sigma4
        return _max(0.0, -beta1 * _sat(S7 / eps4))
    if law == 1.0:
        a7, a8 = k[GAINS + 6], k[GAINS + 7]
        z7 = zd - x[6]
        z8 = x[7] - zd_dot - a7 * z7
        U1 = m / (math.cos(x[0]) * math.cos(x[2])) * (z7 + g - a7 * (z8 + a7 * z7) - a8 * z8 + zd_ddot)
        return _max(0.0, U1)
    e7 = zd - x[6]
    u, mem[0], mem[1] = _channel(k[GAINS + 9], k[GAINS + 10], k[GAINS + 11], k[GAINS + 12], e7, mem[0], mem[1],
                                 k[DT])
    ff = m * g / (math.cos(x[0]) * math.cos(x[2]))
    return _max(0.0, ff + u)


@njit(cache=True)
def _attitude(k, x, Om, phid, phid_dot, phid_ddot, thd, thd_dot, thd_ddot, psid, psid_dot, psid_ddot, mem, U):
    law = k[LAW]
    a1, a2, a3, a4, a5, b1, b2, b3 = k[A1], k[A2], k[A3], k[A4], k[A5], k[B1], k[B2], k[B3]
    gn = GAINS
    if law == 2.0:
        K1, K2, K3 = k[gn], k[gn + 1], k[gn + 2]
        eps1, eps2, eps3 = k[gn + 4], k[gn + 5], k[gn + 6]
        sigma1, sigma2, sigma3 = k[gn + 8], k[gn + 9], k[gn + 10]
        e1, e2 = x[0] - phid, x[1] - phid_dot
        S1 = K1 * e1 + e2
        beta2 = abs(K1 * e2 + a1 * x[3] * x[5] + a2 * Om * x[3] - phid_ddot) / b1 + sigma1
        U[1] = -beta2 * _sat(S1 / eps1)
        e3, e4 = x[2] - thd, x[3] - thd_dot
        S3 = K2 * e3 + e4
        beta3 = abs(K2 * e4 + a3 * x[1] * x[5] + a4 * Om * x[1] - thd_ddot) / b2 + sigma2
        U[2] = -beta3 * _sat(S3 / eps2)
        e5, e6 = _wrap_pi(x[4] - psid), x[5] - psid_dot
        S5 = K3 * e5 + e6
        beta4 = abs(K3 * e6 + a5 * x[1] * x[3] - psid_ddot) / b3 + sigma3
        U[3] = -beta4 * _sat(S5 / eps3)
    elif law == 1.0:
        al1, al2, al3, al4, al5, al6 = k[gn], k[gn + 1], k[gn + 2], k[gn + 3], k[gn + 4], k[gn + 5]
        z1 = phid - x[0]
        z2 = x[1] - phid_dot - al1 * z1
        U[1] = (z1 - a1 * x[3] * x[5] - a2 * x[3] * Om - al1 * (z2 + al1 * z1) - al2 * z2 + phid_ddot) / b1
        z3 = thd - x[2]
        z4 = x[3] - thd_dot - al3 * z3
        U[2] = (z3 - a3 * x[1] * x[5] - a4 * x[1] * Om - al3 * (z4 + al3 * z3) - al4 * z4 + thd_ddot) / b2
        z5 = _wrap_pi(psid - x[4])
        z6 = x[5] - psid_dot - al5 * z5
        U[3] = (z5 - a5 * x[1] * x[3] - al5 * (z6 + al5 * z5) - al6 * z6 + psid_ddot) / b3
    else:
        N, dt = k[gn + 12], k[DT]
        e1, e3, e5 = phid - x[0], thd - x[2], _wrap_pi(psid - x[4])
        U[1], mem[2], mem[3] = _channel(k[gn], k[gn + 1], k[gn + 2], N, e1, mem[2], mem[3], dt)
        U[2], mem[4], mem[5] = _channel(k[gn + 3], k[gn + 4], k[gn + 5], N, e3, mem[4], mem[5], dt)
        U[3], mem[6], mem[7] = _channel(k[gn + 6], k[gn + 7], k[gn + 8], N, e5, mem[6], mem[7], dt)


@njit(cache=True)
def _filter(k, y, yd, r):
    y1 = k[P0] * y + k[P1] * yd + k[G0] * r
    yd1 = k[P2] * y + k[P3] * yd + k[G1] * r
    return y1, yd1, k[FW] * k[FW] * (r - y1) - 2.0 * k[FW] * yd1


@njit(cache=True)
def _saturate(k, U):
    c, d, Wm = k[C], k[D], k[W]
    U1 = _min(_max(U[0], 0.0), 4.0 * c * Wm)
    t = U1 / (4.0 * c)
    tilt = (-U[2] / (2.0 * c), -U[1] / (2.0 * c), U[2] / (2.0 * c), U[1] / (2.0 * c))
    kk = 1.0
    for a in tilt:
        if a > 0.0:
            kk = _min(kk, (Wm - t) / a)
        elif a < 0.0:
            kk = _min(kk, t / -a)
    kk = _max(kk, 0.0)
    lo, hi = -math.inf, math.inf
    for j in range(4):
        b = t + kk * tilt[j]
        if j % 2 == 1:
            lo, hi = _max(lo, -b), _min(hi, Wm - b)
        else:
            lo, hi = _max(lo, b - Wm), _min(hi, b)
    y = _min(_max(U[3] / (4.0 * d), lo), hi) if lo <= hi else 0.0
    return U1, kk * U[1], kk * U[2], 4.0 * d * y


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
    s = 0.0
    for j in range(3):
        s += inp[RPOS + j]
    t = 0.0
    for j in range(3):
        t += inp[RVEL + j]
    s = s + t
    t = 0.0
    for j in range(3):
        t += inp[RACC + j]
    if not math.isfinite(s + t + inp[YAW] + inp[YAWR] + inp[YAWA]):
        out[FAULT] = 2.0
        return
    out[FAULT] = 0.0
    mem = out[OLMEM:OLMEM + 8]
    mem[:] = inp[LMEM:LMEM + 8]
    zd, zd_dot, zd_ddot = inp[RPOS + 2], inp[RVEL + 2], inp[RACC + 2]
    U = out[U_:U_ + 4]
    U1 = _altitude(k, x, zd, zd_dot, zd_ddot, mem)
    U[0] = U1
    kp, kd, m, lim = k[KP], k[KD], k[M], k[TILT]
    ax = inp[RACC] + kd * (inp[RVEL] - x[9]) + kp * (inp[RPOS] - x[8])
    ay = inp[RACC + 1] + kd * (inp[RVEL + 1] - x[11]) + kp * (inp[RPOS + 1] - x[10])
    kt = m / _max(U1, 0.5 * m * k[G])
    sn, cs = math.sin(x[4]), math.cos(x[4])
    phi_raw = _min(_max(kt * (sn * ax - cs * ay), -lim), lim)
    theta_raw = _min(_max(kt * (cs * ax + sn * ay), -lim), lim)
    if inp[FVALID] != 0.0:
        f0, f1, f2, f3 = inp[FILT], inp[FILT + 1], inp[FILT + 2], inp[FILT + 3]
    else:
        f0, f1, f2, f3 = phi_raw, 0.0, theta_raw, 0.0
    phid, phid_dot, phid_ddot = _filter(k, f0, f1, phi_raw)
    thd, thd_dot, thd_ddot = _filter(k, f2, f3, theta_raw)
    _attitude(k, x, Om, phid, phid_dot, phid_ddot, thd, thd_dot, thd_ddot, inp[YAW], inp[YAWR], inp[YAWA], mem, U)
    out[OFILT], out[OFILT + 1], out[OFILT + 2], out[OFILT + 3] = phid, phid_dot, thd, thd_dot
    S1, S2, S3, S4 = _saturate(k, U)
    c, d = k[C], k[D]
    tt = S1 / (4.0 * c)
    r = S2 / (2.0 * c)
    p = S3 / (2.0 * c)
    y = S4 / (4.0 * d)
    sq = (tt - p - y, tt - r + y, tt + p - y, tt + r + y)
    for j in range(4):
        out[CMD + j] = np.float32(_min(math.sqrt(_max(sq[j], 0.0)) / k[OMAX], 1.0))


def warm_up() -> None:
    """Compile (or load from the cache) before a process opens its sockets."""
    if COMPILED:
        for law, n in (("smc", 12), ("backstepping", 8), ("pid", 13)):
            k = np.ones(GAINS + n)
            k[LAW] = LAW_ID[law]
            inp = np.zeros(N_IN)
            inp[Q] = 1.0
            step(k, inp, np.zeros(N_OUT))
