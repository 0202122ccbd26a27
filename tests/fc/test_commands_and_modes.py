"""GIVEN a real sitl + fc pair (simulator paced at 10x real time, so a hover a test waits on
piles up little simulated time, log or FS_TIME_MAX) WHEN a raw-pymavlink ground station (tests.rawgcs, not the project's own
client) sends the README's commands and mode changes THEN each is acknowledged and does
what PX4 does: takeoff climbs to the commanded altitude, land descends and disarms on
touchdown, modes show in the HEARTBEAT's PX4 custom_mode, arming in MISSION mode needs a
mission unless forced (in HOLD it needs none), RTL on the ground and DO_ORBIT are refused,
disarm is refused in the air, arming in MISSION mode starts the mission (else
MISSION_START does), reset works only disarmed, and every COMMAND_LONG / COMMAND_INT
gets a COMMAND_ACK.

Each test starts and ends disarmed on the ground after a reset (the ``gcs`` fixture)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadlib import flightlog
from quadlib.flightlog import COL
from tests.pairs import raw_pair, settled
from tests.rawgcs import (FORCE, INT32_MAX, SUB_LAND, SUB_LOITER, SUB_MISSION, SUB_TAKEOFF, Item, f32,
                          item_wire, px4_mode)

ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM
ACCEPTED, DENIED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED
ENU, NAV_TAKEOFF, NAV_WAYPOINT, NAV_LAND = mav.MAV_FRAME_LOCAL_ENU, 22, 16, 21
# up to 1 m, 1 m East, land: MISSION_ITEM_INT local x, y are metres × 1e4 (MAVLink spec)
HOP = [Item(NAV_TAKEOFF, ENU, z=1.0), Item(NAV_WAYPOINT, ENU, x=40000, y=0, z=1.0),
       Item(NAV_LAND, ENU, x=40000, y=0, z=0.0)]
START_NED = (0.0, 3.0, 0.0)        # tests.pairs starts the simulator at --start-ned 0,3,0


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    with raw_pair(tmp_path_factory.mktemp("logs"), sim_args=("--speedup", "10")) as g:
        yield g


@pytest.fixture
def gcs(link):
    with settled(link) as g:
        yield g


def mode_is(gcs, sub, timeout_s=5.0):
    """A HEARTBEAT showing PX4 custom_mode AUTO.``sub``: the one asked for at once, or a later one."""
    def ok(m):
        return m.custom_mode == px4_mode(sub) and m.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    hb = gcs.heartbeat_now()
    if ok(hb):
        return hb
    return gcs.expect("HEARTBEAT", lambda m: m.get_srcComponent() == 1 and ok(m), timeout_s, f"in AUTO sub mode {sub}")


def heartbeat_now(gcs):
    return gcs.heartbeat_now()


def upload_ok(gcs, items):
    result, _ = gcs.upload(items)
    assert result == mav.MAV_MISSION_ACCEPTED


def hold_target(gcs, down_m, timeout_s=60.0):
    """Wait until the position target stops at ``down_m`` (NED z) with zero velocity; fail as
    soon as it goes 1 mm past it (a minimum-jerk climb never overshoots)."""
    m = gcs.expect("POSITION_TARGET_LOCAL_NED", lambda m: m.z < down_m - 1e-3 or (m.vz == 0 and m.z == f32(down_m)),
                   timeout_s, "holding the takeoff altitude")
    assert m.z == f32(down_m), f"the target climbed past {-down_m} m (target z {m.z} m NED, still climbing)"
    return m


def test_force_arm_21196_arms_without_a_mission_and_disarm_on_the_ground_is_accepted(gcs):
    gcs.send("mission_clear_all", *gcs.target, mav.MAV_MISSION_TYPE_MISSION)
    assert gcs.expect("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    # pre-arm in MISSION mode: no mission (PX4 checks a mission when it starts; in HOLD it arms)
    assert gcs.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, SUB_MISSION) == ACCEPTED
    assert gcs.command_long(ARM, 1) == DENIED
    assert not heartbeat_now(gcs).base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert gcs.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, SUB_LOITER) == ACCEPTED
    assert gcs.command_long(ARM, 1, FORCE) == ACCEPTED
    assert heartbeat_now(gcs).base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    ext = gcs.request(mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, "EXTENDED_SYS_STATE")
    assert ext.landed_state == mav.MAV_LANDED_STATE_ON_GROUND
    assert gcs.command_long(ARM, 0) == ACCEPTED                   # on the ground: accepted
    assert not heartbeat_now(gcs).base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


# PX4 reads COMMAND_LONG NAV_TAKEOFF param7 as an AMSL altitude (navigator_main.cpp:
# rep->current.alt = cmd.param7), and QGroundControl sends home AMSL + the height asked
# for (PX4FirmwarePlugin::guidedModeTakeoff); COMMAND_INT says its frame.
TAKEOFFS = {
    "command_long_param7_amsl": ("long", None, True),
    "command_int_global_relative_alt": ("int", mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, False),
    "command_int_global_amsl": ("int", mav.MAV_FRAME_GLOBAL, True),
}


@pytest.mark.parametrize("how", TAKEOFFS)
def test_nav_takeoff_climbs_straight_up_to_the_commanded_altitude(gcs, how):
    kind, frame, amsl = TAKEOFFS[how]
    height = 1.5
    ground_amsl_m = gcs.expect("GLOBAL_POSITION_INT").alt / 1000   # what QGC adds to the height
    alt = ground_amsl_m + height if amsl else height
    assert gcs.command_long(ARM, 1, FORCE) == ACCEPTED
    if kind == "long":
        result = gcs.command_long(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, alt)
    else:
        result = gcs.command_int(mav.MAV_CMD_NAV_TAKEOFF, frame, 0, 0, 0, math.nan, INT32_MAX, INT32_MAX, alt)
    assert result == ACCEPTED
    mode_is(gcs, SUB_TAKEOFF)
    target = hold_target(gcs, -height)
    assert (target.x, target.y) == START_NED[:2]                       # straight up from where it stood
    pos = gcs.expect("LOCAL_POSITION_NED", lambda m: abs(m.z + height) < 0.02 and abs(m.vz) < 0.02, 30,
                     f"hovering at {height} m")
    assert math.hypot(pos.x - START_NED[0], pos.y - START_NED[1]) < 0.02
    gpi = gcs.expect("GLOBAL_POSITION_INT")
    assert abs(gpi.relative_alt - 1000 * height) < 25                 # mm, the hover within 2 cm
    assert abs(gpi.alt - 1000 * (ground_amsl_m + height)) < 25


def test_nav_land_command_descends_at_mis_land_spd_and_disarms_on_touchdown(gcs):
    assert gcs.command_long(ARM, 1, FORCE) == ACCEPTED
    assert gcs.command_int(mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, 0, 0, 0, math.nan,
                           INT32_MAX, INT32_MAX, 1.0) == ACCEPTED
    hold_target(gcs, -1.0)
    gcs.expect("LOCAL_POSITION_NED", lambda m: abs(m.z + 1.0) < 0.02, 30, "at 1 m")
    gcs.mark()
    assert gcs.command_long(mav.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, 0) == ACCEPTED
    mode_is(gcs, SUB_LAND)
    _, path = gcs.wait_flight_end()
    hb = gcs.fresh_heartbeat()
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED            # disarmed by itself
    assert gcs.expect("EXTENDED_SYS_STATE").landed_state == mav.MAV_LANDED_STATE_ON_GROUND
    data, _ = flightlog.read(path)
    x, y, z, vzd = (data[:, COL[c]] for c in ("x_m", "y_m", "z_m", "vzd_m_s"))
    assert abs(z[-1]) < 0.01 and np.max(z) > 0.97                      # from 1 m down to the ground
    assert math.hypot(x[-1] - 3.0, y[-1] - 0.0) < 0.02                 # where it hovered (ENU 3, 0)
    assert np.min(vzd) == -f32(0.4)             # MIS_LAND_SPD: its default 0.4 m/s, a float32 parameter
    pos = gcs.request(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, "LOCAL_POSITION_NED")
    assert abs(pos.z) < 0.01


def test_disarm_is_refused_in_the_air(gcs):
    assert gcs.command_long(ARM, 1, FORCE) == ACCEPTED
    assert gcs.command_int(mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, 0, 0, 0, math.nan,
                           INT32_MAX, INT32_MAX, 1.0) == ACCEPTED
    hold_target(gcs, -1.0)
    gcs.expect("EXTENDED_SYS_STATE", lambda m: m.landed_state == mav.MAV_LANDED_STATE_IN_AIR, 10, "in the air")
    assert gcs.command_long(ARM, 0) == DENIED
    assert gcs.last_ack.target_system == gcs.conn.mav.srcSystem
    assert heartbeat_now(gcs).base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    pos = gcs.request(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, "LOCAL_POSITION_NED")
    assert pos.z < -0.9                                                 # still flying at 1 m


def set_mode_message(gcs, sub):
    gcs.send("set_mode", gcs.target[0], mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, px4_mode(sub))


def set_mode_command(gcs, sub):
    return gcs.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, sub)


@pytest.mark.parametrize("via", ["SET_MODE", "MAV_CMD_DO_SET_MODE"])
def test_each_px4_auto_sub_mode_shows_in_the_heartbeat(gcs, via):
    for sub in (SUB_TAKEOFF, SUB_MISSION, SUB_LAND, SUB_LOITER):
        if via == "SET_MODE":
            set_mode_message(gcs, sub)
        else:
            assert set_mode_command(gcs, sub) == ACCEPTED
        hb = mode_is(gcs, sub)
        assert (hb.custom_mode >> 16) & 0xFF == 4 and hb.custom_mode >> 24 == sub
    # PX4's AUTO.RTL (sub 5) is not among the README's modes: the mode must not change
    if via == "SET_MODE":
        set_mode_message(gcs, 5)
    else:
        assert set_mode_command(gcs, 5) != ACCEPTED
    assert heartbeat_now(gcs).custom_mode == px4_mode(SUB_LOITER)


def test_do_set_standard_mode_maps_to_the_px4_modes(gcs):
    for standard, sub in ((mav.MAV_STANDARD_MODE_TAKEOFF, SUB_TAKEOFF), (mav.MAV_STANDARD_MODE_MISSION, SUB_MISSION),
                          (mav.MAV_STANDARD_MODE_LAND, SUB_LAND), (mav.MAV_STANDARD_MODE_POSITION_HOLD, SUB_LOITER)):
        assert gcs.command_long(mav.MAV_CMD_DO_SET_STANDARD_MODE, standard) == ACCEPTED
        mode_is(gcs, sub)
    assert gcs.command_long(mav.MAV_CMD_DO_SET_STANDARD_MODE, mav.MAV_STANDARD_MODE_ORBIT) != ACCEPTED
    assert heartbeat_now(gcs).custom_mode == px4_mode(SUB_LOITER)


def assert_hop_flown(path):
    data, meta = flightlog.read(path)
    assert meta["outcome"] == "COMPLETED"
    x, z, zd = (data[:, COL[c]] for c in ("x_m", "z_m", "zd_m"))
    assert np.max(zd) == 1.0 and abs(np.max(z) - 1.0) < 0.03            # climbed to the takeoff item's 1 m
    assert abs(x[-1] - 4.0) < 0.03 and abs(z[-1]) < 0.01                # landed at the land item (4, 0)


def test_arming_in_mission_mode_starts_the_mission(gcs):
    upload_ok(gcs, HOP)
    set_mode_message(gcs, SUB_MISSION)
    mode_is(gcs, SUB_MISSION)
    gcs.mark()
    assert gcs.command_long(ARM, 1) == ACCEPTED                       # and no MISSION_START
    outcome, path = gcs.wait_flight_end()
    assert outcome == "landed at the end of the mission"
    assert_hop_flown(path)
    assert not gcs.armed()


def test_armed_in_hold_the_vehicle_waits_until_mission_start(gcs):
    upload_ok(gcs, HOP)
    assert heartbeat_now(gcs).custom_mode == px4_mode(SUB_LOITER)
    gcs.mark()
    assert gcs.command_long(ARM, 1) == ACCEPTED
    cur = gcs.request(mav.MAVLINK_MSG_ID_MISSION_CURRENT, "MISSION_CURRENT")
    assert cur.mission_state == mav.MISSION_STATE_NOT_STARTED and cur.total == 3
    pos = gcs.request(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, "LOCAL_POSITION_NED")
    assert (pos.x, pos.y, pos.z) == START_NED                          # time stands still while waiting
    assert gcs.command_long(mav.MAV_CMD_MISSION_START, 0, 0) == ACCEPTED
    mode_is(gcs, SUB_MISSION)
    outcome, path = gcs.wait_flight_end()
    assert outcome == "landed at the end of the mission"
    assert_hop_flown(path)


def test_do_set_mission_current_sets_the_current_item(gcs):
    four = HOP[:2] + [Item(NAV_WAYPOINT, ENU, x=40000, y=10000, z=1.0), Item(NAV_LAND, ENU, x=40000, y=10000)]
    upload_ok(gcs, four)
    assert gcs.command_long(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 2) == ACCEPTED
    cur = gcs.expect("MISSION_CURRENT", lambda m: m.seq == 2, 5, "with seq 2")
    assert cur.total == 4
    assert [m.current for m in gcs.download()] == [0, 0, 1, 0]
    assert gcs.command_long(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 9) != ACCEPTED    # no item 9
    assert gcs.request(mav.MAVLINK_MSG_ID_MISSION_CURRENT, "MISSION_CURRENT").seq == 2


def test_reboot_resets_the_vehicle_only_when_disarmed_keeping_mission_and_parameters(gcs):
    upload_ok(gcs, HOP)
    uploaded = [item_wire(m) for m in gcs.download()]
    try:
        assert gcs.set_param("MIS_CRUISE_SPD", 0.75) == 0.75
        set_mode_message(gcs, SUB_MISSION)
        mode_is(gcs, SUB_MISSION)
        gcs.mark()
        assert gcs.command_long(ARM, 1) == ACCEPTED
        gcs.wait_flight_end()
        assert gcs.command_long(ARM, 1, FORCE) == ACCEPTED
        assert gcs.command_long(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) not in (ACCEPTED, None)   # armed
        pos = gcs.request(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, "LOCAL_POSITION_NED")
        assert abs(pos.y - 4.0) < 0.03                                  # still where the hop landed
        assert gcs.command_long(ARM, 0) == ACCEPTED
        assert gcs.command_long(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, timeout_s=10) == ACCEPTED
        pos = gcs.request(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, "LOCAL_POSITION_NED")
        assert (pos.x, pos.y, pos.z, pos.vx, pos.vy, pos.vz) == (*START_NED, 0.0, 0.0, 0.0)
        assert [item_wire(m) for m in gcs.download()] == uploaded        # mission kept
        gcs.send("param_request_read", *gcs.target, b"MIS_CRUISE_SPD", -1)
        assert gcs.expect("PARAM_VALUE", lambda m: m.param_id == "MIS_CRUISE_SPD").param_value == 0.75
    finally:
        assert gcs.set_param("MIS_CRUISE_SPD", 1.0) == 1.0               # README default


# (command, params, what the README or MAVLink says the answer must be: a set, or None = any)
IN_SAFE_STATE = [
    (ARM, (0,), {ACCEPTED}),                                             # disarm on the ground
    (mav.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan, 0, 0, 1.0), {mav.MAV_RESULT_TEMPORARILY_REJECTED, DENIED}),
    (mav.MAV_CMD_MISSION_START, (0, 0), {mav.MAV_RESULT_TEMPORARILY_REJECTED, DENIED}),   # disarmed
    (mav.MAV_CMD_NAV_LAND, (0, 0, 0, math.nan, 0, 0, 0), None),
    (mav.MAV_CMD_DO_SET_MODE, (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, SUB_LOITER), {ACCEPTED}),
    (mav.MAV_CMD_DO_SET_STANDARD_MODE, (mav.MAV_STANDARD_MODE_POSITION_HOLD,), {ACCEPTED}),
    (mav.MAV_CMD_DO_SET_MISSION_CURRENT, (0,), {ACCEPTED}),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (mav.MAVLINK_MSG_ID_ATTITUDE, 0), {ACCEPTED}),  # 0: the default rate
    (mav.MAV_CMD_REQUEST_MESSAGE, (mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION,), {ACCEPTED}),
    (mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, (1,), {ACCEPTED}),
    (mav.MAV_CMD_DO_SET_SERVO, (1, 1500), {mav.MAV_RESULT_UNSUPPORTED}),
    (mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, (), {DENIED}),                     # on the ground: nothing to return from
    (mav.MAV_CMD_DO_ORBIT, (5, 1, 0, math.nan, 0, 0, math.nan), {mav.MAV_RESULT_UNSUPPORTED}),   # not flown here
    (mav.MAV_CMD_DO_SET_HOME, (1,), {mav.MAV_RESULT_UNSUPPORTED}),
    (64999, (), {mav.MAV_RESULT_UNSUPPORTED}),                             # no such command
]


@pytest.mark.parametrize("transport", ["COMMAND_LONG", "COMMAND_INT"])
def test_every_command_gets_a_command_ack(gcs, transport):
    upload_ok(gcs, HOP)
    results = {}
    for cmd, params, allowed in IN_SAFE_STATE:
        p = list(params) + [0.0] * (7 - len(params))
        if transport == "COMMAND_LONG":
            result = gcs.command_long(cmd, *p, timeout_s=10)
        else:
            result = gcs.command_int(cmd, mav.MAV_FRAME_GLOBAL, *p[:4], int(p[4]), int(p[5]), p[6], timeout_s=10)
        assert result is not None, f"no COMMAND_ACK for {transport} command {cmd}"
        ack = gcs.last_ack
        assert (ack.target_system, ack.target_component) == (gcs.conn.mav.srcSystem, gcs.conn.mav.srcComponent)
        results[cmd] = result
    wrong = {cmd: r for (cmd, _, allowed), r in zip(IN_SAFE_STATE, results.values())
             if allowed is not None and r not in allowed}
    assert not wrong, f"{transport}: unexpected COMMAND_ACK results {wrong}"
