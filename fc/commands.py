"""The command table: each MAV_CMD the FC serves, by COMMAND_LONG or COMMAND_INT, and its
handler, which reads the command's parameters and asks the vehicle state machine, the
mission server or telemetry. Every command gets one COMMAND_ACK (UNSUPPORTED if not in the
table); SET_MODE, a message without an acknowledgement, is served here too.

No sockets: built with the ``ack(command, result, src)`` callable and the parts it drives,
tested directly (tests/fc/test_commands.py).
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from fc.mission_server import MissionServer
from fc.state_machine import VehicleStateMachine
from fc.telemetry import Telemetry
from quadlib import modes

FORCE_ARM_MAGIC = 21196          # COMPONENT_ARM_DISARM param2: arm without pre-arm checks, disarm in the air
DEFAULT_TAKEOFF_M = 2.0          # NAV_TAKEOFF without a usable altitude
ACCEPTED, DENIED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED
TEMPORARILY_REJECTED, UNSUPPORTED = mav.MAV_RESULT_TEMPORARILY_REJECTED, mav.MAV_RESULT_UNSUPPORTED


class CommandTable:
    """A handler takes (params, src, now): ``params`` the seven parameters (COMMAND_INT's
    x, y, z as the last three), ``src`` the message (its sender is acknowledged), ``now`` the
    wall time in s. It returns a MAV_RESULT, None when the acknowledgement comes later (the
    reset's), or (result, what to do once acknowledged)."""

    def __init__(self, vehicle: VehicleStateMachine, missions: MissionServer, telemetry: Telemetry, ack):
        self.vehicle, self.missions, self.tele, self.ack = vehicle, missions, telemetry, ack
        self.handlers = {
            mav.MAV_CMD_COMPONENT_ARM_DISARM: self._arm,
            mav.MAV_CMD_MISSION_START: self._mission_start,
            mav.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mav.MAV_CMD_NAV_LAND: self._land,
            mav.MAV_CMD_DO_SET_MODE: self._set_mode,
            mav.MAV_CMD_DO_SET_STANDARD_MODE: self._standard_mode,
            mav.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_current,
            mav.MAV_CMD_SET_MESSAGE_INTERVAL: self._interval,
            mav.MAV_CMD_REQUEST_MESSAGE: lambda p, src, now: self._request(int(p[0])),
            mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                lambda p, src, now: self._request(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
            mav.MAV_CMD_GET_HOME_POSITION: lambda p, src, now: self._request(mav.MAVLINK_MSG_ID_HOME_POSITION),
            mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._reboot,
        }

    def handle(self, command: int, params: tuple, src, now: float) -> None:
        handler = self.handlers.get(command)
        if handler is None:
            self.ack(command, UNSUPPORTED, src)
            return
        result = handler(params, src, now)
        after = None
        if isinstance(result, tuple):
            result, after = result
        if result is not None:
            self.ack(command, result, src)
        if after is not None:
            after()

    def set_mode_message(self, base_mode: int, custom_mode: int) -> None:
        """SET_MODE: PX4's custom mode, AUTO sub modes only."""
        if base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and modes.main_of(custom_mode) == modes.MAIN_AUTO:
            self.vehicle.set_mode(modes.sub_of(custom_mode))

    # -- handlers ------------------------------------------------------------------
    def _arm(self, p, src, now):
        force = p[1] == FORCE_ARM_MAGIC
        if p[0] == 1:
            return self.vehicle.arm(now, force)
        if p[0] == 0:
            return self.vehicle.disarm(force)
        return DENIED

    def _mission_start(self, p, src, now):
        return self.vehicle.start_mission(int(p[0]) if math.isfinite(p[0]) else 0)

    def _takeoff(self, p, src, now):
        alt = p[6] if math.isfinite(p[6]) and p[6] > 0 else DEFAULT_TAKEOFF_M
        return self.vehicle.takeoff(alt)

    def _land(self, p, src, now):
        return ACCEPTED if self.vehicle.set_mode(modes.SUB_LAND) else TEMPORARILY_REJECTED

    def _set_mode(self, p, src, now):
        base, main, sub = int(p[0]), int(p[1]), int(p[2])
        if base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and main == modes.MAIN_AUTO and sub in modes.SUB_NAMES:
            return ACCEPTED if self.vehicle.set_mode(sub) else DENIED
        return DENIED

    def _standard_mode(self, p, src, now):
        sub = modes.STANDARD_MODES.get(int(p[0]))
        if sub is None:
            return UNSUPPORTED
        return ACCEPTED if self.vehicle.set_mode(sub) else DENIED

    def _set_current(self, p, src, now):
        ok = self.missions.set_current(int(p[0]))
        if ok:
            self.tele.send_now(mav.MAVLINK_MSG_ID_MISSION_CURRENT)
        return ACCEPTED if ok else DENIED

    def _interval(self, p, src, now):
        return ACCEPTED if self.tele.set_interval(int(p[0]), p[1]) else DENIED

    def _request(self, msg_id: int):
        """The message follows its COMMAND_ACK, as the REQUEST_MESSAGE spec asks."""
        if not self.tele.can_send(msg_id):
            return DENIED
        return ACCEPTED, lambda: self.tele.send_now(msg_id)

    def _reboot(self, p, src, now):
        """param1 = 1: reset the simulated vehicle to its initial state (see README)."""
        if int(p[0]) != 1:
            return UNSUPPORTED
        return self.vehicle.request_reset(now, src)
