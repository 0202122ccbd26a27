"""GIVEN a real sitl + fc pair WHEN MAVSDK (the PyPI ``mavsdk`` package, its own MAVLink stack in
C++) watches SYS_STATUS, HOME_POSITION and GPS_RAW_INT THEN its health says what the FC does:
armable in HOLD with no mission, as on PX4 (and arming is then accepted), and still with one
(the negative case, MISSION mode without a mission, is tests/fc/test_health_and_gps.py's); global and home position ok; a 3D GPS fix with 10 satellites; and
MAVProxy, its fence module loaded and watching the same SYS_STATUS, reports no "fence breach"
(it says so whenever the geofence health bit is clear, present or not) and a 3D GPS fix."""
from __future__ import annotations

import re

from mavsdk.plugins.action import Action
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw, MissionRawResult
from mavsdk.plugins.telemetry import FixType, Telemetry

from tests import mavproxy
from tests.fc.test_third_party_mavsdk import wait_until
from tests.mavsdk_session import session
from tests.pairs import hop_items, pair


def test_mavsdk_health_and_gps_info_match_what_the_fc_would_do(tmp_path, instance):
    with session(instance, tmp_path, (Telemetry, Action, MissionRaw)) as (telemetry, action, mission):
        watch(telemetry, action, mission)


def watch(telemetry, action, mission):
    assert wait_until(lambda: telemetry.health().is_global_position_ok, 10), telemetry.health()
    assert wait_until(lambda: telemetry.health().is_home_position_ok, 10), telemetry.health()
    assert wait_until(lambda: telemetry.gps_info().num_satellites > 0, 10)
    gps = telemetry.gps_info()
    assert gps.num_satellites == 10 and gps.fix_type == FixType.FIX_3D
    assert wait_until(lambda: telemetry.health().is_armable, 10), telemetry.health()   # HOLD, no mission
    action.arm()                                              # raises if the FC refuses
    assert wait_until(telemetry.armed, 3)
    action.disarm()
    assert wait_until(lambda: not telemetry.armed(), 3)
    items = [MissionItem(seq=i, frame=it.frame, command=it.command, current=int(i == 0), autocontinue=1,
                         param1=it.param1, param2=it.param2, param3=it.param3, param4=it.param4,
                         x=it.wire_int()[0], y=it.wire_int()[1], z=it.z, mission_type=0)
             for i, it in enumerate(hop_items())]
    assert mission.upload_mission(items) == MissionRawResult.SUCCESS
    assert wait_until(lambda: telemetry.health().is_armable, 5), telemetry.health()
    action.arm()                                              # raises if the FC refuses
    assert wait_until(telemetry.armed, 3)
    action.disarm()
    assert wait_until(lambda: not telemetry.armed(), 3)


def test_mavproxy_sees_no_fence_and_a_gps_fix(tmp_path, instance):
    with pair(instance, tmp_path):
        out = mavproxy.session(14550 + 10 * instance, [(3.0, "status GPS_RAW_INT"), (1.0, "module list"),
                                                       (r"^fence: ", "")], tmp_path,
                               modules=mavproxy.MODULES + ",fence")
    # the module was there (its own line in "module list", not the "Unloading" it prints at
    # exit, which a loaded machine can cut off when MAVProxy is killed) and said nothing
    assert "fence breach" not in out and re.search(r"^fence: ", out, re.M), out
    assert "fix_type : 3" in out and "satellites_visible : 10" in out, out
