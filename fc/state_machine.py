"""The vehicle's state machine, with no sockets and no clock: armed or not, the mode, the
pre-arm checks, the start and end of flights, the lockstep answer, failsafes and mission
progress (the README's "The flight controller").

It is a plain object fed events, each with the wall time it happened (``now``, seconds on
the caller's monotonic clock): a simulator sample (``on_sample``), the simulator's answer
to a reset, a ground-station message heard, a tick (``tick``: failsafes and timeouts), and
the commands of ``fc.commands``. It acts only through the callables it is built with, so
the process shell (``fc.autopilot``) moves the bytes and the tests
(``tests/fc/test_state_machine.py``) drive it directly.

Simulated time stands still unless a flight is active: only then is a sample answered,
at once and exactly once (a repeated sample gets the same answer bytes again). Armed on the
ground without a flight (arming in HOLD) nothing is flown and nothing logged: a flight
starts with a takeoff, a mission, or OFFBOARD, and COM_DISARM_PRFLT disarms a vehicle that
was armed that long without taking off.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from fc import lockstep
from fc.control import ControlModel
from fc.executor import Speeds, goto_plan, hold_plan, land_plan, mission_plan, rtl_plan, takeoff_plan, velocity_plan
from fc.flight import Flight, Outcome
from fc.mission_server import MissionServer
from fc.param_store import ParamStore
from fc.telemetry import SIM_HEALTHY_S
from quadlib import frames, modes, udp
from quadlib import mission as M
from quadlib.modes import SUB_LAND, SUB_LOITER, SUB_MISSION, SUB_NAMES, SUB_RTL, SUB_TAKEOFF
from quadlib.simlink import ON_GROUND, QUALITY_CRASHED, VehicleSample, sample_from_state

ACCEPTED, DENIED, FAILED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED, mav.MAV_RESULT_FAILED
TEMPORARILY_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
HEARTBEAT, EXTENDED_SYS_STATE = mav.MAVLINK_MSG_ID_HEARTBEAT, mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
SYS_STATUS = mav.MAVLINK_MSG_ID_SYS_STATUS
MISSION_CURRENT = mav.MAVLINK_MSG_ID_MISSION_CURRENT
RESET_TIMEOUT_S = 2.0   # the simulator's COMMAND_ACK and its t = 0 state must come within this
OFFBOARD_LOSS_S = 0.5   # offboard setpoints: one within this to enter OFFBOARD (PX4: > 2 Hz), none this long → hold
HOME_ENU = (0.0, 0.0)   # home is the local frame's origin: RTL flies there


@dataclass
class PendingReset:
    deadline_s: float
    src: object                   # the COMMAND_LONG that asked: acknowledged when the reset ends
    sim_result: int | None = None  # the simulator's COMMAND_ACK result, once it came


class VehicleStateMachine:
    """Callables it acts through:

    - ``encode_controls(time_usec, controls) -> bytes``: the lockstep answer to a sample;
    - ``send_sim(data)``: send that answer (again, for a repeated sample);
    - ``reset_sim()``: ask the simulator to reset its vehicle (it answers ``on_sim_reset_ack``);
    - ``text(message, severity)``: STATUSTEXT to the ground stations;
    - ``publish(msg_id)``: send that telemetry message now (an event, not only a stream);
    - ``item_reached(seq)``: MISSION_ITEM_REACHED;
    - ``flight_ended(flight, number)``: write the log and report the flight's end;
    - ``ack(command, result, src)``: a COMMAND_ACK that had to wait (the reset's).
    """

    def __init__(self, params: ParamStore, missions: MissionServer, model: ControlModel, control_period_s: float,
                 home: M.Home, *, encode_controls, send_sim, reset_sim, text, publish, item_reached,
                 flight_ended, ack):
        self.params, self.missions, self.model, self.home = params, missions, model, home
        self.control_period_s = control_period_s
        self._encode, self._send_sim, self._reset_sim = encode_controls, send_sim, reset_sim
        self._text, self._publish, self._item_reached = text, publish, item_reached
        self._flight_ended, self._ack = flight_ended, ack
        self.armed = False
        self.sub_mode = SUB_LOITER
        self._sample: VehicleSample | None = None
        self._raw = None                     # (stamp, values, landed): a sample on_state took, not yet made one
        self.flight: Flight | None = None
        self.flights_flown = 0
        self.last_sim_s = -math.inf          # when the last sample came
        self.last_gcs_s = -math.inf          # when a ground station was last heard
        self.gcs_lost_reported = False
        self.reached = -1                    # the last mission item reported reached
        self.answered_us = -1                # the stamp of the last sample answered
        self.answer: bytes | None = None     # and the answer, sent again if that sample repeats
        self.pending_reset: PendingReset | None = None
        self.armed_s = -math.inf             # when it was armed (COM_DISARM_PRFLT)
        self.speed_m_s: float | None = None  # DO_CHANGE_SPEED's speed for the rest of this flight, None: MIS_CRUISE_SPD
        self.goto_target: tuple | None = None  # the point a goto (DO_REPOSITION) is flying to, for DO_CHANGE_SPEED
        self.offboard = False                # in OFFBOARD (main mode 6) rather than AUTO.sub_mode
        self.setpoint: tuple | None = None   # the last offboard setpoint: (pos, vel), each (x, y, z up) or None
        self.setpoint_s = -math.inf          # when it came
        self.flown_setpoint: tuple | None = None   # the setpoint the flight's plan was made from

    # -- what it knows -------------------------------------------------------------
    @property
    def custom_mode(self) -> int:
        """PX4's custom_mode word of the mode now (the HEARTBEAT's)."""
        return modes.OFFBOARD if self.offboard else modes.auto(self.sub_mode)

    def speeds(self) -> Speeds:
        """The parameters' speeds, the cruise one replaced by DO_CHANGE_SPEED's if one came."""
        speeds = self.params.speeds()
        if self.speed_m_s is None:
            return speeds
        return Speeds(speeds.takeoff_m_s, self.speed_m_s, speeds.land_m_s, speeds.accel_m_s2)

    def in_air(self) -> bool:
        return self.flight is not None and self.sample is not None and not self.sample.landed

    def sim_heard_within(self, now: float, seconds: float) -> bool:
        return self.sample is not None and now - self.last_sim_s < seconds

    def prearm_failure(self, now: float, force: bool = False) -> str | None:
        """Why arming is refused now, or None (README: Commands)."""
        if self.sample is None or now - self.last_sim_s > self.params.values["FS_SIM_TIMEOUT"]:
            return "no simulator link"
        if self.sample.crashed:
            return "the vehicle has crashed: reset it (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)"
        if not self.sample.landed:
            return "the vehicle is not on the ground"
        if self.pending_reset is not None:
            return "a reset is in progress"
        if force:
            return None
        if self.sub_mode == SUB_MISSION and not self.offboard:   # PX4 checks a mission when it starts
            return M.validate_mission(self.missions.items, self.home)
        if self.offboard and now - self.setpoint_s > OFFBOARD_LOSS_S:
            return "in OFFBOARD without setpoints (stream SET_POSITION_TARGET_LOCAL_NED first)"
        return None

    # -- events from the simulator -------------------------------------------------
    def on_sample(self, s: VehicleSample, now: float) -> None:
        """A state from the simulator; in flight, answered at once (the lockstep hot path).
        In flight only a state that moves simulated time on shows the simulator alive: one
        that re-sends an old instant (it was reset by someone, or never hears our answers)
        runs into FS_SIM_TIMEOUT like silence does."""
        regained = self.flight is None and not self.sim_heard_within(now, SIM_HEALTHY_S)
        if self.flight is None or s.time_usec > self.answered_us:
            self.last_sim_s = now
        changed = self.sample is None or self.sample.landed != s.landed
        self.sample = s
        if changed:
            self._publish(EXTENDED_SYS_STATE)
        if regained:   # the sensors turn healthy: said now, not at the next 1 Hz SYS_STATUS
            self._publish(SYS_STATUS)
        if self.pending_reset is not None and self.pending_reset.sim_result == ACCEPTED and s.time_usec == 0:
            self._finish_reset(ACCEPTED)
        if self.flight is None:
            return
        if s.time_usec <= self.answered_us:
            if s.time_usec == self.answered_us:
                self._send_sim(self.answer)    # our answer was lost: the same bits again
            return
        self._step(s)

    def on_sim_reset_ack(self, result: int) -> None:
        if self.pending_reset is not None:
            self.pending_reset.sim_result = result

    def on_state(self, time_usec: int, state, now: float) -> bool:
        """``on_sample`` for the lockstep hot path: a sample quadlib.wire.get_state read into
        ``state`` (15 values: its landed state and quality last), answered in a compiled flight
        without making its VehicleSample, which ``sample`` makes when it is asked for. False,
        having changed nothing, for a sample that needs ``on_sample``: no flight or a plain one,
        a stamp not past the last answered, a crash, a landed state that changed, a reset."""
        f = self.flight
        landed = bool(state[14] == ON_GROUND)
        if (f is None or not f.compiled or time_usec <= self.answered_us or state[13] == QUALITY_CRASHED
                or self.pending_reset is not None or self._sample is None or landed != self._sample.landed):
            return False
        self.last_sim_s = now
        self._raw = (time_usec, state.copy(), landed)
        self._answer(f, time_usec, f.step_state(time_usec, state, landed, False))
        return True

    def on_frame(self, data: bytes, end, now: float) -> tuple:
        """``on_state`` for a datagram not yet read, in one compiled call when it can
        (Flight.answer_frame: a new state on a path leg, answered and sent); else the state
        only read into ``end.state`` (quadlib.wire.FcEnd), for on_state or on_sample. ``end``
        must be the FcEnd whose ``controls`` is this machine's encode_controls (fc.autopilot's
        sim_end): the answer is framed in its buffer and counted on its sequence. Returns
        (get_state's found, time_usec, whether it was answered here)."""
        f = self.flight
        if f is None or self.pending_reset is not None or self._sample is None:
            found, stamp = end.parse(data)
            return found, stamp, False
        landed = self._sample.landed
        status, stamp, got = f.answer_frame(data, end, self.answered_us, landed)
        if status != lockstep.ANSWERED:
            return got, stamp, False
        self._answered_frame(f, stamp, landed, end, got, now)
        return 1, stamp, True

    def _answered_frame(self, f: Flight, stamp: int, landed: bool, end, length: int, now: float) -> None:
        """After Flight.answer_frame (or serve) took the step for the state in end.state."""
        self.last_sim_s = now
        self._raw = (stamp, end.state.copy(), landed)
        self._answer(f, stamp, f.controls, end.sent(length) if f.outcome is None else None)

    def serve(self, end, fd: int, buffers, sim, until_s: float):
        """``on_frame`` for datagram after datagram received on socket ``fd``, each answered
        in the compiled loop (Flight.serve) while the flight goes on along one leg with a compiled fill and
        nothing but the answer is due (``_answer``'s other cases: the take-off's end, another
        mission item); ``end`` as for on_frame, ``buffers`` and ``sim`` as Flight.serve takes
        them. None, having read nothing, when it cannot; else (why, value) as
        fc.lockstep.serve_leg returns them, what it answered taken as on_frame takes it."""
        f = self.flight
        if (f is None or self.pending_reset is not None or self._sample is None or not f.serving
                or (self.sub_mode == SUB_TAKEOFF and not f.in_mission and f.kind == "hold")
                or (f.in_mission and f.seq >= 0 and f.seq != self.missions.current)):
            return None
        landed = self._sample.landed
        why, value, steps, answered, stamp, length, last = f.serve(fd, buffers, sim, until_s, end, self.answered_us,
                                                                   landed)
        if steps:   # what on_frame and _answer did for each
            self.answered_us, self.last_sim_s = answered, last
            self._raw = (answered, buffers[4].copy(), landed)
            if why != udp.TAIL:
                self.answer = end.tx[:length].tobytes()
        if why == udp.TAIL:
            self._answered_frame(f, stamp, landed, end, length, last)
        return why, value

    @property
    def sample(self) -> VehicleSample | None:
        """The last sample from the simulator."""
        if self._raw is not None:
            time_usec, v, landed = self._raw
            self._sample, self._raw = sample_from_state(time_usec, v.tolist(), landed, False), None
        return self._sample

    @sample.setter
    def sample(self, s: VehicleSample | None) -> None:
        self._sample, self._raw = s, None

    def _step(self, s: VehicleSample) -> None:
        """One lockstep step: commands for ``s``, sent unless the flight just ended."""
        f = self.flight
        self._answer(f, s.time_usec, f.step(s))

    def _answer(self, f: Flight, time_usec: int, controls, answer: bytes | None = None) -> None:
        """``answer``: the frame of ``controls`` already written (Flight.answer_frame's). A step
        that ends the flight is not answered: nothing is framed for it (a frame framed and not
        sent would leave a gap in the MAVLink sequence the simulator sees)."""
        self.answered_us = time_usec
        if f.outcome is not None:
            self.answer = None
        else:
            self.answer = self._encode(time_usec, controls) if answer is None else answer
        if self.sub_mode == SUB_TAKEOFF and not f.in_mission and f.kind == "hold" and f.outcome is None:
            self.sub_mode = SUB_LOITER         # at the takeoff's altitude: hold there, as PX4 does
            self._publish(HEARTBEAT)
        if f.in_mission and f.seq >= 0 and f.seq != self.missions.current:
            self._progress(f.seq)
        if f.outcome is not None:
            if f.outcome is Outcome.COMPLETED and f.in_mission:   # touchdown: the NAV_LAND is reached too
                for done in range(self.reached + 1, len(self.missions.items)):
                    self._item_reached(done)
                    self.reached = done
                self.missions.completed = True
                self._publish(MISSION_CURRENT)
            self._end_flight()
        else:
            self._send_sim(self.answer)

    def _progress(self, seq: int) -> None:
        """The mission's current item became ``seq``: the ones before it are reached."""
        for done in range(max(self.missions.current, self.reached + 1), seq):
            self._item_reached(done)
            self.reached = done
        self.missions.current = seq
        self._publish(MISSION_CURRENT)

    # -- events from the ground stations and the clock ------------------------------
    def on_gcs_heard(self, now: float) -> None:
        self.last_gcs_s = now
        self.gcs_lost_reported = False

    def tick(self, now: float) -> None:
        """Failsafes and timeouts (README: Failsafes)."""
        values = self.params.values
        if self.armed and now - self.last_sim_s > values["FS_SIM_TIMEOUT"]:
            if self.flight is not None:
                self.flight.abort(Outcome.SIM_LOST)
                self._end_flight()
            else:
                self.armed = False
            self._text("simulator link lost: motors off, disarmed", mav.MAV_SEVERITY_CRITICAL)
        if self.pending_reset is not None and now > self.pending_reset.deadline_s:
            self._finish_reset(FAILED)
            self._text("reset failed: the simulator did not answer", mav.MAV_SEVERITY_ERROR)
        if (self.flight is not None and self.last_gcs_s > -math.inf and now - self.last_gcs_s > values["FS_GCS_TIMEOUT"]
                and not self.gcs_lost_reported):
            self.gcs_lost_reported = True
            if values["FS_GCS_ACTION"] == 1 and self.flight.kind != "land":
                self.set_mode(SUB_LAND)
                self._text("GCS link lost: landing", mav.MAV_SEVERITY_WARNING)
            else:
                self._text("GCS link lost: mission continues", mav.MAV_SEVERITY_WARNING)
        if self.offboard and now - self.setpoint_s > OFFBOARD_LOSS_S:
            self.set_mode(SUB_LOITER)
            self._text(f"offboard setpoints lost for {OFFBOARD_LOSS_S:g} s: holding (AUTO.LOITER)",
                       mav.MAV_SEVERITY_WARNING)
        prflt = values["COM_DISARM_PRFLT"]
        if (self.armed and prflt > 0 and now - self.armed_s > prflt
                and (self.flight is None or not self.flight.airborne)):
            if self.flight is not None:
                self.flight.abort(Outcome.AUTO_DISARMED)
                self._end_flight()
            else:
                self.armed = False
                self._publish(HEARTBEAT)
            self._text(f"disarmed: armed {prflt:g} s without taking off (COM_DISARM_PRFLT)", mav.MAV_SEVERITY_INFO)

    # -- commands (results are MAV_RESULT) ------------------------------------------
    def arm(self, now: float, force: bool = False) -> int:
        """Arm after the pre-arm checks; in MISSION mode the mission starts at once, as on PX4."""
        if self.armed:
            return ACCEPTED
        why = self.prearm_failure(now, force)
        if why:
            self._text(f"arming refused: {why}", mav.MAV_SEVERITY_CRITICAL)
            return DENIED
        self.armed = True
        self.armed_s = now
        self.speed_m_s = None
        self._text("armed", mav.MAV_SEVERITY_INFO)
        self._publish(HEARTBEAT)
        if self.offboard and self.setpoint is not None:
            self._start_flight(self._offboard_plan(self._position()), in_mission=False, what="offboard")
        elif self.sub_mode == SUB_MISSION:
            self._start_mission(self.missions.current)
        return ACCEPTED

    def disarm(self, force: bool = False) -> int:
        """Disarm; in flight only on the ground or when forced (the flight is aborted)."""
        if self.flight is not None:
            in_air = not (self.sample and self.sample.landed)
            if in_air and not force:
                self._text("disarm refused in the air (force with 21196)", mav.MAV_SEVERITY_WARNING)
                return DENIED
            self.flight.abort(Outcome.DISARMED)
            self._end_flight()
        if self.armed:
            self.armed = False
            self._publish(HEARTBEAT)
        return ACCEPTED

    def start_mission(self, first: int = 0) -> int:
        """MAV_CMD_MISSION_START: fly the mission from item ``first`` (0 if out of range)."""
        if not self.armed:
            return TEMPORARILY_REJECTED
        items = self.missions.items
        why = M.validate_mission(items, self.home)
        if why:
            self._text(f"mission start refused: {why}", mav.MAV_SEVERITY_WARNING)
            return DENIED
        if self.flight is not None and self.flight.in_mission:
            return ACCEPTED
        if not 0 <= first < len(items):
            first = 0
        self.missions.current = first
        self.offboard = False
        self.missions.completed = False
        if self.flight is None:
            self._start_mission(first)
        else:
            self.sub_mode = SUB_MISSION
            here = self.flight.last_ref.pos_m
            self.flight.set_plan(mission_plan(items, self.home, here, self.speeds(), first),
                                 self.answered_us, in_mission=True)
        return ACCEPTED

    def takeoff(self, altitude_m: float) -> int:
        """MAV_CMD_NAV_TAKEOFF: climb straight up to ``altitude_m`` above the ground, then hold
        there in AUTO.LOITER."""
        if not self.armed or self.flight is not None:
            self._text("takeoff refused: " + ("arm first" if not self.armed else "already flying"),
                       mav.MAV_SEVERITY_WARNING)
            return TEMPORARILY_REJECTED
        self.sub_mode, self.offboard = SUB_TAKEOFF, False
        self._start_flight(takeoff_plan(self._position(), altitude_m, self.speeds()), in_mission=False)
        return ACCEPTED

    def set_mode(self, sub: int) -> bool:
        """Switch to AUTO.``sub``; False (with a STATUSTEXT) for a mode not flown here, MISSION
        that cannot start, or RTL on the ground. In flight, HOLD holds, LAND lands and RTL
        returns from the current reference."""
        if sub not in SUB_NAMES:
            return False
        if sub == SUB_RTL and not self.in_air():
            self._text("RTL refused: the vehicle is not flying", mav.MAV_SEVERITY_WARNING)
            return False
        if sub == SUB_MISSION:
            if self.armed:
                return self.start_mission(0) == ACCEPTED
            self.sub_mode, self.offboard = SUB_MISSION, False
            return True
        self.offboard = False
        if sub == SUB_TAKEOFF:
            self.sub_mode = SUB_TAKEOFF
            return True
        self.sub_mode = sub
        if self.flight is not None:
            here = self.flight.last_ref.pos_m if self.flight.last_ref else self._position()
            if sub == SUB_LOITER:
                plan = hold_plan(here)
            elif sub == SUB_RTL:
                plan = rtl_plan(here, HOME_ENU, self.params.values["RTL_RETURN_ALT"], self.speeds())
            else:
                plan = land_plan(here, self.speeds())
            self._fly(plan)
        self._publish(HEARTBEAT)
        return True

    def goto(self, target) -> int:
        """MAV_CMD_DO_REPOSITION: fly to ``target`` (x, y, z up, m) and hold there (AUTO.LOITER)."""
        if not self.in_air():
            self._text("goto refused: the vehicle is not flying (take off first)", mav.MAV_SEVERITY_WARNING)
            return DENIED
        self.sub_mode, self.offboard = SUB_LOITER, False
        self.goto_target = tuple(target)
        self._fly(goto_plan(self.flight.last_ref.pos_m, self.goto_target, self.speeds()), keep_target=True)
        self._publish(HEARTBEAT)
        return ACCEPTED

    def change_speed(self, speed_m_s: float | None) -> int:
        """MAV_CMD_DO_CHANGE_SPEED: the path speed for the rest of this flight (None: back to
        MIS_CRUISE_SPD); a mission or a goto under way is flown on from here at it."""
        self.speed_m_s = speed_m_s
        f = self.flight
        if f is not None and f.last_ref is not None:
            here = f.last_ref.pos_m
            if f.in_mission:
                f.set_plan(mission_plan(self.missions.items, self.home, here, self.speeds(), max(f.seq, 0)),
                           self.answered_us)
            elif self.goto_target is not None and f.kind == "goto":
                self._fly(goto_plan(here, self.goto_target, self.speeds()), keep_target=True)
            elif f.kind == "rtl":
                self._fly(rtl_plan(here, HOME_ENU, self.params.values["RTL_RETURN_ALT"], self.speeds()))
        self._text(f"speed {self.speeds().cruise_m_s:g} m/s", mav.MAV_SEVERITY_INFO)
        return ACCEPTED

    # -- offboard ------------------------------------------------------------------
    def on_setpoint(self, now: float, pos, vel) -> None:
        """SET_POSITION_TARGET_LOCAL_NED, checked: a position and/or a velocity (x, y, z up; None
        where ignored). In OFFBOARD and in flight, a new one replans the reference at once."""
        self.setpoint, self.setpoint_s = (pos, vel), now
        if self.offboard and self.flight is not None and self.setpoint != self.flown_setpoint:
            self._fly(self._offboard_plan(self.flight.last_ref.pos_m, self.flight.last_ref.vel_m_s))

    def set_offboard(self, now: float) -> bool:
        """Enter OFFBOARD (PX4 main mode 6): only while setpoints stream. Armed on the ground, the
        flight starts at once; disarmed, it starts when armed."""
        if now - self.setpoint_s > OFFBOARD_LOSS_S:
            self._text(f"OFFBOARD refused: no setpoint in the last {OFFBOARD_LOSS_S:g} s "
                       f"(stream SET_POSITION_TARGET_LOCAL_NED above 2 Hz first)", mav.MAV_SEVERITY_WARNING)
            return False
        if self.offboard:
            return True
        self.offboard = True
        self.goto_target = None
        if self.flight is not None:
            self._fly(self._offboard_plan(self.flight.last_ref.pos_m, self.flight.last_ref.vel_m_s))
        elif self.armed:
            self._start_flight(self._offboard_plan(self._position()), in_mission=False, what="offboard")
        self._publish(HEARTBEAT)
        return True

    def _offboard_plan(self, here, vel_here=(0.0, 0.0, 0.0)):
        self.flown_setpoint = self.setpoint
        pos, vel = self.setpoint
        if pos is not None:
            return goto_plan(here, pos, self.speeds())
        return velocity_plan(here, vel_here, vel, self.params.values["MIS_ACCEL"])

    def _fly(self, plan, keep_target: bool = False) -> None:
        """Fly ``plan`` from now on in this flight, out of any mission."""
        if not keep_target:
            self.goto_target = None
        self.flight.set_plan(plan, self.answered_us, in_mission=False)
        self.missions.locked = False

    def request_reset(self, now: float, src) -> int | None:
        """Reset the simulated vehicle (disarmed only); None: acknowledged once it is done."""
        if self.armed:
            return TEMPORARILY_REJECTED
        self.pending_reset = PendingReset(now + RESET_TIMEOUT_S, src)
        self._reset_sim()
        return None

    # -- flights -------------------------------------------------------------------
    def _position(self) -> tuple:
        return frames.pos_ned_to_enu(*self.sample.pos_ned_m)

    def _start_mission(self, first: int) -> None:
        self.missions.completed = False
        plan = mission_plan(self.missions.items, self.home, self._position(), self.speeds(), first)
        self.sub_mode = SUB_MISSION
        self._start_flight(plan, in_mission=True)

    def _start_flight(self, plan, in_mission: bool, what: str | None = None) -> None:
        controller = self.params.make_controller(self.model, self.control_period_s)
        self.flight = Flight(controller, plan, self.params.limits(), self.sample.time_usec, in_mission)
        self.missions.locked = in_mission
        self.reached = -1
        self.answered_us = -1
        self.answer = None
        self._text(f"flight {self.flights_flown + 1} started: {controller.name}, "
                   f"{what or ('mission' if in_mission else SUB_NAMES[self.sub_mode].lower())}",
                   mav.MAV_SEVERITY_INFO)
        self._step(self.sample)  # the state we hold: the frozen clock starts again at once

    def _end_flight(self) -> None:
        f = self.flight
        self.flight = None
        self.flights_flown += 1
        self.armed = False
        self.sub_mode, self.offboard = SUB_LOITER, False
        self.speed_m_s = self.goto_target = None
        self.missions.locked = False
        self._flight_ended(f, self.flights_flown)
        self._publish(HEARTBEAT)
        self._publish(EXTENDED_SYS_STATE)

    def _finish_reset(self, result: int) -> None:
        src = self.pending_reset.src
        self.pending_reset = None
        if result == ACCEPTED:
            self.answered_us, self.answer = -1, None
            self.missions.current = 0
            self.missions.completed = False
            self.sub_mode = SUB_LOITER
            self._text("vehicle reset to its initial state", mav.MAV_SEVERITY_INFO)
        self._ack(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, result, src)
