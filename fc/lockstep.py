"""A flight's lockstep period after its reference: the sample into the period's input, the
control period (fc.compiled_step.period), and the flight's judge of how it ends — one
compiled call, so that the FC's answer to a simulator state spends its time in compiled
code, not in the interpreter between numba calls (issue 18: the link's cost per step).

``judge`` is the one text of the flight's end conditions (fc.flight.Flight._judge calls it
on the readable path too); ``period_judged`` is what Flight.step runs when numba is there.
Outcome codes are indexes into fc.flight's ENDINGS.
"""
from __future__ import annotations

import math

from fc import compiled_step as kernel
from fc import executor, vehicle_state
from fc.control import backstepping, gains, mixer, outer, pid, smc, types
from quadlib import fastlink, frames, params, simlink, udp, wire
from quadlib.jit import cache_follows, njit

NONE, CRASHED, COMPLETED, LANDED_EARLY, CONTROLLER_FAULT, DIVERGED_TILT, DIVERGED_POSITION, DIVERGED_TIME = range(8)
# the position error within a hair of FS_POS_ERR_MAX: Python decides it with math.dist (a
# correctly rounded norm numba has not got; the plain formula can differ from it by an ulp)
NEAR_POSITION_LIMIT = 8
NEAR = 1e-12
FAULTED = -1                 # period_judged: a non-finite input, nothing carried; the readable path takes over
AIRBORNE, LIFTOFF_Z, RISEN = 0, 1, 2   # the judge's memory, a float64 array of 3
# A touchdown in a takeoff leg before the vehicle has risen this far above where it lifted
# off is a hop at lift-off (thrust just above the weight, a noisy state, a gust), not a
# landing: the takeoff goes on, as PX4's land detector would not call it landed either.
TAKEOFF_CLEARANCE_M = 0.05


@njit(cache=True)
def judge(air, crashed, landed, takeoff_leg, landing_in_mission, fault, roll, pitch, z, x, y,
          ref_x, ref_y, ref_z, t, tilt_max, pos_err_max, time_max):
    """How the flight ends at this step (an outcome code, NONE to go on), from the simulator's
    flags, the control state (roll, pitch, and the ENU position x, y, z up) and the reference
    position; ``air`` (AIRBORNE, LIFTOFF_Z, RISEN) is updated as the vehicle lifts off and
    lands. NEAR_POSITION_LIMIT leaves the last two checks to the caller (``settle``)."""
    if crashed:
        return CRASHED
    if not landed:
        if air[AIRBORNE] == 0.0:
            air[LIFTOFF_Z] = z
        air[AIRBORNE] = 1.0
        air[RISEN] = max(air[RISEN], z - air[LIFTOFF_Z])
    elif air[AIRBORNE] != 0.0:
        if takeoff_leg and air[RISEN] < TAKEOFF_CLEARANCE_M:
            air[AIRBORNE], air[RISEN] = 0.0, 0.0    # a hop at lift-off: still taking off
        else:
            return COMPLETED if landing_in_mission else LANDED_EARLY
    if fault:
        return CONTROLLER_FAULT
    tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
    if tilt > tilt_max:
        return DIVERGED_TILT
    dx, dy, dz = x - ref_x, y - ref_y, z - ref_z
    err = math.sqrt(dx * dx + dy * dy + dz * dz)
    if abs(err - pos_err_max) <= NEAR * pos_err_max:
        return NEAR_POSITION_LIMIT
    if err > pos_err_max:
        return DIVERGED_POSITION
    if t > time_max:
        return DIVERGED_TIME
    return NONE


@njit(cache=True)
def period_judged(k, inp, out, row, t, seq, state, air, crashed, landed, takeoff_leg, landing_in_mission,
                  tilt_max, pos_err_max, time_max):
    """The sample ``state`` (NED position, velocity, quaternion, FRD rates: the 13 values of
    quadlib.wire.get_state) into inp, ``kernel.period`` (the step, the log row, the carried
    memory), then ``judge``. Returns the outcome code, or FAULTED (the period's fault: no row,
    nothing carried)."""
    for j in range(kernel.LAST):
        inp[j] = state[j]
    if kernel.period(k, inp, out, row, t, seq) != 0.0:
        return FAULTED
    x = kernel.X
    return judge(air, crashed, landed, takeoff_leg, landing_in_mission, False, out[x], out[x + 2], out[x + 6],
                 out[x + 8], out[x + 10], inp[kernel.RPOS], inp[kernel.RPOS + 1], inp[kernel.RPOS + 2], t,
                 tilt_max, pos_err_max, time_max)


# answer_leg's status: the answer is in tx; the state was read but is Python's to answer;
# no fast frame (pymavlink's)
ANSWERED, PARSED, NOT_FAST = 0, 1, 2
_CRASHED, _ON_GROUND = simlink.QUALITY_CRASHED, simlink.ON_GROUND


@njit(cache=True)
def answer_leg(rx, state, k, inp, out, row, air, t0_us, plan_t0_us, start, duration, shape, ramp, knots, coef,
               seqs, answered_us, landed_before, takeoff_leg, landing_in_mission, tilt_max, pos_err_max, time_max,
               tx, mav_seq, sysid, compid):
    """The FC's whole answer to a simulator datagram in one call, for the common step: a new
    state (past ``answered_us``), not crashed, its landed state as before, in a compiled
    flight on a leg with a compiled fill (fc.executor.Leg.compiled: a spline, a take-off, a
    landing, a hold) whose plan time lies in [start, start + duration). The state read into
    ``state`` (quadlib.wire.get_state), the reference of the leg's ``shape`` (fc.executor's
    leg_fill, as Plan.fill: the leg's time min(τ − start, duration), the mission item
    from ``seqs``), ``period_judged``, and the HIL_ACTUATOR_CONTROLS of its commands into tx
    with MAVLink sequence ``mav_seq`` (quadlib.wire.put_controls). Returns (status, time_usec,
    outcome code, mission item, frame length): PARSED (the state is in ``state``, nothing
    else touched) for any other datagram with a state, and for a period's fault after the
    reference was written (code FAULTED), NOT_FAST without one (get_state's found, 0 or
    wire.NOT_FAST, is then the code)."""
    found, stamp = wire.get_state(rx, state)
    if found != 1:
        return NOT_FAST, stamp, found, -1, 0
    landed = state[14] == _ON_GROUND
    tau = (stamp - plan_t0_us) * 1e-6
    if stamp <= answered_us or state[13] == _CRASHED or landed != landed_before or not (start <= tau < start + duration):
        return PARSED, stamp, NONE, -1, 0
    leg_tau = tau - start
    if duration < leg_tau:
        leg_tau = duration
    passed = executor.leg_fill(shape, leg_tau, ramp, knots, coef, inp, kernel.RPOS)
    if passed < 0:   # a shape it does not know: nothing written, Python's to answer
        return PARSED, stamp, NONE, -1, 0
    seq = seqs[min(passed, len(seqs) - 1)]
    t = (stamp - t0_us) * 1e-6
    code = period_judged(k, inp, out, row, t, float(seq), state, air, False, landed, takeoff_leg, landing_in_mission,
                         tilt_max, pos_err_max, time_max)
    if code == FAULTED:
        return PARSED, stamp, FAULTED, seq, 0
    n = wire.put_controls(tx, stamp, out[kernel.CMD:kernel.CMD + 4], mav_seq, sysid, compid)
    return ANSWERED, stamp, code, seq, n


@njit(cache=True, nogil=True)   # it waits in recvfrom: the process's other threads run meanwhile
def serve_leg(fd, rx, src, srclen, sim, clock, until_s, log, n_row, held, state, k, inp, out, air, t0_us,
              plan_t0_us, start, duration, shape, ramp, knots, coef, seqs, seq_held, answered_us, landed_before,
              takeoff_leg, landing_in_mission, tilt_max, pos_err_max, time_max, tx, mav_seq, sysid, compid):
    """The FC's loop while a flight goes on along a leg answer_leg flies, compiled: receive on socket
    ``fd`` (blocking, with its timeout) and answer each datagram from the simulator (``sim``,
    a quadlib.udp address) that answer_leg answers, its row in ``log[n_row]``, the
    frame sent back at once, the state kept in ``held`` — what Autopilot._on_sim does for
    it, step after step, without the interpreter. A step that ends the flight, comes near
    the position limit or reaches another mission item than ``seq_held`` is taken but not
    sent (TAIL): its bookkeeping is the interpreter's. Returns (why, value, steps, n_row,
    answered_us, mav_seq, time_usec, code, seq, length, last_s) as of the ``steps`` answered
    and sent: why and value as quadlib.udp says (LEFT: ``value`` bytes in ``rx``, read
    into ``state`` and left as answer_leg leaves them; TAIL: the step's time_usec, code,
    seq and frame ``length``, its row at ``n_row``, its frame not counted in ``mav_seq``;
    else ``length`` is the last sent frame's, still in ``tx``); ``last_s``, the monotonic
    clock after the last step taken."""
    steps, last, length = 0, 0.0, 0
    while True:
        if n_row >= log.shape[0]:
            return udp.FULL, 0, steps, n_row, answered_us, mav_seq, 0, NONE, seq_held, length, last
        got = udp.recv(fd, rx, src, srclen)
        if got < 0:
            return udp.RECV_FAILED, -got, steps, n_row, answered_us, mav_seq, 0, NONE, seq_held, length, last
        if not udp.same(src, sim):
            return udp.LEFT, got, steps, n_row, answered_us, mav_seq, 0, NONE, seq_held, length, last
        status, stamp, code, seq, n = answer_leg(
            rx[:got], state, k, inp, out, log[n_row], air, t0_us, plan_t0_us, start, duration, shape, ramp, knots, coef,
            seqs,
            answered_us, landed_before, takeoff_leg, landing_in_mission, tilt_max, pos_err_max, time_max, tx, mav_seq,
            sysid, compid)
        if status != ANSWERED:
            return udp.LEFT, got, steps, n_row, answered_us, mav_seq, 0, NONE, seq_held, length, last
        last = udp.monotonic(clock)
        if code != NONE or seq != seq_held:
            return udp.TAIL, got, steps, n_row, answered_us, mav_seq, stamp, code, seq, n, last
        n_row += 1
        steps += 1
        answered_us, length = stamp, n
        mav_seq = (mav_seq + 1) % 256
        held[:] = state
        sent = udp.send(fd, tx, n, sim)
        if sent < 0:
            return udp.SEND_FAILED, -sent, steps, n_row, answered_us, mav_seq, 0, NONE, seq_held, length, last
        if last >= until_s:
            return udp.DUE, 0, steps, n_row, answered_us, mav_seq, 0, NONE, seq_held, length, last


def settle(code: int, x: float, y: float, z: float, ref, t: float, pos_err_max: float, time_max: float) -> int:
    """``judge``'s code with NEAR_POSITION_LIMIT decided: the position error as math.dist
    gives it (what the readable judge always used), then the time."""
    if code != NEAR_POSITION_LIMIT:
        return code
    if math.dist((x, y, z), ref) > pos_err_max:
        return DIVERGED_POSITION
    return DIVERGED_TIME if t > time_max else NONE


def warm_up() -> None:
    """Compile (or load from the cache) before a process opens its sockets."""
    import numpy as np

    for law, n in (("smc", 12), ("backstepping", 8), ("pid", 13)):
        k = np.ones(kernel.GAINS + n)
        k[kernel.LAW] = kernel.LAW_ID[law]
        inp, state = np.zeros(kernel.N_IN), np.zeros(15)
        state[kernel.Q] = 1.0
        period_judged(k, inp, np.zeros(kernel.N_OUT), np.zeros(32), 0.0, 0.0, state, np.zeros(3), False, True,
                      False, False, 1.2, 5.0, 300.0)
    judge(np.zeros(3), False, True, False, False, True, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.2, 5.0, 300.0)
    tx = np.zeros(512, np.uint8)   # a state as the simulator frames it, answered on a small path leg
    vals = np.zeros(13)
    vals[kernel.Q] = 1.0
    rx = bytes(tx[:wire.put_state(tx, 4000, vals, 100, simlink.IN_AIR, 0, 1, 25)])
    shape, ramp, knots, coef, seqs = executor.warm_up().compiled
    k = np.ones(kernel.GAINS + 12)
    k[kernel.LAW] = kernel.LAW_ID["smc"]
    answer_leg(rx, np.zeros(15), k, np.zeros(kernel.N_IN), np.zeros(kernel.N_OUT), np.zeros(32), np.zeros(3),
               0, 0, 0.0, 1.0, shape, ramp, knots, coef, seqs, -1, False, False, False, 1.2, 5.0, 300.0, tx, 0, 1, 1)
    if udp.AVAILABLE:   # the state from nobody it serves: the loop hands it back at once
        with udp.looped(rx) as s:
            serve_leg(s.fileno(), np.zeros(512, np.uint8), np.zeros(16, np.uint8), np.zeros(1, np.uint32),
                         np.zeros(16, np.uint8), np.zeros(2, np.int64), 0.0, np.zeros((2, 32)), 0, np.zeros(15),
                         np.zeros(15), k, np.zeros(kernel.N_IN), np.zeros(kernel.N_OUT), np.zeros(3), 0, 0, 0.0, 1.0,
                         shape, ramp, knots, coef, seqs, 0, -1, False, False, False, 1.2, 5.0, 300.0, tx, 0, 1, 1)


cache_follows(__name__, kernel, backstepping, mixer, outer, pid, smc, types, vehicle_state, frames, params, gains,
              executor, wire, simlink, fastlink, udp)   # as compiled_step, and the spline, the frames, the calls
