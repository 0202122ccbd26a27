"""Mission files: the YAML compiles to the paper's 8; .plan and .waypoints round-trip;
broken files get one line naming file, key or line."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gcs import missionfile
from quadlib import mission as M
from quadlib.config import ConfigError
from tests.paths import FIGURE8

FIG8 = FIGURE8


def test_figure8_compiles_to_takeoff_speed_dense_waypoints_and_land():
    m = missionfile.load(FIG8)
    cmds = [i.command for i in m.items]
    assert cmds == [M.NAV_TAKEOFF, M.DO_CHANGE_SPEED] + [M.NAV_WAYPOINT] * 64 + [M.NAV_LAND]
    assert all(M.validate_item(i, m.home) is None for i in m.items) and M.validate_mission(m.items) is None
    pts = np.array([i.local_enu(m.home) for i in m.items if i.command == M.NAV_WAYPOINT])
    # x = 3 cos s, y = 1.5 sin 2s at 2 m, to the 1e-7° resolution of MISSION_ITEM_INT (≤ 1.2 cm)
    s = 2 * np.pi * np.arange(1, 65) / 64
    assert np.abs(pts[:, 0] - 3 * np.cos(s)).max() < 0.012 and np.abs(pts[:, 1] - 1.5 * np.sin(2 * s)).max() < 0.012
    assert pts[:, 0].min() == pytest.approx(-3, abs=0.012) and pts[:, 1].max() == pytest.approx(1.5, abs=0.02)
    assert np.all(pts[:, 2] == 2.0) and m.items[1].param2 == 1.0
    assert m.start_ned == (0.0, 3.0, 0.0)


@pytest.mark.parametrize("fmt", ["plan", "waypoints"])
def test_export_and_import_round_trip(tmp_path, fmt):
    m = missionfile.load(FIG8)
    path = tmp_path / f"f8.{fmt}"
    (missionfile.export_plan if fmt == "plan" else missionfile.export_waypoints)(m, path)
    back = missionfile.load(path)
    assert back.items == m.items and back.home == m.home
    assert math.dist(back.start_m, m.start_m) < 0.001


def test_plan_file_is_what_qgroundcontrol_reads(tmp_path):
    path = tmp_path / "f8.plan"
    missionfile.export_plan(missionfile.load(FIG8), path)
    plan = json.loads(path.read_text())
    assert plan["fileType"] == "Plan" and plan["mission"]["version"] == 2
    first = plan["mission"]["items"][0]
    assert first["type"] == "SimpleItem" and first["command"] == 22 and first["frame"] == 3
    assert len(first["params"]) == 7 and abs(first["params"][4] - 43.5867) < 1e-3


def test_waypoints_coordinates_give_the_same_integer_to_readers_that_truncate_or_round(tmp_path):
    """MAVProxy's ``wp load`` sends int(deg * 1e7) (pymavlink floats, truncated); QGC and
    ours round. Both must get the mission's own 1e-7-degree integers back."""
    m = missionfile.load(FIG8)
    path = tmp_path / "f8.waypoints"
    missionfile.export_waypoints(m, path)
    rows = [line.split("\t") for line in path.read_text().splitlines()[2:]]
    checked = 0
    for it, row in zip(m.items, rows, strict=True):
        if it.frame not in M.GLOBAL_FRAMES:
            continue
        for want, text in ((it.x, row[8]), (it.y, row[9])):
            assert int(float(text) * 1.0e7) == want == round(float(text) * 1e7), (text, want)
            checked += 1
    assert checked == 2 * 66


def test_waypoints_file_has_the_wpl_110_layout(tmp_path):
    path = tmp_path / "f8.waypoints"
    missionfile.export_waypoints(missionfile.load(FIG8), path)
    lines = path.read_text().splitlines()
    assert lines[0] == "QGC WPL 110" and len(lines) == 2 + 67
    assert all(len(line.split("\t")) == 12 for line in lines[1:])


@pytest.mark.parametrize("edit, where", [
    (("waypoints: 64", "waypoints: 3"), "path.waypoints"),
    (("speed_m_s: 1.0", "speed_m_s: -1"), "path.speed_m_s"),
    (("shape: figure8", "shape: circle"), "path.shape"),
    (("takeoff_altitude_m: 2.0", "takeoff_altitud_m: 2.0"), "takeoff_altitud_m"),
    (("latitude_deg: 43.5867", "latitude_deg: 143.5867"), "home"),
    (("start_m: [3.0, 0.0]", "start_m: [3.0]"), "start_m"),
    (("land: start", "land: [1, 2"), "line"),
])
def test_broken_yaml_mission_names_file_and_key(tmp_path, edit, where):
    path = tmp_path / "bad.yaml"
    path.write_text(open(FIG8).read().replace(*edit))
    with pytest.raises(ConfigError) as err:
        missionfile.load(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg and where in msg


def test_broken_waypoints_file_names_the_line(tmp_path):
    path = tmp_path / "bad.waypoints"
    missionfile.export_waypoints(missionfile.load(FIG8), path)
    lines = path.read_text().splitlines()
    lines[5] = lines[5].replace("\t", " ", 3).rsplit("\t", 1)[0]
    path.write_text("\n".join(lines))
    with pytest.raises(ConfigError, match=r"line 6: expected 12 fields"):
        missionfile.load(path)
    with pytest.raises(ConfigError, match="unknown mission format"):
        missionfile.load(tmp_path / "x.kml")
