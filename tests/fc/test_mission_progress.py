"""GIVEN the FC's sans-I/O parts (tests/fc/fc_parts.py) and a follower simulator WHEN a
mission is uploaded, flown to touchdown, flown again, replaced or interrupted THEN
MISSION_ITEM_REACHED comes once for every item, the land item included, and MISSION_CURRENT
carries the item count and the state PX4 reports (MAV_MISSION_STATE): NO_MISSION, NOT_STARTED,
ACTIVE, PAUSED, COMPLETE — the last kept after landing until the mission changes or restarts."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from quadlib import mission as M
from quadlib.modes import SUB_LOITER, SUB_MISSION
from tests.fc.fc_parts import HOP, Parts, command, wire

ACCEPTED = mav.MAV_RESULT_ACCEPTED
NO_MISSION, NOT_STARTED = mav.MISSION_STATE_NO_MISSION, mav.MISSION_STATE_NOT_STARTED
ACTIVE, PAUSED, COMPLETE = mav.MISSION_STATE_ACTIVE, mav.MISSION_STATE_PAUSED, mav.MISSION_STATE_COMPLETE
SQUARE = [M.Item(M.NAV_TAKEOFF, M.FRAME_LOCAL_ENU, z=1.0),
          M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=4.0, y=0.0, z=1.0),
          M.Item(M.DO_CHANGE_SPEED, M.FRAME_MISSION, param2=0.5),
          M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=4.0, y=1.0, z=1.0),
          M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=4.0, y=1.0, z=0.0)]


def current(p: Parts):
    """MISSION_CURRENT as the FC would stream it now."""
    return p.tele.builders[mav.MAVLINK_MSG_ID_MISSION_CURRENT]()


def fly_mission(p: Parts) -> None:
    assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.arm(p.now) == ACCEPTED
    p.follow_until(lambda: p.vehicle.flight is None)


def test_no_mission_reads_no_mission_with_total_uint16_max():
    p = Parts([])
    m = current(p)
    assert (m.seq, m.total, m.mission_state) == (0, 0xFFFF, NO_MISSION)


def test_an_uploaded_mission_reads_not_started_with_its_item_count():
    p = Parts(SQUARE)
    p.ready()
    m = current(p)
    assert (m.seq, m.total, m.mission_state, m.mission_mode) == (0, 5, NOT_STARTED, 0)


def test_every_item_is_reached_once_in_order_and_the_flight_reads_active():
    p = Parts(SQUARE)
    p.ready()
    assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.arm(p.now) == ACCEPTED
    states = set()

    def watch():
        if p.vehicle.flight is not None:
            states.add((current(p).mission_state, current(p).mission_mode))
        return p.vehicle.flight is None
    p.follow_until(watch)
    assert p.reached == [0, 1, 2, 3, 4]          # the DO_CHANGE_SPEED and the NAV_LAND too
    assert states == {(ACTIVE, 1)}


def test_completion_is_published_at_touchdown_and_persists_after_landing():
    p = Parts(SQUARE)
    p.ready()
    fly_mission(p)
    assert not p.vehicle.armed
    last = [m for m in p.sent if m.get_type() == "MISSION_CURRENT"][-1]
    assert (last.seq, last.total, last.mission_state) == (4, 5, COMPLETE)
    p.tick(30.0)
    p.feed(p.vehicle.sample, 1.0)            # the simulator idles on the ground
    m = current(p)
    assert (m.seq, m.total, m.mission_state, m.mission_mode) == (4, 5, COMPLETE, 0)


def test_a_restart_clears_completion_and_reports_every_item_again():
    p = Parts(SQUARE)
    p.ready()
    fly_mission(p)
    p.reached.clear()
    assert p.missions.set_current(0)
    assert current(p).mission_state == NOT_STARTED
    assert p.vehicle.arm(p.now) == ACCEPTED and p.vehicle.set_mode(SUB_MISSION)
    assert current(p).mission_state == ACTIVE
    p.follow_until(lambda: p.vehicle.flight is None)
    assert p.reached == [0, 1, 2, 3, 4] and current(p).mission_state == COMPLETE


def test_mission_start_after_completion_flies_it_again():
    p = Parts(HOP)
    p.ready()
    fly_mission(p)
    assert current(p).mission_state == COMPLETE
    assert p.vehicle.arm(p.now) == ACCEPTED
    assert p.command(mav.MAV_CMD_MISSION_START, 0, 0) == ACCEPTED
    assert (current(p).seq, current(p).mission_state) == (0, ACTIVE)


def test_setting_the_current_item_clears_completion():
    p = Parts(HOP)
    p.ready()
    fly_mission(p)
    assert current(p).mission_state == COMPLETE
    p.send(command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 1))
    assert (current(p).seq, current(p).mission_state) == (1, NOT_STARTED)


def test_a_new_mission_clears_completion():
    p = Parts(HOP)
    p.ready()
    fly_mission(p)
    p.send(wire(mav.MAVLink(None).mission_count_encode(1, 1, 0, 0)))     # an empty upload: the mission is gone
    m = current(p)
    assert (m.seq, m.total, m.mission_state) == (0, 0xFFFF, NO_MISSION)
    p.send(wire(mav.MAVLink(None).mission_count_encode(1, 1, 3, 0)))
    for seq, it in enumerate(HOP):
        p.send(wire(mav.MAVLink(None).mission_item_int_encode(1, 1, seq, it.frame, it.command, 0, 1, it.param1,
                                                              it.param2, it.param3, it.param4, *it.wire_int(),
                                                              it.z, 0)))
    m = current(p)
    assert (m.seq, m.total, m.mission_state) == (0, 3, NOT_STARTED)


def test_a_mission_switched_to_hold_reads_paused_and_not_complete():
    p = Parts(SQUARE)
    p.ready()
    assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.arm(p.now) == ACCEPTED
    p.follow_until(lambda: p.reached == [0])
    assert p.vehicle.set_mode(SUB_LOITER)
    m = current(p)
    assert (m.mission_state, m.mission_mode) == (PAUSED, 2)


def test_a_takeoff_flight_leaves_the_mission_not_started():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.arm(p.now, force=True) == ACCEPTED and p.vehicle.takeoff(1.0) == ACCEPTED
    assert current(p).mission_state == NOT_STARTED and p.reached == []
