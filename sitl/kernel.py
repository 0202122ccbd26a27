"""The simulator's lockstep period compiled with numba: array layout and glue around the
model of sitl.dynamics, whose compiled functions are the only copy of the physics.

``rk4_step(x, cmd, h, consts, wind)`` advances the 17-state array ``x`` in place with
``consts = body_constants(body)`` (both from sitl.dynamics); ``rk4_steps`` runs a
control period of them, ``state_sample`` writes the report, ``lockstep_step`` does a
whole period for one datagram. Without numba (or with NUMBA_DISABLE_JIT=1) the same text
runs as plain Python and gives the same bits.
"""
from __future__ import annotations

import math

import numpy as np

from quadlib import udp, wire
from quadlib.jit import cache_follows, njit
from sitl import dynamics
from sitl.dynamics import N_CONSTANTS, N_STATE, Slot, body_constants, rotation, to_world
from sitl.dynamics import rk4_step_in_place as rk4_step

__all__ = ["N_CONSTANTS", "body_constants", "rk4_step", "rk4_steps", "state_sample", "lockstep_step",
           "STEPPED", "NOT_FAST", "DUPLICATE", "SLOW", "lockstep_serve", "LEFT", "RECV_FAILED", "SEND_FAILED",
           "DUE", "warm_up"]


@njit(cache=True)
def rk4_steps(x, cmd, h, consts, wind, n):
    """Up to ``n`` rk4_step calls in still air; stops after the step that takes the vehicle
    below the ground (the caller handles the contact). Returns the steps taken."""
    for j in range(n):
        rk4_step(x, cmd, h, consts, wind)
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
    ve, vn, vu = to_world(rotation(w, qx, qy, qz), x[3], x[4], x[5])
    vals = (x[1], x[0], -x[2], vn, ve, -vu, _S * (w + qz), _S * (qx + qy), _S * (qx - qy), _S * (w - qz),
            x[10], -x[11], -x[12])
    for j in range(13):
        out[j] = np.float32(vals[j])


# lockstep_step's answers
STEPPED, NOT_FAST, DUPLICATE, SLOW = range(4)
_IN_AIR = 2            # MAV_LANDED_STATE_IN_AIR
_QUALITY_OK = 100


@njit(cache=True)
def lockstep_step(rx, t_us, period_us, x, consts, wind, h, n, tx, seq, sysid, compid):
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
    omega_max = consts[Slot.omega_max]
    cmd = np.empty(4)
    for j in range(4):
        if not (c[j] >= 0.0 and c[j] <= 1.0):
            return SLOW, 0
        o = omega_max * (c[j] if c[j] > 0.0 else 0.0)
        cmd[j] = (omega_max if o > omega_max else o) if o > 0.0 else 0.0
    before = x.copy()
    if consts[Slot.tau_motor_s] <= 0.0:     # ideal rotors: the speeds are the command
        x[13:17] = cmd
    rk4_steps(x, cmd, h, consts, wind, n)
    if x[2] < 0.0:
        x[:] = before
        return SLOW, 0
    vals = np.empty(13)
    state_sample(x, vals)
    return STEPPED, wire.put_state(tx, t_us + period_us, vals, _QUALITY_OK, _IN_AIR, seq, sysid, compid)


LEFT, RECV_FAILED, SEND_FAILED, DUE = udp.LEFT, udp.RECV_FAILED, udp.SEND_FAILED, udp.DUE   # lockstep_serve's answers


@njit(cache=True, nogil=True)   # it waits in recvfrom: the process's other threads run meanwhile
def lockstep_serve(fd, rx, src, srclen, driver, t_us, period_us, x, consts, wind, h, n, tx, seq, sysid, compid,
                   ts, until_s):
    """LockstepServer's loop while the vehicle flies in still air, compiled: receive on
    socket ``fd`` (blocking, with the resend timeout), and answer each datagram from
    ``driver`` (a quadlib.udp address) that lockstep_step steps with the next state, sent to
    it — what handle_datagram does for it, period after period, without the interpreter.
    Returns (why, value, steps, t_us, seq, size, last_s) once: LEFT, a datagram of ``value``
    bytes in ``rx`` (its sender in ``src``) that is not such a step, for the Python path;
    RECV_FAILED or SEND_FAILED with the errno as value (a timeout is EAGAIN); DUE, the
    monotonic clock past ``until_s`` after a step. ``steps`` periods were served, the last
    state (``size`` bytes of ``tx``) sent at ``last_s`` on the monotonic clock."""
    steps, size, last = 0, 0, 0.0
    while True:
        got = udp.recv(fd, rx, src, srclen)
        if got < 0:
            return RECV_FAILED, -got, steps, t_us, seq, size, last
        if not udp.same(src, driver):
            return LEFT, got, steps, t_us, seq, size, last
        code, length = lockstep_step(rx[:got], t_us, period_us, x, consts, wind, h, n, tx, seq, sysid, compid)
        if code != STEPPED:
            return LEFT, got, steps, t_us, seq, size, last
        t_us += period_us
        seq = (seq + 2) % 256       # the two frames it wrote
        steps += 1
        size = length
        last = udp.monotonic(ts)
        sent = udp.send(fd, tx, length, driver)
        if sent < 0:
            return SEND_FAILED, -sent, steps, t_us, seq, size, last
        if last >= until_s:
            return DUE, 0, steps, t_us, seq, size, last


cache_follows(__name__, dynamics, wire, udp)   # these kernels inline the model, the MAVLink frames' code, the calls


def warm_up() -> None:
    """Compile (or load from numba's cache) before the first real step, so that cost is paid
    at start-up and never mid-flight, where the FC would take the pause for a lost link."""
    x = np.zeros(N_STATE)
    x[6] = 1.0
    consts = np.zeros(N_CONSTANTS)
    rk4_step(x, np.zeros(4), 0.001, consts, np.zeros(3))
    rk4_steps(x, np.zeros(4), 0.001, consts, np.zeros(3), 1)
    state_sample(x, np.zeros(13))
    wire.warm_up()
    x[2] = 1.0
    consts[Slot.omega_max] = 1.0
    lockstep_step(bytes(12), 0, 4000, x, consts, np.zeros(3), 0.001, 1, np.zeros(512, np.uint8), 0, 1, 25)
    if udp.AVAILABLE:   # one datagram from nobody it serves: the loop hands it back at once
        with udp.looped(bytes(12)) as s:
            lockstep_serve(s.fileno(), np.zeros(64, np.uint8), np.zeros(16, np.uint8), np.zeros(1, np.uint32),
                           np.zeros(16, np.uint8), 0, 4000, x, consts, np.zeros(3), 0.001, 1, np.zeros(512, np.uint8),
                           0, 1, 25, np.zeros(2, np.int64), 0.0)
