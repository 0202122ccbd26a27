"""The command table: each MAV_CMD the FC serves, by COMMAND_LONG or COMMAND_INT, and its
handler, which reads the command's parameters and asks the vehicle state machine, the
mission server or telemetry. Every command gets one COMMAND_ACK (UNSUPPORTED if not in the
table); SET_MODE, a message without an acknowledgement, is served here too.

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
from quadlib import modes

class Refused(ValueError):
    """A command field that is not what the command needs; the sentence says which."""


FORCE_ARM_MAGIC = 21196          # COMPONENT_ARM_DISARM param2: arm without pre-arm checks, disarm in the air
DEFAULT_TAKEOFF_M = 2.0          # NAV_TAKEOFF without a usable altitude
ACCEPTED, DENIED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED
TEMPORARILY_REJECTED, UNSUPPORTED = mav.MAV_RESULT_TEMPORARILY_REJECTED, mav.MAV_RESULT_UNSUPPORTED
AMSL_FRAMES = {mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT}   # COMMAND_INT frames whose z is above mean sea level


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
            self.set_mode_message(msg.base_mode, msg.custom_mode)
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

    def set_mode_message(self, base_mode: int, custom_mode: int) -> None:  # integers on the wire
        """SET_MODE: PX4's custom mode, AUTO sub modes only."""
        if base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and modes.main_of(custom_mode) == modes.MAIN_AUTO:
            self.vehicle.set_mode(modes.sub_of(custom_mode))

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
        return self.vehicle.takeoff(height if math.isfinite(height) and height > 0 else DEFAULT_TAKEOFF_M)

    def _land(self, c, now):
        return ACCEPTED if self.vehicle.set_mode(modes.SUB_LAND) else TEMPORARILY_REJECTED

    def _set_mode(self, c, now):
        base, main, sub = self._whole(c, 0, 0, 255), self._whole(c, 1, 0, 255), self._whole(c, 2, 0, 255)
        if base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and main == modes.MAIN_AUTO and sub in modes.SUB_NAMES:
            return ACCEPTED if self.vehicle.set_mode(sub) else DENIED
        return DENIED

    def _standard_mode(self, c, now):
        sub = modes.STANDARD_MODES.get(self._whole(c, 0, 0, 255))
        if sub is None:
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
