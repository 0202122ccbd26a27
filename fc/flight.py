"""One flight, pure: each simulator sample → rotor commands, a log row, maybe an ending.

The FC process feeds it samples in lockstep; the in-process harness does the same, so
both produce the same log and indices bit for bit. Time is simulated time since the
flight began (mission start).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from fc.control import Controller
from fc.executor import Plan
from fc.step import control_step
from quadlib import flightlog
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


# A touchdown in a takeoff leg before the vehicle has risen this far above where it lifted
# off is a hop at lift-off (thrust just above the weight, a noisy state, a gust), not a
# landing: the takeoff goes on, as PX4's land detector would not call it landed either.
TAKEOFF_CLEARANCE_M = 0.05


@dataclass(frozen=True)
class Limits:
    tilt_max_rad: float = 1.2
    pos_err_max_m: float = 5.0
    time_max_s: float = 300.0


class Flight:
    def __init__(self, controller: Controller, plan: Plan, limits: Limits, t0_us: int, in_mission: bool = True):
        self.controller, self.limits, self.t0_us = controller, limits, t0_us
        self.memory = controller.initial_memory()
        self.controls = (0.0, 0.0, 0.0, 0.0)
        self.rows: list[tuple] = []
        self.airborne = False
        self.liftoff_z = 0.0      # altitude at the last lift-off, and the most risen above it since
        self.risen_m = 0.0
        self.outcome: Outcome | None = None
        self.in_mission = in_mission
        self.seq = -1
        self.kind = ""
        self.last_ref = None
        self.set_plan(plan, t0_us)

    def set_plan(self, plan: Plan, now_us: int, in_mission: bool | None = None) -> None:
        """Fly ``plan`` from ``now_us`` on (a mode change); the log and indices continue."""
        self.plan, self.plan_t0_us = plan, now_us
        if in_mission is not None:
            self.in_mission = in_mission

    def step(self, s: VehicleSample) -> tuple:
        """Commands answering sample ``s``; sets ``outcome`` when the flight is over."""
        t = (s.time_usec - self.t0_us) * 1e-6
        ref, seq, kind = self.plan.reference((s.time_usec - self.plan_t0_us) * 1e-6)
        self.seq, self.kind, self.last_ref = seq, kind, ref
        r = control_step(self.controller, s, ref, self.memory, self.controls)
        x = r.state.x
        self.memory = r.output.memory
        self.controls = r.controls
        p, q, rr = s.rates_frd_rad_s[0], -s.rates_frd_rad_s[1], -s.rates_frd_rad_s[2]
        self.rows.append((t, x[8], x[10], x[6], x[9], x[11], x[7], x[0], x[2], x[4], p, q, rr,
                          *ref.pos_m, *ref.vel_m_s, *ref.acc_m_s2, ref.yaw_rad, *r.output.U, *r.controls, seq))
        self.outcome = self._judge(s, t, x, ref, r.output.fault)
        if self.outcome is not None:
            self.controls = (0.0, 0.0, 0.0, 0.0)
        return self.controls

    def _judge(self, s, t, x, ref, fault):
        if s.crashed:
            return Outcome.CRASHED
        if not s.landed:
            if not self.airborne:
                self.liftoff_z = x[6]
            self.airborne = True
            self.risen_m = max(self.risen_m, x[6] - self.liftoff_z)
        elif self.airborne:
            if self.kind == "takeoff" and self.risen_m < TAKEOFF_CLEARANCE_M:
                self.airborne, self.risen_m = False, 0.0    # a hop at lift-off: still taking off
            else:
                return Outcome.COMPLETED if (self.kind == "land" and self.in_mission) else Outcome.LANDED_EARLY
        if fault:
            return Outcome.CONTROLLER_FAULT
        tilt = math.acos(max(-1.0, min(1.0, math.cos(x[0]) * math.cos(x[2]))))
        if tilt > self.limits.tilt_max_rad:
            return Outcome.DIVERGED_TILT
        err = math.dist((x[8], x[10], x[6]), ref.pos_m)
        if err > self.limits.pos_err_max_m:
            return Outcome.DIVERGED_POSITION
        if t > self.limits.time_max_s:
            return Outcome.DIVERGED_TIME
        return None

    def abort(self, outcome: Outcome) -> None:
        if self.outcome is None:
            self.outcome = outcome
        self.controls = (0.0, 0.0, 0.0, 0.0)

    def log_array(self):
        """The log rows as one float64 array (rows × flightlog.COLUMNS)."""
        import numpy as np

        return np.asarray(self.rows, dtype=float).reshape(-1, len(flightlog.COLUMNS))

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
