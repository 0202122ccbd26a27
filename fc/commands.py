"""The command table: each MAV_CMD the FC serves, by COMMAND_LONG or COMMAND_INT, and its
handler, which reads the command's parameters and asks the vehicle state machine, the
mission server or telemetry. Every command gets one COMMAND_ACK (UNSUPPORTED if not in the
table, with a STATUSTEXT saying so); SET_MODE and SET_POSITION_TARGET_LOCAL_NED (offboard
setpoints), messages without an acknowledgement, are served here too: a refused one is
told in a STATUSTEXT (at most once a second for the setpoint stream).

No sockets: built with the ``ack(command, result, src)`` callable and the parts it drives,
tested directly (tests/fc/test_commands.py).
"""
from __future__ import annotations

import math
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mav

from fc.mission_server import MissionServer
from fc.state_machine import VehicleStateMachine
from fc.telemetry import Telemetry
from quadlib import frames, modes
from quadlib.params import BY_NAME

class Refused(ValueError):
    """A command field that is not what the command needs; the sentence says which."""


FORCE_ARM_MAGIC = 21196          # COMPONENT_ARM_DISARM param2: arm without pre-arm checks, disarm in the air
MAX_SPEED_M_S = BY_NAME["MIS_CRUISE_SPD"].max   # DO_CHANGE_SPEED, DO_REPOSITION speed, offboard velocity
MAX_GOTO_M = 1000.0              # a goto or an offboard position this far from home (horizontally) is refused
HEIGHT_RANGE_M = (0.2, 100.0)    # a goto's height above home
OFFBOARD_UP_RANGE_M = (0.0, 100.0)   # an offboard position's height above home
TEXT_EVERY_S = 1.0               # a refused setpoint stream is told at most this often
INT32_MAX = 2 ** 31 - 1          # COMMAND_INT x, y: "not set"
# SET_POSITION_TARGET_LOCAL_NED type_mask bits (POSITION_TARGET_TYPEMASK): 1 = ignore that field
IGNORE_POS, IGNORE_VEL, IGNORE_ACC = 0b111, 0b111 << 3, 0b111 << 6
FORCE_SET, IGNORE_YAW, IGNORE_YAW_RATE = 1 << 9, 1 << 10, 1 << 11
ACCEPTED, DENIED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED
TEMPORARILY_REJECTED, UNSUPPORTED = mav.MAV_RESULT_TEMPORARILY_REJECTED, mav.MAV_RESULT_UNSUPPORTED
AMSL_FRAMES = {mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT}   # COMMAND_INT frames whose z is above mean sea level
RELATIVE_FRAMES = {mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}   # z above home


def whole(value, lo: int, hi: int) -> int | None:
    """A float field meant as an integer: the integer if it is one in [lo, hi], else None."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value == int(value) and lo <= value <= hi):
        return None
    return int(value)


class Command(NamedTuple):
    """One COMMAND_LONG or COMMAND_INT as a handler sees it."""

    id: int                 # MAV_CMD
    params: tuple           # param1..param7; COMMAND_INT's x, y (int) and z are the last three
    frame: int | None       # COMMAND_INT's MAV_FRAME; None for COMMAND_LONG
    src: object             # the message (its sender is acknowledged)


class CommandTable:
    """A handler takes (command, now): a ``Command`` and the wall time in s. It returns a
    MAV_RESULT, None when the acknowledgement comes later (the reset's), or (result, what to
    do once acknowledged)."""

    def __init__(self, vehicle: VehicleStateMachine, missions: MissionServer, telemetry: Telemetry, ack,
                 text=lambda message, severity=mav.MAV_SEVERITY_WARNING: None):
        self.vehicle, self.missions, self.tele, self.ack, self.text = vehicle, missions, telemetry, ack, text
        self.handlers = {
            mav.MAV_CMD_COMPONENT_ARM_DISARM: self._arm,
            mav.MAV_CMD_MISSION_START: self._mission_start,
            mav.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mav.MAV_CMD_NAV_LAND: self._land,
            mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: self._rtl,
            mav.MAV_CMD_DO_REPOSITION: self._reposition,
            mav.MAV_CMD_DO_CHANGE_SPEED: self._change_speed,
            mav.MAV_CMD_DO_ORBIT: self._orbit,
            mav.MAV_CMD_DO_SET_MODE: self._set_mode,
            mav.MAV_CMD_DO_SET_STANDARD_MODE: self._standard_mode,
            mav.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_current,
            mav.MAV_CMD_SET_MESSAGE_INTERVAL: self._interval,
            mav.MAV_CMD_REQUEST_MESSAGE: lambda c, now: self._request(self._whole(c, 0, 0, 2 ** 24 - 1)),
            mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                lambda c, now: self._request(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
            mav.MAV_CMD_GET_HOME_POSITION: lambda c, now: self._request(mav.MAVLINK_MSG_ID_HOME_POSITION),
            mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._reboot,
        }

    def handle(self, msg, now: float) -> bool:
        """Serve COMMAND_LONG, COMMAND_INT or SET_MODE; False if ``msg`` is none of them."""
        kind = msg.get_type()
        if kind == "COMMAND_LONG":
            self.execute(Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5,
                                               msg.param6, msg.param7), None, msg), now)
        elif kind == "COMMAND_INT":
            self.execute(Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y,
                                               msg.z), msg.frame, msg), now)
        elif kind == "SET_MODE":
            self.set_mode_message(msg.base_mode, msg.custom_mode, now)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self.setpoint(msg, now)
        else:
            return False
        return True

    def _whole(self, c: Command, i: int, lo: int, hi: int) -> int:
        """param{i+1} of ``c`` as an integer in [lo, hi], or the command is refused (Refused)."""
        v = whole(c.params[i], lo, hi)
        if v is None:
            raise Refused(f"command {c.id}: param{i + 1} = {c.params[i]!r} is not an integer in [{lo}, {hi}]")
        return v

    def execute(self, c: Command, now: float) -> None:
        handler = self.handlers.get(c.id)
        if handler is None:
            entry = mav.enums["MAV_CMD"].get(c.id)
            self.text(f"command {c.id} ({entry.name if entry else 'unknown'}) is not supported here",
                      mav.MAV_SEVERITY_WARNING)
            self.ack(c.id, UNSUPPORTED, c.src)
            return
        try:
            result = handler(c, now)
        except Refused as why:
            self.text(f"{why}: refused", mav.MAV_SEVERITY_WARNING)
            result = DENIED
        after = None
        if isinstance(result, tuple):
            result, after = result
        if result is not None:
            self.ack(c.id, result, c.src)
        if after is not None:
            after()

    def set_mode_message(self, base_mode: int, custom_mode: int, now: float = 0.0) -> None:  # integers on the wire
        """SET_MODE: PX4's custom mode, AUTO sub modes and OFFBOARD."""
        if base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self._switch(modes.main_of(custom_mode), modes.sub_of(custom_mode), now)

    def _switch(self, main: int, sub: int, now: float) -> bool:
        """AUTO.sub or OFFBOARD; a mode not flown here is told in a STATUSTEXT."""
        if main == modes.MAIN_OFFBOARD:
            return self.vehicle.set_offboard(now)
        if main == modes.MAIN_AUTO and sub in modes.SUB_NAMES:
            return self.vehicle.set_mode(sub)
        self.text(f"mode {modes.name(modes.custom_mode(main, sub))} refused: only AUTO."
                  f"{'/'.join(modes.SUB_NAMES.values())} and OFFBOARD are flown here", mav.MAV_SEVERITY_WARNING)
        return False

    def setpoint(self, msg, now: float) -> None:
        """SET_POSITION_TARGET_LOCAL_NED → the vehicle's offboard setpoint, or a STATUSTEXT why not."""
        why = None
        try:
            pos, vel = self._setpoint_fields(msg)
        except Refused as exc:
            why = str(exc)
        if why is None:
            self.vehicle.on_setpoint(now, pos, vel)
        elif now - self._setpoint_told_s >= TEXT_EVERY_S:
            self._setpoint_told_s = now
            self.text(f"SET_POSITION_TARGET_LOCAL_NED refused: {why}", mav.MAV_SEVERITY_WARNING)

    _setpoint_told_s = -math.inf

    @staticmethod
    def _setpoint_fields(msg):
        """(position, velocity) in the local frame (x East, y North, z Up; m, m/s), each None
        where type_mask ignores it; Refused for what this FC does not fly."""
        if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
            raise Refused(f"frame {msg.coordinate_frame}: only MAV_FRAME_LOCAL_NED (1) is flown")
        mask = msg.type_mask
        if mask & FORCE_SET or (mask & IGNORE_ACC) != IGNORE_ACC:
            raise Refused("acceleration and force setpoints are not flown (set type_mask bits 6-9)")
        out = []
        for bits, values, what, limit in ((IGNORE_POS, (msg.x, msg.y, msg.z), "position", None),
                                          (IGNORE_VEL, (msg.vx, msg.vy, msg.vz), "velocity", MAX_SPEED_M_S)):
            given = mask & bits
            if given == bits:
                out.append(None)
                continue
            if given:
                raise Refused(f"a {what} with some axes ignored is not flown: give all three or none")
            if not all(math.isfinite(v) for v in values):
                raise Refused(f"{what} {values} is not finite")
            enu = frames.pos_ned_to_enu(*(float(v) for v in values))
            if limit is not None and math.hypot(*enu) > limit:
                raise Refused(f"velocity {math.hypot(*enu):.1f} m/s is over {limit:g} m/s")
            if limit is None and (math.hypot(enu[0], enu[1]) > MAX_GOTO_M
                                  or not OFFBOARD_UP_RANGE_M[0] <= enu[2] <= OFFBOARD_UP_RANGE_M[1]):
                raise Refused(f"position {values} m (NED) is not within {MAX_GOTO_M:g} m of home and "
                              f"{OFFBOARD_UP_RANGE_M} m above it")
            out.append(enu)
        if out == [None, None]:
            raise Refused("type_mask ignores both position and velocity")
        return tuple(out)

    # -- handlers ------------------------------------------------------------------
    def _arm(self, c, now):
        p = c.params
        force = p[1] == FORCE_ARM_MAGIC
        if p[0] == 1:
            return self.vehicle.arm(now, force)
        if p[0] == 0:
            return self.vehicle.disarm(force)
        return DENIED

    def _mission_start(self, c, now):
        first = c.params[0]
        return self.vehicle.start_mission(int(first) if math.isfinite(first) else 0)

    def _takeoff(self, c, now):
        """param7 / z is the altitude: above mean sea level for COMMAND_LONG, as PX4 reads it
        (and QGroundControl sends home AMSL + the height), and for COMMAND_INT in a global
        frame; above home in a relative one."""
        z = c.params[6]
        height = z - self.vehicle.home.alt_m if c.frame is None or c.frame in AMSL_FRAMES else z
        default = self.vehicle.params.values["MIS_TAKEOFF_ALT"]
        return self.vehicle.takeoff(height if math.isfinite(height) and height > 0 else default)

    def _land(self, c, now):
        return ACCEPTED if self.vehicle.set_mode(modes.SUB_LAND) else TEMPORARILY_REJECTED

    def _rtl(self, c, now):
        return ACCEPTED if self.vehicle.set_mode(modes.SUB_RTL) else DENIED

    def _reposition(self, c, now):
        """DO_REPOSITION: param1 ground speed (m/s; −1 or NaN: the speed in force), param2 flags,
        param4 yaw (ignored: yaw is held), then latitude, longitude (NaN, or INT32_MAX in
        COMMAND_INT: where the vehicle is) and altitude (NaN: the current one) — AMSL for
        COMMAND_LONG and global COMMAND_INT frames, above home in relative ones."""
        p = c.params
        if c.frame is not None and c.frame not in AMSL_FRAMES | RELATIVE_FRAMES:
            raise Refused(f"DO_REPOSITION: frame {c.frame} is not a global frame")
        speed = p[0]
        if not (math.isnan(speed) or speed == -1 or (math.isfinite(speed) and 0 < speed <= MAX_SPEED_M_S)):
            raise Refused(f"DO_REPOSITION: speed {speed!r} m/s is not -1 or in (0, {MAX_SPEED_M_S:g}]")
        if c.frame is None:
            lat, lon = p[4], p[5]
        else:
            lat = math.nan if p[4] == INT32_MAX else p[4] * 1e-7
            lon = math.nan if p[5] == INT32_MAX else p[5] * 1e-7
        v = self.vehicle
        if not v.in_air():
            return v.goto(None)
        here = v.flight.last_ref.pos_m
        for name, value, bound in (("latitude", lat, 90.0), ("longitude", lon, 180.0)):
            if not (math.isnan(value) or (math.isfinite(value) and -bound <= value <= bound)):
                raise Refused(f"DO_REPOSITION: {name} {value!r} is outside [-{bound:g}, {bound:g}]")
        east, north = v.home.to_local(lat if math.isfinite(lat) else 0.0, lon if math.isfinite(lon) else 0.0)
        east = here[0] if math.isnan(lon) else east
        north = here[1] if math.isnan(lat) else north
        if math.hypot(east, north) > MAX_GOTO_M:
            raise Refused(f"DO_REPOSITION: the point is {math.hypot(east, north):.0f} m from home, over {MAX_GOTO_M:g} m")
        z = p[6]
        if math.isnan(z):
            up = here[2]
        elif not math.isfinite(z):
            raise Refused(f"DO_REPOSITION: altitude {z!r} is not finite")
        else:
            up = z if c.frame in RELATIVE_FRAMES else z - v.home.alt_m
            if not HEIGHT_RANGE_M[0] <= up <= HEIGHT_RANGE_M[1]:
                raise Refused(f"DO_REPOSITION: altitude {z:g} m is {up:g} m above home, outside {HEIGHT_RANGE_M} m")
        if math.isfinite(speed) and speed > 0:
            v.change_speed(float(speed))
        return v.goto((east, north, up))

    def _change_speed(self, c, now):
        """DO_CHANGE_SPEED: param1 speed type (0 airspeed, 1 ground speed: both the path speed
        of a multicopter), param2 the speed (m/s, −1: back to MIS_CRUISE_SPD)."""
        kind, speed = c.params[0], c.params[1]
        if whole(kind, 0, 1) is None:
            raise Refused(f"DO_CHANGE_SPEED: speed type {kind!r}: only 0 (air) and 1 (ground) speed are flown")
        if speed == -1:
            return self.vehicle.change_speed(None)
        if not (math.isfinite(speed) and 0 < speed <= MAX_SPEED_M_S):
            raise Refused(f"DO_CHANGE_SPEED: speed {speed!r} m/s is outside (0, {MAX_SPEED_M_S:g}]")
        return self.vehicle.change_speed(float(speed))

    def _orbit(self, c, now):
        self.text("DO_ORBIT is not supported: orbits are not flown here (use a mission or offboard)",
                  mav.MAV_SEVERITY_WARNING)
        return UNSUPPORTED

    def _set_mode(self, c, now):
        base, main, sub = self._whole(c, 0, 0, 255), self._whole(c, 1, 0, 255), self._whole(c, 2, 0, 255)
        if not base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            raise Refused("DO_SET_MODE: base mode without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (1)")
        return ACCEPTED if self._switch(main, sub, now) else DENIED

    def _standard_mode(self, c, now):
        sub = modes.STANDARD_MODES.get(self._whole(c, 0, 0, 255))
        if sub is None:
            self.text(f"standard mode {c.params[0]:g} is not flown here", mav.MAV_SEVERITY_WARNING)
            return UNSUPPORTED
        return ACCEPTED if self.vehicle.set_mode(sub) else DENIED

    def _set_current(self, c, now):
        ok = self.missions.set_current(self._whole(c, 0, 0, 65535))
        if ok:
            self.tele.send_now(mav.MAVLINK_MSG_ID_MISSION_CURRENT)
        return ACCEPTED if ok else DENIED

    def _interval(self, c, now):
        return ACCEPTED if self.tele.set_interval(self._whole(c, 0, 0, 2 ** 24 - 1), c.params[1]) else DENIED

    def _request(self, msg_id: int):
        """The message follows its COMMAND_ACK, as the REQUEST_MESSAGE spec asks."""
        if not self.tele.can_send(msg_id):
            return DENIED
        return ACCEPTED, lambda: self.tele.send_now(msg_id)

    def _reboot(self, c, now):
        """param1 = 1: reset the simulated vehicle to its initial state (see README)."""
        if whole(c.params[0], 0, 3) != 1:
            return UNSUPPORTED
        return self.vehicle.request_reset(now, c.src)
