"""One flight, pure: each simulator sample → rotor commands, a log row, maybe an ending.

The FC process feeds it samples in lockstep; the in-process harness does the same, so
both produce the same log and indices bit for bit. Time is simulated time since the
flight began (mission start).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

import numpy as np

from fc import compiled_step as kernel
from fc import lockstep
from fc.control import Controller, Reference
from fc.control.controller import Memory
from fc.executor import Plan
from fc.step import Compiled, control_step_plain, memory_from, memory_values
from quadlib import flightlog, simlink, udp
from quadlib.simlink import VehicleSample


class Outcome(enum.Enum):
    """How a flight ended; the value is the sentence the GCS is told."""

    COMPLETED = "landed at the end of the mission"
    LANDED_EARLY = "touched down before the mission's landing"
    CRASHED = "crashed: the simulator reported a hard impact"
    DIVERGED_TILT = "diverged: tilt past FS_TILT_MAX"
    DIVERGED_POSITION = "diverged: position error past FS_POS_ERR_MAX"
    DIVERGED_TIME = "diverged: flight longer than FS_TIME_MAX"
    CONTROLLER_FAULT = "aborted: the controller reported a fault"
    SIM_LOST = "aborted: simulator link lost"
    DISARMED = "aborted: disarmed by command"
    AUTO_DISARMED = "disarmed: never took off within COM_DISARM_PRFLT"

    @property
    def diverged(self) -> bool:
        return self.name.startswith("DIVERGED") or self is Outcome.CONTROLLER_FAULT

    def severity(self, kind: str) -> int:
        """The MAV_SEVERITY its STATUSTEXT carries, the flight's last leg being ``kind``: a
        landing where one was flown (the mission's, or a LAND mode's — asked for by a ground
        station or by the GCS-lost failsafe, which warned on its own) is a normal end, INFO;
        a disarm on command NOTICE; a touchdown in another leg WARNING; a diverged flight or a
        controller fault ERROR; a crash or a lost simulator CRITICAL."""
        if self is Outcome.COMPLETED or (self is Outcome.LANDED_EARLY and kind == "land"):
            return mav.MAV_SEVERITY_INFO
        if self is Outcome.DISARMED:
            return mav.MAV_SEVERITY_NOTICE
        if self is Outcome.LANDED_EARLY:
            return mav.MAV_SEVERITY_WARNING
        if self in (Outcome.CRASHED, Outcome.SIM_LOST):
            return mav.MAV_SEVERITY_CRITICAL
        return mav.MAV_SEVERITY_ERROR


# outcomes by fc.lockstep's codes (its judge decides them)
ENDINGS = {lockstep.CRASHED: Outcome.CRASHED, lockstep.COMPLETED: Outcome.COMPLETED,
           lockstep.LANDED_EARLY: Outcome.LANDED_EARLY, lockstep.CONTROLLER_FAULT: Outcome.CONTROLLER_FAULT,
           lockstep.DIVERGED_TILT: Outcome.DIVERGED_TILT, lockstep.DIVERGED_POSITION: Outcome.DIVERGED_POSITION,
           lockstep.DIVERGED_TIME: Outcome.DIVERGED_TIME}
LOG_ROWS = 8192   # rows a flight's log starts with (a figure-8 takes 7,300); it doubles when full
_UNKNOWN = object()   # Flight._window not yet looked up for the last step's plan time


@dataclass(frozen=True)
class Limits:
    tilt_max_rad: float = 1.2
    pos_err_max_m: float = 5.0
    time_max_s: float = 300.0


class Flight:
    """``step`` runs the compiled period (fc.compiled_step.period: the step, the log row and
    the carried memory in one call, the reference written by Plan.fill straight into its
    input) when numba is there, and the readable path (fc.step.control_step_plain and this
    module's own row) otherwise or when an input is not finite; the two give the same bits."""

    def __init__(self, controller: Controller, plan: Plan, limits: Limits, t0_us: int, in_mission: bool = True):
        self.controller, self.limits, self.t0_us = controller, limits, t0_us
        self._memory = controller.initial_memory()   # the readable path's; the compiled one's is in _inp
        self.controls = (0.0, 0.0, 0.0, 0.0)
        self._log = np.empty((LOG_ROWS, len(flightlog.COLUMNS)))
        self._n = 0
        self._compiled = kernel.COMPILED
        if self._compiled:
            c = controller.compiled
            if c is None:
                c = controller.compiled = Compiled(controller)
            self._k, self._out, self._pid = c.k, c.out, c.pid
            self._inp = np.zeros(kernel.N_IN)
            self._carry(self._memory)
        self._air = np.zeros(3)   # airborne, the altitude at the last lift-off, the most risen above it since
        self._state = np.zeros(15)   # step()'s sample, as quadlib.wire.get_state writes one
        self.outcome: Outcome | None = None
        self.in_mission = in_mission
        self.seq = -1
        self.kind = ""
        self._ref: Reference | None = None
        self._tau = None            # the plan time of the last step_state
        self.set_plan(plan, t0_us)

    def set_plan(self, plan: Plan, now_us: int, in_mission: bool | None = None) -> None:
        """Fly ``plan`` from ``now_us`` on (a mode change); the log and indices continue."""
        self.plan, self.plan_t0_us = plan, now_us
        self._window, self._tau = _UNKNOWN, None   # the next step's leg is looked up by step_state (its kind too)
        if in_mission is not None:
            self.in_mission = in_mission

    def answer_frame(self, rx, end, answered_us: int, landed_before: bool):
        """``step_state`` and the answer's frame, from a datagram not yet read, in one compiled
        call (fc.lockstep.answer_leg) while the leg of the last step_state goes on, if it
        has a compiled fill (Leg.compiled: a path, a goto, an RTL's level leg, a take-off, a landing, a
        hold; ``kind`` stays what step_state set,
        and a new plan's first step is step_state's): (status,
        time_usec, found or frame length). ANSWERED: the step is taken (the log row, the
        reference, ``seq``, ``outcome``, ``controls``; the HIL_ACTUATOR_CONTROLS in end's
        buffer, its length last, its sequence number not yet counted); PARSED: the state is
        in ``end.state`` for step_state to answer, nothing else changed; NOT_FAST: no fast
        state in it, get_state's found last. ``end``: the quadlib.wire.FcEnd it came on."""
        w = self._window
        if w is _UNKNOWN:
            w = self._window = None if self._tau is None or not self._compiled else self.plan.window(self._tau)
        if w is None:
            found, stamp = end.parse(rx)
            return (lockstep.PARSED if found == 1 else lockstep.NOT_FAST), stamp, found
        start, duration, (shape, ramp, knots, coef, seqs) = w
        self._grow()
        lim, m = self.limits, end.mav
        status, stamp, code, seq, n = lockstep.answer_leg(
            rx, end.state, self._k, self._inp, self._out, self._log[self._n], self._air, self.t0_us, self.plan_t0_us,
            start, duration, shape, ramp, knots, coef, seqs, answered_us, landed_before, self.kind == "takeoff",
            self.kind == "land" and self.in_mission, lim.tilt_max_rad, lim.pos_err_max_m, lim.time_max_s, end.tx,
            m.seq, m.srcSystem, m.srcComponent)
        if status != lockstep.ANSWERED:
            return status, stamp, (code if status == lockstep.NOT_FAST else 1)
        self._answered(stamp, code, seq)
        return status, stamp, n

    def _answered(self, stamp: int, code: int, seq: int) -> None:
        """After answer_leg answered the state stamped ``stamp``: the step taken."""
        self._tau = (stamp - self.plan_t0_us) * 1e-6
        self.seq = int(seq)
        self._ref = None
        self._taken(code, (stamp - self.t0_us) * 1e-6)
        if self.outcome is not None:
            self._stop_rotors()

    @property
    def serving(self) -> bool:
        """Whether ``serve`` may take the next datagrams: the flight goes on along a leg with a compiled fill
        that answer_frame has already looked up for the last step's plan time."""
        w = self._window
        return w is not None and w is not _UNKNOWN and self.outcome is None

    def serve(self, fd: int, buffers, sim, until_s: float, end, answered_us: int, landed_before: bool) -> tuple:
        """answer_frame for datagram after datagram received on socket ``fd`` from ``sim``
        (a quadlib.udp address), each answer sent there, in one compiled loop
        (fc.lockstep.serve_leg) while ``serving`` and until ``until_s`` on the monotonic
        clock. ``buffers``: (rx, src, srclen, clock, held) for it. Returns (why, value, steps,
        answered_us, time_usec, length, last_s) as serve_leg does; the steps it answered are
        taken (rows, plan time, commands; the frames counted on end's sequence), and on TAIL
        so is the last one, as answer_frame takes it (its frame not counted)."""
        start, duration, (shape, ramp, knots, coef, seqs) = self._window
        rx, src, srclen, clock, held = buffers
        lim, m = self.limits, end.mav
        why, value, steps, n, answered, mav_seq, stamp, code, seq, length, last = lockstep.serve_leg(
            fd, rx, src, srclen, sim, clock, until_s, self._log, self._n, held, end.state, self._k, self._inp,
            self._out, self._air, self.t0_us, self.plan_t0_us, start, duration, shape, ramp, knots, coef, seqs, self.seq,
            answered_us, landed_before, self.kind == "takeoff", self.kind == "land" and self.in_mission,
            lim.tilt_max_rad, lim.pos_err_max_m, lim.time_max_s, end.tx, m.seq, m.srcSystem, m.srcComponent)
        self._n = n
        if steps:
            m.seq = mav_seq
            self._tau = (answered - self.plan_t0_us) * 1e-6
            self._ref = None
            self.controls = tuple(self._out[kernel.CMD:kernel.CMD + 4].tolist())
        if why == udp.FULL:
            self._grow()
        elif why == udp.TAIL:
            self._answered(stamp, code, seq)
        return why, value, steps, answered, stamp, length, last

    @property
    def rows(self) -> np.ndarray:
        """The log so far (a view: rows × flightlog.COLUMNS)."""
        return self._log[:self._n]

    @property
    def last_ref(self) -> Reference | None:
        """The reference of the last step."""
        if self._ref is None and self._compiled and self.kind:   # kind: a reference was filled in
            r = self._inp[kernel.RPOS:kernel.RPOS + 15].tolist()
            self._ref = Reference(pos_m=tuple(r[0:3]), vel_m_s=tuple(r[3:6]), acc_m_s2=tuple(r[6:9]),
                                  jerk_m_s3=tuple(r[9:12]), snap_m_s4=tuple(r[12:15]))
        return self._ref

    @property
    def compiled(self) -> bool:
        """Whether steps run the compiled period (numba there), so ``step_state`` may be called."""
        return self._compiled

    @property
    def airborne(self) -> bool:
        return bool(self._air[lockstep.AIRBORNE] != 0.0)

    @property
    def liftoff_z(self) -> float:
        return float(self._air[lockstep.LIFTOFF_Z])

    @property
    def risen_m(self) -> float:
        return float(self._air[lockstep.RISEN])

    def step(self, s: VehicleSample) -> tuple:
        """Commands answering sample ``s``; sets ``outcome`` when the flight is over."""
        if self._compiled:
            st = self._state
            st[:kernel.LAST] = (*s.pos_ned_m, *s.vel_ned_m_s, *s.q_ned_frd, *s.rates_frd_rad_s)
            return self.step_state(s.time_usec, st, s.landed, s.crashed, s)
        t = (s.time_usec - self.t0_us) * 1e-6
        tau = (s.time_usec - self.plan_t0_us) * 1e-6
        self._grow()
        ref, self.seq, self.kind = self.plan.reference(tau)
        self._ref = ref
        self._step_plain(s, t, ref, self._memory)
        if self.outcome is not None:
            self._stop_rotors()
        return self.controls

    def step_state(self, time_usec: int, state, landed: bool, crashed: bool, s: VehicleSample | None = None) -> tuple:
        """``step`` on the compiled path for a sample held as an array (the 13 values of
        quadlib.wire.get_state, which the FC's lockstep link reads straight into one): the
        reference, then the period and the judge in one compiled call (fc.lockstep). ``s``,
        the same sample as a VehicleSample, is built from ``state`` if the readable path
        needs it (a non-finite input)."""
        t = (time_usec - self.t0_us) * 1e-6
        tau = self._tau = (time_usec - self.plan_t0_us) * 1e-6
        self._window = _UNKNOWN
        self._grow()
        inp = self._inp
        self.seq, self.kind = self.plan.fill(tau, inp, kernel.RPOS)
        self._ref = None
        lim = self.limits
        code = lockstep.period_judged(self._k, inp, self._out, self._log[self._n], t, float(self.seq), state,
                                      self._air, crashed, landed, self.kind == "takeoff",
                                      self.kind == "land" and self.in_mission, lim.tilt_max_rad, lim.pos_err_max_m,
                                      lim.time_max_s)
        if code != lockstep.FAULTED:
            self._taken(code, t)
        else:   # a non-finite input: the readable path reports the fault
            if s is None:
                s = simlink.sample_from_state(time_usec, state[:kernel.LAST].tolist(), landed, crashed)
            self._step_plain(s, t, self.last_ref, self.memory)
            self._carry(self._memory)
        if self.outcome is not None:
            self._stop_rotors()
        return self.controls

    def _taken(self, code: int, t: float) -> None:
        """After a compiled period that ran (code: the judge's): its row counted, its commands,
        how the flight ends (NEAR_POSITION_LIMIT settled as the readable judge would)."""
        self._n += 1
        self.controls = tuple(self._out[kernel.CMD:kernel.CMD + 4].tolist())
        if code == lockstep.NEAR_POSITION_LIMIT:
            lim, x = self.limits, self._out[kernel.X:kernel.X + 12].tolist()
            code = lockstep.settle(code, x[8], x[10], x[6], tuple(self._inp[kernel.RPOS:kernel.RPOS + 3].tolist()), t,
                                   lim.pos_err_max_m, lim.time_max_s)
        self.outcome = ENDINGS.get(code)

    def _grow(self) -> None:
        if self._n == len(self._log):
            self._log = np.concatenate([self._log, np.empty_like(self._log)])

    def _stop_rotors(self) -> None:
        self.controls = (0.0, 0.0, 0.0, 0.0)
        if self._compiled:
            self._inp[kernel.LAST:kernel.LAST + 4] = self.controls

    def _carry(self, memory: Memory) -> None:
        """What the compiled period carries, from a step of the readable path: commands and memory."""
        self._inp[kernel.LAST:kernel.LAST + 4] = self.controls
        self._inp[kernel.FVALID:kernel.N_IN] = memory_values(memory, self._pid)

    @property
    def memory(self) -> Memory:
        """The controller's memory for the next step, as the readable path holds it."""
        if not self._compiled:
            return self._memory
        if self._inp[kernel.FVALID] == 0.0:
            return self.controller.initial_memory()
        return memory_from(self._inp.tolist(), kernel.FILT, kernel.LMEM, self._pid)

    def _step_plain(self, s, t, ref, memory) -> None:
        r = control_step_plain(self.controller, s, ref, memory, self.controls)
        x = r.state.x
        self._memory = r.output.memory
        self.controls = r.controls
        p, q, rr = s.rates_frd_rad_s[0], -s.rates_frd_rad_s[1], -s.rates_frd_rad_s[2]
        self._log[self._n] = (t, x[8], x[10], x[6], x[9], x[11], x[7], x[0], x[2], x[4], p, q, rr,
                              *ref.pos_m, *ref.vel_m_s, *ref.acc_m_s2, ref.yaw_rad, *r.output.U, *r.controls, self.seq)
        self._n += 1
        self.outcome = self._judge(s, t, x, ref.pos_m, r.output.fault)

    def _judge(self, s, t, x, ref_pos, fault):
        lim = self.limits
        code = lockstep.judge(self._air, s.crashed, s.landed, self.kind == "takeoff",
                              self.kind == "land" and self.in_mission, bool(fault), x[0], x[2], x[6], x[8], x[10],
                              ref_pos[0], ref_pos[1], ref_pos[2], t, lim.tilt_max_rad, lim.pos_err_max_m,
                              lim.time_max_s)
        return ENDINGS.get(lockstep.settle(code, x[8], x[10], x[6], tuple(ref_pos), t, lim.pos_err_max_m,
                                           lim.time_max_s))

    def abort(self, outcome: Outcome) -> None:
        if self.outcome is None:
            self.outcome = outcome
        self._stop_rotors()

    def log_array(self):
        """The log rows as one float64 array (rows × flightlog.COLUMNS), a copy."""
        return self.rows.copy()

    def summary(self, data=None) -> dict:
        """Indices (float64) over the whole flight (``data``: log_array(), if already made)
        and the flags the GCS needs."""
        data = self.log_array() if data is None else data
        idx = flightlog.log_indices(data)
        out = self.outcome
        return {"completed": out is Outcome.COMPLETED, "crashed": out is Outcome.CRASHED,
                "diverged": bool(out and out.diverged), "outcome": out.name if out else "RUNNING",
                "flight_time_s": float(data[-1, 0]) if len(data) else 0.0, "samples": len(data),
                **{k: idx["total"][k] for k in ("iae", "ise", "itae", "itse")}, "per_axis": idx}
