"""GIVEN a real sitl + fc pair WHEN a pymavlink ground station talks to it THEN it behaves
like an autopilot: heartbeat, telemetry, parameters, missions, commands."""
from __future__ import annotations

import dataclasses
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from fc.control import load_gains
from quadlib import mission as M
from quadlib.params import PARAMS
from quadlib.simlink import f32
from tests.pairs import claimed, figure8_items, hop_items, pair


@pytest.fixture(scope="module")
def fcpair(tmp_path_factory):
    with claimed() as instance, pair(instance, tmp_path_factory.mktemp("logs")) as p:
        yield p[0]


def count(link, kind, seconds):
    n, end = 0, time.monotonic() + seconds
    while time.monotonic() < end:
        m = link.recv(0.1)
        if m is not None and m.get_type() == kind:
            n += 1
    return n


def test_heartbeat_says_quadrotor_px4_and_telemetry_flows(fcpair):
    hb = fcpair.heartbeat
    assert (hb.type, hb.autopilot) == (mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4)
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    seen = set()
    end = time.monotonic() + 3
    while time.monotonic() < end:
        m = fcpair.recv(0.1)
        if m is not None:
            seen.add(m.get_type())
    assert {"HEARTBEAT", "SYS_STATUS", "ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT",
            "HOME_POSITION", "EXTENDED_SYS_STATE", "MISSION_CURRENT"} <= seen
    pos = fcpair.wait(lambda m: m.get_type() == "LOCAL_POSITION_NED", 2)
    assert (pos.x, pos.y, pos.z) == (0.0, 3.0, 0.0)  # the simulator's start, NED
    ext = fcpair.wait(lambda m: m.get_type() == "EXTENDED_SYS_STATE", 2)
    assert ext.landed_state == mav.MAV_LANDED_STATE_ON_GROUND


def test_set_message_interval_changes_the_rate(fcpair):
    assert fcpair.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 20_000) == 0
    fast = count(fcpair, "ATTITUDE", 1.0)
    assert fcpair.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, -1) == 0
    fcpair.wait(lambda m: False, 0.3)
    off = count(fcpair, "ATTITUDE", 1.0)
    assert fcpair.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 0) == 0
    assert 35 <= fast <= 60 and off == 0


def test_request_message_and_unknown_commands(fcpair):
    assert fcpair.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    v = fcpair.wait(lambda m: m.get_type() == "AUTOPILOT_VERSION", 2)
    assert v.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert fcpair.command(mav.MAV_CMD_DO_SET_SERVO, 1, 1500) == mav.MAV_RESULT_UNSUPPORTED
    assert fcpair.command(mav.MAV_CMD_REQUEST_MESSAGE, 99999) == mav.MAV_RESULT_DENIED


def test_parameter_list_is_complete_with_correct_indices(fcpair):
    fcpair.conn.mav.param_request_list_send(*fcpair.target)
    got = {}
    end = time.monotonic() + 5
    while time.monotonic() < end and len(got) < len(PARAMS):
        m = fcpair.wait(lambda m: m.get_type() == "PARAM_VALUE", 1)
        if m is not None:
            assert m.param_count == len(PARAMS)
            got[m.param_index] = m.param_id
    assert got == {i: p.name for i, p in enumerate(PARAMS)}
    # CTRL_TYPE + 12 SMC + 8 backstepping + 13 PID + 2 outer loop + 4 mission + 6 failsafe
    # + 3 of the modes (MIS_TAKEOFF_ALT, RTL_RETURN_ALT, COM_DISARM_PRFLT)
    assert len(PARAMS) == 1 + 12 + 8 + 13 + 5 + 4 + 6 + 3 and all(len(n) <= 16 for n in got.values())


def test_param_set_is_echoed_and_out_of_range_is_refused_with_the_old_value(fcpair):
    try:
        assert fcpair.set_param("SMC_K1", 7.25) == 7.25
        fcpair.conn.mav.param_set_send(*fcpair.target, b"SMC_K1", -3.0, mav.MAV_PARAM_TYPE_REAL32)
        echo = fcpair.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "SMC_K1", 2)
        assert echo.param_value == 7.25
        assert any("outside" in t for t in fcpair.texts)
        fcpair.conn.mav.param_request_read_send(*fcpair.target, b"", PARAMS.index(next(p for p in PARAMS if p.name == "SMC_K1")))
        read = fcpair.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "SMC_K1", 2)
        assert read.param_value == 7.25
    finally:   # back to the shipped default for the tests after, whatever failed above
        fcpair.set_param("SMC_K1", load_gains("smc").K1)


def test_arm_in_mission_mode_is_refused_without_a_mission(fcpair):
    assert fcpair.upload([]) == M.ACCEPTED
    assert fcpair.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 4) == mav.MAV_RESULT_ACCEPTED
    try:
        assert fcpair.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_DENIED
        assert any("arming refused" in t and "no mission" in t for t in fcpair.texts)
    finally:   # back to HOLD for the tests after
        fcpair.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3)


@pytest.mark.parametrize("as_int", [True, False])
def test_mission_upload_download_round_trip(fcpair, as_int):
    items = figure8_items(points=16)
    assert fcpair.upload(items) == M.ACCEPTED
    if not as_int:  # the legacy MISSION_ITEM carries x, y as float32
        items = [dataclasses.replace(i, x=f32(i.x), y=f32(i.y)) for i in items]
    assert fcpair.download(as_int=as_int) == items


def test_bad_item_is_refused_and_the_old_mission_kept(fcpair):
    good = hop_items()
    assert fcpair.upload(good) == M.ACCEPTED
    bad = good[:1] + [M.Item(mav.MAV_CMD_DO_SET_SERVO, M.FRAME_MISSION, 1, 1500)] + good[1:]
    assert fcpair.upload(bad) == M.UNSUPPORTED
    far = good[:1] + [M.Item(M.NAV_WAYPOINT, M.FRAME_GLOBAL_REL_INT, x=int(95e7), y=0, z=2)]
    assert fcpair.upload(far) == M.INVALID_PARAM5_X
    frame = good[:1] + [M.Item(M.NAV_WAYPOINT, 11, x=0, y=0, z=2)]  # MAV_FRAME_BODY_OFFSET_NED
    assert fcpair.upload(frame) == M.UNSUPPORTED_FRAME
    assert fcpair.download() == good


def test_lost_mission_request_is_resent(fcpair):
    items = hop_items()
    fcpair.conn.mav.mission_count_send(*fcpair.target, len(items), 0)
    requests = []
    t_first_1 = None
    end = time.monotonic() + 5
    while time.monotonic() < end:
        m = fcpair.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK"), 2)
        if m is None or m.get_type() == "MISSION_ACK":
            break
        requests.append((m.seq, time.monotonic()))
        if m.seq == 1 and t_first_1 is None:
            t_first_1 = time.monotonic()
            continue  # pretend this request was lost
        it = items[m.seq]
        fcpair.conn.mav.mission_item_int_send(*fcpair.target, m.seq, it.frame, it.command, 0, 1, it.param1,
                                              it.param2, it.param3, it.param4, *it.wire_int(), it.z, 0)
    seqs = [s for s, _ in requests]
    assert seqs == [0, 1, 1, 2] and m.get_type() == "MISSION_ACK" and m.type == M.ACCEPTED
    gap = requests[2][1] - requests[1][1]
    assert 0.4 < gap < 1.5
