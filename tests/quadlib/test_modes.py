"""GIVEN quadlib.modes, the one place PX4's mode numbers are written WHEN the FC reports a mode
or a ground station reads one THEN the words are the README's: custom_mode = main << 16 |
sub << 24, main 4 AUTO with sub 2 TAKEOFF, 3 LOITER (hold), 4 MISSION, 5 RTL, 6 LAND, main 6
OFFBOARD, and the standard modes map onto them."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from quadlib import modes


def test_custom_mode_is_main_shifted_16_and_sub_shifted_24():
    for sub in (2, 3, 4, 6):
        word = modes.auto(sub)
        assert word == 4 * 2**16 + sub * 2**24
        assert (modes.main_of(word), modes.sub_of(word)) == (4, sub)
    assert modes.AUTO_MISSION == 0x04040000


def test_the_sub_modes_are_the_readmes():
    assert (modes.MAIN_AUTO, modes.SUB_TAKEOFF, modes.SUB_LOITER, modes.SUB_MISSION, modes.SUB_RTL,
            modes.SUB_LAND) == (4, 2, 3, 4, 5, 6)
    assert modes.SUB_NAMES == {2: "TAKEOFF", 3: "HOLD", 4: "MISSION", 5: "RTL", 6: "LAND"}
    assert modes.OFFBOARD == 6 << 16 and modes.MAIN_OFFBOARD == 6


def test_names_read_back_from_a_heartbeat_word():
    assert modes.name(modes.AUTO_MISSION) == "AUTO.MISSION"
    assert modes.name(modes.auto(modes.SUB_LOITER)) == "AUTO.HOLD"
    assert modes.name(modes.custom_mode(4, 5)) == "AUTO.RTL"
    assert modes.name(modes.custom_mode(6, 0)) == "OFFBOARD"
    assert modes.name(modes.custom_mode(4, 7)) == "main 4, sub 7"         # AUTO.FOLLOW_TARGET: not flown here
    assert modes.name(0) == "main 0, sub 0"


def test_standard_modes_map_onto_the_auto_sub_modes():
    assert modes.STANDARD_MODES == {mav.MAV_STANDARD_MODE_POSITION_HOLD: 3, mav.MAV_STANDARD_MODE_MISSION: 4,
                                    mav.MAV_STANDARD_MODE_LAND: 6, mav.MAV_STANDARD_MODE_TAKEOFF: 2,
                                    mav.MAV_STANDARD_MODE_SAFE_RECOVERY: 5}
