"""GIVEN the FC's command table (fc.commands) over its vehicle state machine, mission server
and telemetry, with no sockets WHEN a ground station's COMMAND_LONG, COMMAND_INT or SET_MODE
arrives THEN every command gets exactly one COMMAND_ACK addressed to its sender, unknown
ones UNSUPPORTED, and each listed command does what the README says: arm (force 21196),
NAV_TAKEOFF, NAV_LAND, MISSION_START, DO_SET_MODE / SET_MODE / DO_SET_STANDARD_MODE in PX4's
numbers, DO_SET_MISSION_CURRENT, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE (the message after its
ACK), PREFLIGHT_REBOOT_SHUTDOWN (param1 = 1, disarmed only)."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from quadlib.modes import SUB_LAND, SUB_LOITER, SUB_MISSION, SUB_TAKEOFF
from tests.fc.fc_parts import GCS, HOME, HOP, START_ENU, Parts, command, sample, wire

ACCEPTED, DENIED, UNSUPPORTED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED, mav.MAV_RESULT_UNSUPPORTED
TEMPORARILY_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM
CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
FORCE = 21196


def px4(sub: int) -> int:
    """PX4's custom_mode of AUTO.sub, written out as the README gives it."""
    return 4 << 16 | sub << 24


@pytest.fixture
def p():
    parts = Parts(HOP)
    parts.ready()
    return parts


def acks(sent):
    return [m for m in sent if m.get_type() == "COMMAND_ACK"]


# (command, params) the README lists, in a safe state (disarmed on the ground, mission loaded)
LISTED = [
    (ARM, (0,)), (mav.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan, 0, 0, 1.0)), (mav.MAV_CMD_NAV_LAND, ()),
    (mav.MAV_CMD_MISSION_START, ()), (mav.MAV_CMD_DO_SET_MODE, (CUSTOM, 4, SUB_LOITER)),
    (mav.MAV_CMD_DO_SET_STANDARD_MODE, (mav.MAV_STANDARD_MODE_POSITION_HOLD,)),
    (mav.MAV_CMD_DO_SET_MISSION_CURRENT, (0,)), (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (mav.MAVLINK_MSG_ID_ATTITUDE, 0)),
    (mav.MAV_CMD_REQUEST_MESSAGE, (mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION,)),
]
NOT_SERVED = [mav.MAV_CMD_DO_SET_SERVO, mav.MAV_CMD_DO_SET_HOME, 64999]


@pytest.mark.parametrize("cmd,params", LISTED, ids=[str(c) for c, _ in LISTED])
@pytest.mark.parametrize("transport", ["COMMAND_LONG", "COMMAND_INT"])
def test_every_listed_command_gets_one_command_ack_to_its_sender(p, cmd, params, transport):
    q = list(params) + [0.0] * (7 - len(params))
    if transport == "COMMAND_LONG":
        msg = command(cmd, *q)
    else:
        msg = wire(mav.MAVLink(None).command_int_encode(1, 1, mav.MAV_FRAME_GLOBAL, cmd, 0, 0, *q[:4],
                                                         int(q[4]), int(q[5]), q[6]))
    ack, = acks(p.send(msg))
    assert ack.command == cmd and ack.result != UNSUPPORTED
    assert (ack.target_system, ack.target_component) == GCS


@pytest.mark.parametrize("cmd", NOT_SERVED)
def test_a_command_not_served_is_acknowledged_unsupported(p, cmd):
    assert p.command(cmd) == UNSUPPORTED
    assert p.texts_with(f"command {cmd} (") and p.texts_with("is not supported here")


def test_arm_in_mission_mode_checks_the_mission_and_21196_forces_it():
    p = Parts([])                                        # no mission
    p.ready()
    assert p.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, 4, SUB_MISSION) == ACCEPTED
    assert p.command(ARM, 1) == DENIED and not p.vehicle.armed
    assert p.texts_with("arming refused: no mission")
    assert p.command(ARM, 1, FORCE) == ACCEPTED and p.vehicle.armed
    assert p.heartbeat().base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert p.command(ARM, 0) == ACCEPTED and not p.vehicle.armed


def test_arm_with_a_param1_other_than_0_or_1_is_denied(p):
    assert p.command(ARM, 2) == DENIED and not p.vehicle.armed


def takeoff_long(p, height_m):
    """NAV_TAKEOFF by COMMAND_LONG: param7 AMSL, as PX4 reads it and QGroundControl sends it."""
    return p.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, HOME.alt_m + height_m)


def test_disarm_in_the_air_is_denied_and_21196_forces_it(p):
    assert p.command(ARM, 1, FORCE) == ACCEPTED
    assert takeoff_long(p, 1.0) == ACCEPTED
    p.follow(100)
    assert p.command(ARM, 0) == DENIED and p.vehicle.armed
    assert p.command(ARM, 0, FORCE) == ACCEPTED and not p.vehicle.armed


def climbs_to(p, height_m):
    p.follow(int((height_m / 0.5 + 1.0) / 0.004))      # at MIS_TAKEOFF_SPD's 0.5 m/s, and a second more
    ref = p.vehicle.flight.last_ref
    return ref.pos_m == (START_ENU[0], START_ENU[1], height_m) and ref.vel_m_s == (0.0, 0.0, 0.0)


def test_nav_takeoff_is_rejected_disarmed(p):
    assert takeoff_long(p, 1.5) == TEMPORARILY_REJECTED and p.vehicle.flight is None


def test_nav_takeoff_by_command_long_climbs_to_param7_above_mean_sea_level(p):
    assert p.command(ARM, 1, FORCE) == ACCEPTED
    assert takeoff_long(p, 1.5) == ACCEPTED
    assert p.heartbeat().custom_mode == px4(SUB_TAKEOFF)
    assert climbs_to(p, 1.5)


@pytest.mark.parametrize("frame,amsl", [(mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, False), (mav.MAV_FRAME_GLOBAL, True),
                                        (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, False),
                                        (mav.MAV_FRAME_GLOBAL_INT, True)])
def test_nav_takeoff_by_command_int_climbs_to_z_in_its_frame(p, frame, amsl):
    assert p.command(ARM, 1, FORCE) == ACCEPTED
    z = HOME.alt_m + 1.5 if amsl else 1.5
    no = 2**31 - 1                                        # x, y not set
    msg = wire(mav.MAVLink(None).command_int_encode(1, 1, frame, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0,
                                                     math.nan, no, no, z))
    ack, = acks(p.send(msg))
    assert ack.result == ACCEPTED
    assert climbs_to(p, 1.5)


def test_nav_land_in_flight_lands(p):
    assert p.command(ARM, 1, FORCE) == ACCEPTED
    assert takeoff_long(p, 1.0) == ACCEPTED
    p.follow(800)
    assert p.command(mav.MAV_CMD_NAV_LAND) == ACCEPTED
    assert p.heartbeat().custom_mode == px4(SUB_LAND)
    p.follow_until(lambda: p.vehicle.flight is None)
    assert not p.vehicle.armed


def test_mission_start_is_rejected_disarmed_and_starts_the_mission_armed(p):
    assert p.command(mav.MAV_CMD_MISSION_START) in (TEMPORARILY_REJECTED, DENIED)
    assert p.vehicle.flight is None
    assert p.command(ARM, 1) == ACCEPTED and p.vehicle.flight is None     # in HOLD: waits
    assert p.command(mav.MAV_CMD_MISSION_START, 0, 0) == ACCEPTED
    assert p.vehicle.flight.in_mission and p.heartbeat().custom_mode == px4(SUB_MISSION)


@pytest.mark.parametrize("sub", [SUB_TAKEOFF, SUB_MISSION, SUB_LAND, SUB_LOITER])
def test_do_set_mode_takes_the_px4_auto_sub_modes(p, sub):
    assert p.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, 4, sub) == ACCEPTED
    assert p.heartbeat().custom_mode == px4(sub)
    assert p.heartbeat().base_mode & CUSTOM


@pytest.mark.parametrize("base,main,sub", [(CUSTOM, 4, 5), (CUSTOM, 4, 1), (CUSTOM, 3, SUB_MISSION),
                                           (0, 4, SUB_MISSION)], ids=["AUTO.RTL", "AUTO.READY", "POSCTL", "no flag"])
def test_do_set_mode_refuses_a_mode_not_flown_here_and_keeps_the_mode(p, base, main, sub):
    assert p.command(mav.MAV_CMD_DO_SET_MODE, base, main, sub) != ACCEPTED
    assert p.heartbeat().custom_mode == px4(SUB_LOITER)


@pytest.mark.parametrize("sub", [SUB_TAKEOFF, SUB_MISSION, SUB_LAND, SUB_LOITER])
def test_set_mode_message_takes_the_px4_custom_mode(p, sub):
    p.send(wire(mav.MAVLink(None).set_mode_encode(1, CUSTOM, px4(sub))))
    assert p.heartbeat().custom_mode == px4(sub)


def test_set_mode_message_for_a_mode_not_flown_here_changes_nothing(p):
    p.send(wire(mav.MAVLink(None).set_mode_encode(1, CUSTOM, px4(5))))
    p.send(wire(mav.MAVLink(None).set_mode_encode(1, CUSTOM, 3 << 16)))
    assert p.heartbeat().custom_mode == px4(SUB_LOITER)


STANDARD = [(mav.MAV_STANDARD_MODE_TAKEOFF, SUB_TAKEOFF), (mav.MAV_STANDARD_MODE_MISSION, SUB_MISSION),
            (mav.MAV_STANDARD_MODE_LAND, SUB_LAND), (mav.MAV_STANDARD_MODE_POSITION_HOLD, SUB_LOITER)]


@pytest.mark.parametrize("standard,sub", STANDARD)
def test_do_set_standard_mode_maps_to_the_px4_mode(p, standard, sub):
    assert p.command(mav.MAV_CMD_DO_SET_STANDARD_MODE, standard) == ACCEPTED
    assert p.heartbeat().custom_mode == px4(sub)


def test_do_set_standard_mode_refuses_a_standard_mode_not_flown_here(p):
    assert p.command(mav.MAV_CMD_DO_SET_STANDARD_MODE, mav.MAV_STANDARD_MODE_ORBIT) != ACCEPTED
    assert p.heartbeat().custom_mode == px4(SUB_LOITER)


def test_mission_mode_while_armed_starts_the_mission(p):
    assert p.command(ARM, 1) == ACCEPTED
    assert p.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, 4, SUB_MISSION) == ACCEPTED
    assert p.vehicle.flight is not None and p.vehicle.flight.in_mission


def test_do_set_mission_current_sets_and_publishes_the_current_item(p):
    sent = p.send(command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 2))
    assert acks(sent)[0].result == ACCEPTED
    current, = [m for m in sent if m.get_type() == "MISSION_CURRENT"]
    assert (current.seq, current.total) == (2, 3)
    assert p.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 3) == DENIED   # HOP has items 0..2
    assert p.missions.current == 2


def test_set_message_interval_sets_off_and_restores_a_rate(p):
    attitude = mav.MAVLINK_MSG_ID_ATTITUDE
    assert p.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, attitude, 50_000) == ACCEPTED
    assert p.tele.interval[attitude] == pytest.approx(0.05)
    assert p.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, attitude, -1) == ACCEPTED
    assert attitude not in p.tele.due
    assert p.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, attitude, 0) == ACCEPTED   # its default, 10 Hz
    assert p.tele.interval[attitude] == pytest.approx(0.1)


def test_set_message_interval_of_a_message_not_sent_is_denied(p):
    assert p.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_HIL_STATE, 50_000) == DENIED


@pytest.mark.parametrize("msg_id,kind", [(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, "AUTOPILOT_VERSION"),
                                         (mav.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
                                         (mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, "EXTENDED_SYS_STATE")])
def test_request_message_sends_the_message_after_its_ack(p, msg_id, kind):
    sent = p.send(command(mav.MAV_CMD_REQUEST_MESSAGE, msg_id))
    assert [m.get_type() for m in sent] == ["COMMAND_ACK", kind]
    assert sent[0].result == ACCEPTED


def test_request_message_of_a_message_not_sent_is_denied(p):
    sent = p.send(command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HIL_STATE))
    assert [m.get_type() for m in sent] == ["COMMAND_ACK"] and sent[0].result == DENIED


def test_preflight_reboot_param1_1_resets_when_disarmed_and_is_acknowledged_when_done(p):
    assert acks(p.send(command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1))) == []   # not yet
    assert p.resets == 1
    p.vehicle.on_sim_reset_ack(ACCEPTED)
    p.feed(sample(0), dt_s=0.01)
    ack, = acks(p.sent)
    assert (ack.command, ack.result) == (mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, ACCEPTED)
    assert (ack.target_system, ack.target_component) == GCS


def test_preflight_reboot_is_refused_armed_and_unsupported_without_param1_1(p):
    assert p.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0) == UNSUPPORTED
    assert p.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 2) == UNSUPPORTED
    assert p.command(ARM, 1) == ACCEPTED
    assert p.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == TEMPORARILY_REJECTED
    assert p.resets == 0
