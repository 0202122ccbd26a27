"""The RK4 step of sitl.dynamics compiled with numba: the same expressions in the same
order, so the compiled path gives the plain-Python path's bits (tests check it).

``body_constants`` packs a RigidBody into one float64 array; ``rk4_step(x, cmd, h, k,
wind)`` advances the 17-state array ``x`` in place. Without numba the plain path runs.
"""
from __future__ import annotations

import math

import numpy as np

from quadlib import wire
from quadlib.jit import njit

# Layout of the constants array
M_, G_, L_, C_, D_, JR_, TAU_, RGX, RGY, RGZ, DLIN, DQUAD = range(12)
IO = 12      # 9 entries, row-major
MINV = 21    # 36 entries, row-major
N_CONST = 57


def body_constants(body) -> np.ndarray:
    k = np.zeros(N_CONST)
    k[[M_, G_, L_, C_, D_, JR_, TAU_]] = (body.m, body.g, body.l, body.c, body.d, body.J_R, body.tau_motor_s)
    k[RGX:RGZ + 1] = body.r_g
    k[DLIN], k[DQUAD] = body.drag_lin, body.drag_quad
    k[IO:IO + 9] = body.I_o
    k[MINV:MINV + 36] = body.M_inv
    return k


@njit(cache=True)
def _derivative(x, cmd, k, wind, out):
    qw = x[6]; qx = x[7]; qy = x[8]; qz = x[9]
    u = x[3]; v = x[4]; w = x[5]
    p = x[10]; q = x[11]; r = x[12]
    tau = k[TAU_]
    if tau > 0.0:
        O1 = x[13]; O2 = x[14]; O3 = x[15]; O4 = x[16]
        kk = 1.0 / tau
        out[13] = kk * (cmd[0] - O1); out[14] = kk * (cmd[1] - O2)
        out[15] = kk * (cmd[2] - O3); out[16] = kk * (cmd[3] - O4)
    else:
        O1 = cmd[0]; O2 = cmd[1]; O3 = cmd[2]; O4 = cmd[3]
        out[13] = 0.0; out[14] = 0.0; out[15] = 0.0; out[16] = 0.0
    # generalized_force
    R00 = 1 - 2 * (qy * qy + qz * qz); R01 = 2 * (qx * qy - qw * qz); R02 = 2 * (qx * qz + qw * qy)
    R10 = 2 * (qx * qy + qw * qz); R11 = 1 - 2 * (qx * qx + qz * qz); R12 = 2 * (qy * qz - qw * qx)
    R20 = 2 * (qx * qz - qw * qy); R21 = 2 * (qy * qz + qw * qx); R22 = 1 - 2 * (qx * qx + qy * qy)
    c = k[C_]; d = k[D_]; l = k[L_]
    T1 = c * O1 * O1; T2 = c * O2 * O2; T3 = c * O3 * O3; T4 = c * O4 * O4
    m = k[M_]
    mg = m * k[G_]
    fx = -mg * R20
    fy = -mg * R21
    fz = T1 + T2 + T3 + T4 - mg * R22
    h = k[JR_] * (O1 + O3 - O2 - O4)
    K = l * (T4 - T2) - h * q
    M = l * (T3 - T1) + h * p
    N = d * (O2 * O2 + O4 * O4 - O1 * O1 - O3 * O3)
    rgx = k[RGX]; rgy = k[RGY]; rgz = k[RGZ]
    if rgx != 0.0 or rgy != 0.0 or rgz != 0.0:
        gx = -mg * R20; gy = -mg * R21; gz = -mg * R22
        K += rgy * gz - rgz * gy
        M += rgz * gx - rgx * gz
        N += rgx * gy - rgy * gx
    if k[DLIN] != 0.0 or k[DQUAD] != 0.0:
        ax = R00 * u + R01 * v + R02 * w - wind[0]
        ay = R10 * u + R11 * v + R12 * w - wind[1]
        az = R20 * u + R21 * v + R22 * w - wind[2]
        kd = k[DLIN] + k[DQUAD] * math.sqrt(ax * ax + ay * ay + az * az)
        fx -= kd * (R00 * ax + R10 * ay + R20 * az)
        fy -= kd * (R01 * ax + R11 * ay + R21 * az)
        fz -= kd * (R02 * ax + R12 * ay + R22 * az)
    # derivative
    wvx = q * w - r * v; wvy = r * u - p * w; wvz = p * v - q * u
    wrx = q * rgz - r * rgy; wry = r * rgx - p * rgz; wrz = p * rgy - q * rgx
    hx = k[IO + 0] * p + k[IO + 1] * q + k[IO + 2] * r
    hy = k[IO + 3] * p + k[IO + 4] * q + k[IO + 5] * r
    hz = k[IO + 6] * p + k[IO + 7] * q + k[IO + 8] * r
    b0 = fx - m * (wvx + q * wrz - r * wry)
    b1 = fy - m * (wvy + r * wrx - p * wrz)
    b2 = fz - m * (wvz + p * wry - q * wrx)
    b3 = K - (q * hz - r * hy) - m * (rgy * wvz - rgz * wvy)
    b4 = M - (r * hx - p * hz) - m * (rgz * wvx - rgx * wvz)
    b5 = N - (p * hy - q * hx) - m * (rgx * wvy - rgy * wvx)
    for i in range(6):
        j = MINV + 6 * i
        a = k[j] * b0 + k[j + 1] * b1 + k[j + 2] * b2 + k[j + 3] * b3 + k[j + 4] * b4 + k[j + 5] * b5
        out[3 + i if i < 3 else 7 + i] = a
    out[0] = R00 * u + R01 * v + R02 * w
    out[1] = R10 * u + R11 * v + R12 * w
    out[2] = R20 * u + R21 * v + R22 * w
    out[6] = 0.5 * (-qx * p - qy * q - qz * r)
    out[7] = 0.5 * (qw * p + qy * r - qz * q)
    out[8] = 0.5 * (qw * q + qz * p - qx * r)
    out[9] = 0.5 * (qw * r + qx * q - qy * p)


@njit(cache=True)
def rk4_step(x, cmd, h, k, wind):
    """One RK4 step of length h in place, quaternion renormalised (as dynamics.rk4_step)."""
    n = x.shape[0]
    k1 = np.empty(n); k2 = np.empty(n); k3 = np.empty(n); k4 = np.empty(n); y = np.empty(n)
    _derivative(x, cmd, k, wind, k1)
    for i in range(n):
        y[i] = x[i] + 0.5 * h * k1[i]
    _derivative(y, cmd, k, wind, k2)
    for i in range(n):
        y[i] = x[i] + 0.5 * h * k2[i]
    _derivative(y, cmd, k, wind, k3)
    for i in range(n):
        y[i] = x[i] + h * k3[i]
    _derivative(y, cmd, k, wind, k4)
    h6 = h / 6.0
    for i in range(n):
        x[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    nrm = 1.0 / math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    x[6] *= nrm; x[7] *= nrm; x[8] *= nrm; x[9] *= nrm


@njit(cache=True)
def rk4_steps(x, cmd, h, k, wind, n):
    """Up to ``n`` rk4_step calls in still air; stops after the step that takes the vehicle
    below the ground (the caller handles the contact). Returns the steps taken."""
    for j in range(n):
        rk4_step(x, cmd, h, k, wind)
        if x[2] < 0.0:
            return j + 1
    return n


_S = math.sqrt(0.5)


@njit(cache=True)
def state_sample(x, out):
    """The noise-free report of telemetry.sample: NED position, NED velocity, NED/FRD
    quaternion, FRD rates, each rounded to float32, into out[0:13] (the same expressions
    as quadlib.frames, in the same order)."""
    w, qx, qy, qz = x[6], x[7], x[8], x[9]
    R0, R1, R2 = 1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)
    R3, R4, R5 = 2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - w * qx)
    R6, R7, R8 = 2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), 1 - 2 * (qx * qx + qy * qy)
    u, v, ww = x[3], x[4], x[5]
    ve, vn, vu = R0 * u + R1 * v + R2 * ww, R3 * u + R4 * v + R5 * ww, R6 * u + R7 * v + R8 * ww
    vals = (x[1], x[0], -x[2], vn, ve, -vu, _S * (w + qz), _S * (qx + qy), _S * (qx - qy), _S * (w - qz),
            x[10], -x[11], -x[12])
    for j in range(13):
        out[j] = np.float32(vals[j])


# lockstep_step's answers
STEPPED, NOT_FAST, DUPLICATE, SLOW = range(4)
_IN_AIR = 2            # MAV_LANDED_STATE_IN_AIR
_QUALITY_OK = 100


@njit(cache=True)
def lockstep_step(rx, t_us, period_us, omega_max, set_rotors, x, k, wind, h, n, tx, seq, sysid, compid):
    """The simulator's whole control period for one datagram from the FC, in flight in
    still air: read HIL_ACTUATOR_CONTROLS (quadlib.wire), map the commands to rotor speeds
    (telemetry.rotor_command, then SimVehicle.saturate), run SimVehicle.advance's RK4 steps
    and write the state datagram of the next period into tx (LockstepServer._send_state).
    Returns (STEPPED, length of tx). Anything else is left to the Python path, with x
    untouched: DUPLICATE (an older stamp), NOT_FAST (not one clean frame), SLOW (a stamp
    from the future, a command outside [0, 1] to warn about, or a touch of the ground)."""
    c = np.empty(4)
    status, stamp = wire.get_controls(rx, c)
    if status != 1:
        return NOT_FAST, 0
    if stamp < t_us:
        return DUPLICATE, 0
    if stamp > t_us:
        return SLOW, 0
    cmd = np.empty(4)
    for j in range(4):
        if not (c[j] >= 0.0 and c[j] <= 1.0):
            return SLOW, 0
        o = omega_max * (c[j] if c[j] > 0.0 else 0.0)
        cmd[j] = (omega_max if o > omega_max else o) if o > 0.0 else 0.0
    before = x.copy()
    if set_rotors:
        x[13:17] = cmd
    rk4_steps(x, cmd, h, k, wind, n)
    if x[2] < 0.0:
        x[:] = before
        return SLOW, 0
    vals = np.empty(13)
    state_sample(x, vals)
    return STEPPED, wire.put_state(tx, t_us + period_us, vals, _QUALITY_OK, _IN_AIR, seq, sysid, compid)


def warm_up() -> None:
    """Compile (or load from numba's cache) before the first real step, so that cost is paid
    at start-up and never mid-flight, where the FC would take the pause for a lost link."""
    x = np.zeros(17)
    x[6] = 1.0
    rk4_step(x, np.zeros(4), 0.001, np.zeros(N_CONST), np.zeros(3))
    rk4_steps(x, np.zeros(4), 0.001, np.zeros(N_CONST), np.zeros(3), 1)
    state_sample(x, np.zeros(13))
    wire.warm_up()
    x[2] = 1.0
    lockstep_step(bytes(12), 0, 4000, 1.0, True, x, np.zeros(N_CONST), np.zeros(3), 0.001, 1,
                  np.zeros(512, np.uint8), 0, 1, 25)
