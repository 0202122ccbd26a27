"""GIVEN ``python -m gcs`` as a user runs it WHEN ``export`` writes the paper's figure-8
(missions/figure8.yaml) as a .plan and as a .waypoints file THEN each parses as its format
says (QGC plan JSON with the items; QGC WPL 110 with the home line first) and carries the
items the README describes — NAV_TAKEOFF, DO_CHANGE_SPEED, 64 NAV_WAYPOINTs of
x = 3 cos s, y = 1.5 sin 2s at 2 m, NAV_LAND at the start — at coordinates computed here
from that formula, along a path as long as the README says; and WHEN ``launch`` is given
--controller and --speedup THEN it prints where ground stations connect and the pair it
starts flies that law, paced to that multiple of real time."""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import common as mav
from scipy.integrate import quad

from gcs.link import Link
from gcs.processes import ports
from quadlib import flightlog
from quadlib import mission as M
from tests.pairs import claimed, hop_items
from tests.paths import FIGURE8

FIG8 = str(FIGURE8)
HOME = (43.5867, 13.5150, 100.0)      # the home in missions/figure8.yaml
EARTH_RADIUS_M = 6378137.0            # the local tangent plane's sphere (WGS-84 equatorial radius)
E7 = 1e-7                             # MISSION_ITEM_INT resolution, degrees


def gcs(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "gcs", *args], capture_output=True, text=True, timeout=timeout)


def lat_lon(x_east: float, y_north: float) -> tuple[float, float]:
    """Degrees of a point (m) around HOME on its local tangent plane."""
    lat = HOME[0] + math.degrees(y_north / EARTH_RADIUS_M)
    lon = HOME[1] + math.degrees(x_east / (EARTH_RADIUS_M * math.cos(math.radians(HOME[0]))))
    return lat, lon


def expected_items() -> list[tuple]:
    """(command, latitude, longitude, altitude) of the README's figure-8 items."""
    out = [(M.NAV_TAKEOFF, *lat_lon(3.0, 0.0), 2.0), (M.DO_CHANGE_SPEED, None, None, None)]
    for k in range(1, 65):
        s = 2 * math.pi * k / 64
        out.append((M.NAV_WAYPOINT, *lat_lon(3 * math.cos(s), 1.5 * math.sin(2 * s)), 2.0))
    out.append((M.NAV_LAND, *lat_lon(3.0, 0.0), 0.0))
    return out


def assert_items(got: list[tuple]):
    """``got``: (command, frame, params 1-4, latitude, longitude, altitude) per item."""
    want = expected_items()
    assert len(got) == len(want) == 67
    for (cmd, frame, p1, p2, p3, p4, lat, lon, alt), (wcmd, wlat, wlon, walt) in zip(got, want):
        assert cmd == wcmd
        if cmd == M.DO_CHANGE_SPEED:
            assert p2 == 1.0                                   # 1 m/s
            continue
        assert frame == M.FRAME_GLOBAL_REL                     # relative altitude (the float frame of _INT)
        # within half a unit of 1e-7 degree (the stored integer), plus the quarter unit a .waypoints file adds
        assert lat == pytest.approx(wlat, abs=0.8 * E7) and lon == pytest.approx(wlon, abs=0.8 * E7)
        assert alt == walt


def test_export_plan_writes_qgroundcontrol_json_with_the_figure8_items(tmp_path):
    out = tmp_path / "f8.plan"
    r = gcs("export", FIG8, "--format", "plan", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert f"wrote {out}: 67 items" in r.stdout
    plan = json.loads(out.read_text())
    assert plan["fileType"] == "Plan" and plan["mission"]["plannedHomePosition"] == list(HOME)
    items = plan["mission"]["items"]
    assert all(it["type"] == "SimpleItem" and len(it["params"]) == 7 for it in items)
    assert [it["doJumpId"] for it in items] == list(range(1, 68))
    assert_items([(it["command"], it["frame"], *it["params"]) for it in items])


def test_export_waypoints_writes_qgc_wpl_110_with_the_home_line_first(tmp_path):
    out = tmp_path / "f8.waypoints"
    r = gcs("export", FIG8, "--format", "waypoints", "-o", str(out))
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == "QGC WPL 110"
    rows = [line.split("\t") for line in lines[1:]]
    assert all(len(f) == 12 for f in rows)   # index, current, frame, command, p1..p4, lat, lon, alt, autocontinue
    home = rows[0]
    assert (home[0], home[1], home[3]) == ("0", "1", str(M.NAV_WAYPOINT))
    assert tuple(float(v) for v in home[8:11]) == HOME
    assert [int(f[0]) for f in rows[1:]] == list(range(1, 68)) and all(f[1] == "0" and f[11] == "1" for f in rows[1:])
    assert_items([(int(f[3]), int(f[2]), *map(float, f[4:11])) for f in rows[1:]])


def test_the_figure8_path_is_18_3_m_long_as_the_readme_says(tmp_path):
    """README: '64 waypoints of x = 3 cos s, y = 1.5 sin 2s ... at 1 m/s (18.3 m of path)'.
    Measured here on the exported waypoints (the polygon from the start through all 64)
    and on the formula itself (its arc length by quadrature)."""
    out = tmp_path / "f8.plan"
    assert gcs("export", FIG8, "--format", "plan", "-o", str(out)).returncode == 0
    pts = [lat_lon(3.0, 0.0)] + [tuple(it["params"][4:6]) for it in json.loads(out.read_text())["mission"]["items"]
                                 if it["command"] == M.NAV_WAYPOINT]
    polygon = sum(math.hypot(math.radians(b[0] - a[0]) * EARTH_RADIUS_M,
                             math.radians(b[1] - a[1]) * EARTH_RADIUS_M * math.cos(math.radians(HOME[0])))
                  for a, b in zip(pts, pts[1:]))
    arc = quad(lambda s: math.hypot(3 * math.sin(s), 3 * math.cos(2 * s)), 0, 2 * math.pi, limit=200)[0]
    assert polygon == pytest.approx(arc, rel=0.01)     # the waypoints follow the formula
    assert arc == pytest.approx(18.3, abs=0.05)


SPEEDUP = 2.0
PAUSE_S = 1.0


@pytest.fixture(scope="module")
def launched(tmp_path_factory):
    """``gcs launch --controller pid --speedup 2`` and one hop flown on it by a ground
    station that, as a person would, takes a moment between upload and arming."""
    logs = tmp_path_factory.mktemp("launch")
    with claimed() as instance:
        proc = subprocess.Popen([sys.executable, "-m", "gcs", "launch", "--instance", str(instance), "--controller",
                                 "pid", "--speedup", f"{SPEEDUP:g}", "--log-dir", str(logs)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        link = None
        try:
            banner = [proc.stdout.readline() for _ in range(6)]
            link = Link(f"udpin:127.0.0.1:{ports(instance)[1]}", timeout_s=20)
            ctrl_type = link.params()["CTRL_TYPE"]
            link.wait_ready()
            assert link.upload(hop_items()) == M.ACCEPTED
            link.wait(lambda m: False, PAUSE_S)
            link.texts.clear()
            link.require(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arming")
            t0 = time.monotonic()
            link.require(mav.MAV_CMD_MISSION_START, what="mission start")
            rep = link.wait_report(60)
            wall = time.monotonic() - t0
            yield {"instance": instance, "banner": banner, "ctrl_type": ctrl_type, "rep": rep, "wall": wall,
                   "texts": list(link.texts), "log": flightlog.read(rep.log_path)[1]}
        finally:
            if link is not None:
                link.close()
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=20)


def test_launch_prints_where_ground_stations_connect(launched):
    sim_port, gcs_port, fc_port = ports(launched["instance"])
    banner = launched["banner"]
    assert banner[0].startswith(f"instance {launched['instance']}: simulator udp 127.0.0.1:{sim_port}")
    assert f"sends to udp 127.0.0.1:{gcs_port} and answers on udp port {fc_port}" in banner[1]
    assert f"mavproxy.py --master=udpin:127.0.0.1:{gcs_port}" in banner[3]
    assert f"udpin://0.0.0.0:{gcs_port}" in banner[4]


def test_launch_controller_is_the_law_the_pair_flies(launched):
    assert "flight controller (pid)" in launched["banner"][0]
    assert launched["ctrl_type"] == 0                                   # CTRL_TYPE 0 = PID
    assert any(t.startswith("flight 1 started: pid, mission") for t in launched["texts"])
    assert launched["log"]["controller"] == "pid"
    assert launched["rep"].outcome_text == "landed at the end of the mission"


def test_launch_speedup_paces_the_flight_to_that_multiple_of_real_time(launched):
    """README: --speedup paces simulated time to the wall clock (pacing only delays): the
    hop's 7.3 s of flight take at least 7.3 / 2 s of wall time, whenever it is flown."""
    flight_s = launched["rep"].values["FLIGHT_T"]
    assert flight_s > 7.0
    assert launched["wall"] >= flight_s / SPEEDUP, (
        f"{flight_s:.2f} s of flight in {launched['wall']:.3f} s of wall time: faster than {SPEEDUP:g}x real time")
