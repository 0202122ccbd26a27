"""GIVEN a real sitl + fc pair WHEN MAVSDK (the PyPI ``mavsdk`` package, its own MAVLink
stack in C++) drives it THEN it uploads, downloads, arms, starts and watches the landing
with no special settings."""
from __future__ import annotations

import threading
import time

from mavsdk.plugins.action import Action, ActionError
from mavsdk.plugins.mission import Mission
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw, MissionRawResult
from mavsdk.plugins.telemetry import Telemetry

from quadlib import mission as M
from tests.mavsdk_session import session
from tests.pairs import hop_items


def test_mavsdk_flies_a_mission_to_landing(tmp_path, instance):
    with session(instance, tmp_path, (MissionRaw, Action, Telemetry)) as (mission, action, telemetry):
        fly_with(mission, action, telemetry)


def wait_until(condition, seconds: float) -> bool:
    end = time.monotonic() + seconds
    while not condition() and time.monotonic() < end:
        time.sleep(0.05)
    return condition()


def arm_when_ready(action, seconds: float = 15.0) -> None:
    """As a ground station does: the FC refuses until its simulator link is up."""
    end = time.monotonic() + seconds
    while True:
        try:
            action.arm()
            return
        except ActionError:
            if time.monotonic() > end:
                raise
            time.sleep(0.2)


def fly_with(mission, action, telemetry):
    items = [MissionItem(seq=i, frame=it.frame, command=it.command, current=int(i == 0), autocontinue=1,
                         param1=it.param1, param2=it.param2, param3=it.param3, param4=it.param4,
                         x=it.wire_int()[0], y=it.wire_int()[1], z=it.z, mission_type=0)
             for i, it in enumerate(hop_items())]
    assert mission.upload_mission(items) == MissionRawResult.SUCCESS
    back = mission.download_mission()
    assert [(i.command, i.x, i.y, i.z) for i in back] == [(i.command, i.x, i.y, i.z) for i in items]
    arm_when_ready(action)
    assert wait_until(telemetry.armed, 3)
    # MAVSDK's own subscriptions, not a polling window: the FC sends EXTENDED_SYS_STATE on
    # every landed-state change, so even a flight of a tenth of a second of wall time is seen
    in_air, armed = [], []
    landed = threading.Event()

    def on_in_air(value, _):
        in_air.append(bool(value))
        if True in in_air and not value:
            landed.set()
    telemetry.subscribe_in_air(on_in_air)
    telemetry.subscribe_armed(lambda value, _: armed.append(bool(value)))
    assert mission.start_mission() == MissionRawResult.SUCCESS
    assert landed.wait(60), f"MAVSDK saw in_air {in_air}"
    assert wait_until(lambda: not telemetry.armed(), 10)    # auto-disarm after touchdown
    # MAVSDK calls subscribers from its own thread: its last call may come a moment after armed() reads False
    assert wait_until(lambda: armed and armed[-1] is False, 5), armed
    assert not telemetry.in_air()


def global_hop() -> list[MissionItem]:
    """The hop of tests.missions in MAVSDK's own frame (global, altitude over home, 1e7 deg):
    the only one its Mission plugin downloads, and it must, to tell when a mission is finished."""
    home, out = M.Home(), []
    for i, it in enumerate(hop_items()):
        e, n, up = it.local_enu(home)
        lat, lon = home.to_global(e, n) if it.has_position() else (0.0, 0.0)
        out.append(MissionItem(seq=i, frame=M.FRAME_GLOBAL_REL_INT, command=it.command, current=int(i == 0),
                               autocontinue=1, param1=it.param1, param2=it.param2, param3=it.param3,
                               param4=float("nan") if it.command != M.NAV_WAYPOINT else 0.0,
                               x=round(lat * 1e7), y=round(lon * 1e7), z=up, mission_type=0))
    return out


def test_mavsdk_mission_progress_counts_up_to_total_and_the_mission_is_finished_after_landing(tmp_path, instance):
    with session(instance, tmp_path, (MissionRaw, Mission, Action, Telemetry)) as (raw, plan, action, telemetry):
        items = global_hop()
        assert raw.upload_mission(items) == MissionRawResult.SUCCESS
        assert len(plan.download_mission().mission_items) == 2   # MAVSDK folds takeoff into its first item
        progress = []
        raw.subscribe_mission_progress(lambda value, _: progress.append((value.current, value.total)))
        assert plan.is_mission_finished() is False
        arm_when_ready(action)
        landed = threading.Event()
        seen_air = []

        def on_in_air(value, _):
            seen_air.append(bool(value))
            if True in seen_air and not value:
                landed.set()
        telemetry.subscribe_in_air(on_in_air)
        assert raw.start_mission() == MissionRawResult.SUCCESS
        assert landed.wait(60), seen_air
        assert wait_until(lambda: progress and progress[-1] == (3, 3), 5), progress
        assert [c for c, _ in progress] == sorted(c for c, _ in progress)   # counts up, never back
        assert {c for c, _ in progress} >= {1, 2, 3}
        assert wait_until(plan.is_mission_finished, 5)
        time.sleep(2.5)                         # MISSION_CURRENT streams on at 1 Hz after landing
        assert (raw.mission_progress().current, raw.mission_progress().total) == (3, 3)
        assert plan.is_mission_finished() is True
