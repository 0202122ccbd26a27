"""GIVEN the FC's command table with no sockets WHEN any parameter of any command it serves
is hostile — NaN, ±inf, huge, negative, fractional where an integer is meant — THEN the
command is answered with exactly one COMMAND_ACK (DENIED or UNSUPPORTED where the field
is unusable, with a STATUSTEXT saying why) and nothing raises: one datagram must never end
the process (issue: DO_SET_MODE with param1 = NaN used to). And the heartbeat cannot be
switched off or slowed below 1 Hz by SET_MESSAGE_INTERVAL."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from fc.commands import whole
from tests.fc.fc_parts import HOP, Parts

HOSTILE = (math.nan, math.inf, -math.inf, 3.4e38, -1.0, 0.5, -0.0)
SERVED = (mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_MISSION_START, mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_LAND,
          mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_DO_SET_STANDARD_MODE, mav.MAV_CMD_DO_SET_MISSION_CURRENT,
          mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_CMD_REQUEST_MESSAGE, mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
          mav.MAV_CMD_GET_HOME_POSITION, mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)
# the fields these commands read as integers: a non-integer there is refused, not guessed
INTEGER_FIELDS = {mav.MAV_CMD_DO_SET_MODE: (0, 1, 2), mav.MAV_CMD_DO_SET_STANDARD_MODE: (0,),
                  mav.MAV_CMD_DO_SET_MISSION_CURRENT: (0,), mav.MAV_CMD_SET_MESSAGE_INTERVAL: (0,),
                  mav.MAV_CMD_REQUEST_MESSAGE: (0,)}


@pytest.mark.parametrize("cmd", SERVED)
def test_every_hostile_value_in_every_field_gets_one_ack_and_raises_nothing(cmd):
    for field in range(7):
        for bad in HOSTILE:
            p = Parts(HOP)
            p.ready()
            params = [0.0] * 7
            params[field] = bad
            result = p.command(cmd, *params)      # asserts exactly one COMMAND_ACK for it
            if field in INTEGER_FIELDS.get(cmd, ()) and whole(bad, 0, 2 ** 24) is None:
                assert result == mav.MAV_RESULT_DENIED, (cmd, field, bad)
                assert any("not an integer" in t for t, _ in p.texts), p.texts
            assert not p.vehicle.armed or cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM


@pytest.mark.parametrize("value, integer", [(3.0, 3), (0.0, 0), (-0.0, 0), (2.5, None), (math.nan, None),
                                            (math.inf, None), (-1.0, None), (2.0 ** 40, None)])
def test_whole_accepts_only_integers_in_range(value, integer):
    assert whole(value, 0, 2 ** 24) == integer


@pytest.mark.parametrize("interval_us", [-1, 2e6, 1e9])
def test_the_heartbeat_cannot_be_switched_off_or_slowed_below_1_hz(interval_us):
    p = Parts(HOP)
    p.ready()
    hb = mav.MAVLINK_MSG_ID_HEARTBEAT
    before = p.tele.interval[hb]
    assert p.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, hb, interval_us) == mav.MAV_RESULT_DENIED
    assert p.tele.interval[hb] == before == 1.0


def test_other_messages_can_be_switched_off_and_rates_above_1_khz_are_refused():
    p = Parts(HOP)
    p.ready()
    att = mav.MAVLINK_MSG_ID_ATTITUDE
    assert p.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, att, -1) == mav.MAV_RESULT_ACCEPTED
    assert att not in p.tele.interval
    assert p.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, att, 10) == mav.MAV_RESULT_DENIED
    assert p.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, att, 1000) == mav.MAV_RESULT_ACCEPTED
    assert p.tele.interval[att] == pytest.approx(1e-3)
