"""PX4's flight-mode numbers as MAVLink carries them (MAV_AUTOPILOT_PX4), the one place
they are written: the flight controller sets and reports them, the ground station reads them.

HEARTBEAT.custom_mode, SET_MODE.custom_mode = main << 16 | sub << 24 (PX4's
``px4_custom_mode``); MAV_CMD_DO_SET_MODE carries base mode, main and sub as param1..3.
AUTO's sub modes and OFFBOARD (main 6, sub 0) are flown here.
MAV_CMD_DO_SET_STANDARD_MODE (param1, a MAV_STANDARD_MODE) maps onto them as PX4 maps it.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as _mav

MAIN_AUTO, MAIN_OFFBOARD = 4, 6                        # PX4_CUSTOM_MAIN_MODE_AUTO, _OFFBOARD
SUB_TAKEOFF, SUB_LOITER, SUB_MISSION, SUB_RTL, SUB_LAND = 2, 3, 4, 5, 6   # PX4_CUSTOM_SUB_MODE_AUTO_*
SUB_NAMES = {SUB_TAKEOFF: "TAKEOFF", SUB_LOITER: "HOLD", SUB_MISSION: "MISSION", SUB_RTL: "RTL", SUB_LAND: "LAND"}

# MAV_STANDARD_MODE → the AUTO sub mode it is
STANDARD_MODES = {_mav.MAV_STANDARD_MODE_POSITION_HOLD: SUB_LOITER, _mav.MAV_STANDARD_MODE_MISSION: SUB_MISSION,
                  _mav.MAV_STANDARD_MODE_LAND: SUB_LAND, _mav.MAV_STANDARD_MODE_TAKEOFF: SUB_TAKEOFF,
                  _mav.MAV_STANDARD_MODE_SAFE_RECOVERY: SUB_RTL}   # PX4: SAFE_RECOVERY is RTL


def custom_mode(main: int, sub: int) -> int:
    """PX4's custom_mode word for main mode ``main``, sub mode ``sub``."""
    return (main & 0xFF) << 16 | (sub & 0xFF) << 24


def main_of(custom: int) -> int:
    return (custom >> 16) & 0xFF


def sub_of(custom: int) -> int:
    return (custom >> 24) & 0xFF


def auto(sub: int) -> int:
    """custom_mode of AUTO.``sub``."""
    return custom_mode(MAIN_AUTO, sub)


AUTO_MISSION = auto(SUB_MISSION)
OFFBOARD = custom_mode(MAIN_OFFBOARD, 0)


def name(custom: int) -> str:
    """'AUTO.MISSION', 'OFFBOARD', or the numbers of a mode not flown here ('main 1, sub 0')."""
    if main_of(custom) == MAIN_OFFBOARD:
        return "OFFBOARD"
    if main_of(custom) == MAIN_AUTO and sub_of(custom) in SUB_NAMES:
        return f"AUTO.{SUB_NAMES[sub_of(custom)]}"
    return f"main {main_of(custom)}, sub {sub_of(custom)}"
