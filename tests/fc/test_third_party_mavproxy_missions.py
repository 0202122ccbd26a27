"""GIVEN a real sitl + fc pair and our own .waypoints export of the figure-8
(``python -m gcs export missions/figure8.yaml --format waypoints``: QGC WPL 110, the home
position as line 0) WHEN MAVProxy 1.8 loads it with ``wp load`` — which uploads that home
line as item 0, ArduPilot's convention — arms (``arm throttle``), starts it
(``long MISSION_START 0 0``: its ``mode MISSION`` fails for a PX4 vehicle) and saves it back
(``wp save``) THEN the FC keeps the home item, flies the rest to touchdown, and the flight
is the one our own ground station flies from the YAML, bit for bit (its mission sequence
numbers one higher, for the home item in front); every item is reported reached; and the
saved file reads back to the exported mission to the 1e-6 degree MAVProxy writes."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from gcs import missionfile
from gcs.link import Link
from quadlib import flightlog
from quadlib import mission as M
from quadlib.flightlog import COL
from tests import mavproxy
from tests.pairs import ENV, pair
from tests.paths import FIGURE8


def test_mavproxy_wp_load_of_our_export_flies_the_yaml_flight_bit_for_bit_and_wp_save_round_trips(tmp_path, instance):
    exported = tmp_path / "f8.waypoints"
    r = subprocess.run([sys.executable, "-m", "gcs", "export", str(FIGURE8), "--format", "waypoints", "-o",
                        str(exported)], capture_output=True, text=True, env=ENV, check=False)
    assert r.returncode == 0, r.stderr
    saved = tmp_path / "saved.waypoints"
    mission = missionfile.load(FIGURE8)
    with pair(instance, tmp_path, connect=False):
        lines = mavproxy.timed_session(
            14550 + 10 * instance,
            [(r"Detected vehicle", f"wp load {exported}"), (r"Got MISSION_ACK: TYPE_MISSION: ACCEPTED", "arm throttle"),
             (r"COMPONENT_ARM_DISARM: ACCEPTED", "long MISSION_START 0 0"), (r"AP: FLIGHT LOG", f"wp save {saved}"),
             (r"Saved \d+ waypoints", "")],
            cwd=tmp_path, modules="signing,cmdlong,arm,mode,wp")
        text = "\n".join(line for _, line in lines)
        assert "Loaded 68 waypoints" in text and "AP: mission of 68 items accepted" in text, text
        assert "AP: flight 1 ended: landed at the end of the mission" in text, text
        # ours, from the YAML (67 items, no home item), after a reset to the same initial state
        link = Link(f"udpin:127.0.0.1:{14550 + 10 * instance}", timeout_s=20)
        try:
            link.reset_vehicle()
            assert link.upload(mission.items) == M.ACCEPTED
            ours = link.fly_mission(120)
        finally:
            link.close()
        assert ours.outcome_text == "landed at the end of the mission"
    theirs, _ = flightlog.read(tmp_path / f"instance{instance}" / "flight-0001.npy")
    mine, _ = flightlog.read(ours.log_path)
    seq = COL["seq"]
    assert theirs.shape == mine.shape
    others = [c for c in range(mine.shape[1]) if c != seq]
    assert np.array_equal(theirs[:, others], mine[:, others])          # the same flight, bit for bit
    assert np.array_equal(theirs[:, seq], mine[:, seq] + 1)            # behind the home item 0
    # MAVProxy prints "waypoint N" for each MISSION_CURRENT change: the flown items 1..67
    # (on a loaded machine MAVProxy's reader falls behind and the kernel drops a few datagrams:
    # seen missing 1 of 65 at full speed and at 4x; more than 3 is a real gap)
    shown = {int(line.split()[-1]) for _, line in lines if line.strip().startswith("waypoint ")}
    missing = set(range(3, 68)) - shown
    assert len(missing) <= 3 and 0 not in shown and max(shown) == 67, (missing, shown)
    back = missionfile.load(saved)
    assert back.home == mission.home and len(back.items) == len(mission.items) == 67
    for got, want in zip(back.items, mission.items):
        assert (got.command, got.frame, got.param1, got.param2, got.param3, got.z, got.autocontinue) == \
            (want.command, want.frame, want.param1, want.param2, want.param3, want.z, want.autocontinue)
        assert abs(got.x - want.x) <= 5 and abs(got.y - want.y) <= 5    # MAVProxy's %f: 1e-6 degree


@pytest.mark.parametrize("offset_m, accepted", [(0.0, True), (0.4, True), (30.0, False)])
def test_a_home_item_is_passed_over_only_at_this_vehicles_home(offset_m, accepted):
    """Sans-I/O: item 0 NAV_WAYPOINT (absolute global) then NAV_TAKEOFF is a home item when
    it stands within HOME_ITEM_TOLERANCE_M of the FC's home; elsewhere arming is refused
    with the reason, not flown as a waypoint before the takeoff."""
    home = M.Home()
    lat, lon = home.to_global(offset_m, 0.0)
    home_item = M.Item(M.NAV_WAYPOINT, M.FRAME_GLOBAL_INT, x=round(lat * 1e7), y=round(lon * 1e7), z=home.alt_m)
    items = [home_item] + missionfile.load(FIGURE8).items
    why = M.validate_mission(items, home)
    if accepted:
        assert why is None and M.home_item(items, home)
    else:
        assert why == ("item 0 is a home position (a .waypoints file's first line) 30.0 m from this vehicle's "
                       "home: the mission was planned for another home")
    assert M.validate_mission(items) == "the mission must start with NAV_TAKEOFF, not NAV_WAYPOINT"   # no home: as before
