"""GIVEN ``python -m gcs`` as a user runs it WHEN ``export`` writes the paper's figure-8
(missions/figure8.yaml) as a .plan and as a .waypoints file THEN each parses as its format
says (QGC plan JSON with the items; QGC WPL 110 with the home line first) and carries the
items the README describes — NAV_TAKEOFF, DO_CHANGE_SPEED, 64 NAV_WAYPOINTs of
x = 3 cos s, y = 1.5 sin 2s at 2 m, NAV_LAND at the start — at coordinates computed here
from that formula, along a path as long as the README says; and WHEN ``launch`` is given
--controller and --speedup THEN it prints each client's connect string for its instance
(MAVSDK's connects MAVSDK), copies the FC's own lines (armed, flight started and ended) to
its stderr as they come, and the pair it starts flies that law, paced to that multiple of
real time."""
from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
import threading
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
        err: list = []    # (monotonic time, line) of launch's stderr as it comes

        def read_stderr():
            for line in proc.stderr:
                err.append((time.monotonic(), line.rstrip("\n")))
        reader = threading.Thread(target=read_stderr, daemon=True)
        reader.start()
        link = None
        try:
            banner = []
            while not banner or "Ctrl-C stops both" not in banner[-1]:
                banner.append(proc.stdout.readline())
                assert banner[-1], f"launch ended its banner early: {banner}"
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
            reported_at = time.monotonic()
            texts = list(link.texts)
            link.close()          # the port is free for the next ground station (MAVSDK below)
            link = None
            yield {"instance": instance, "banner": banner, "ctrl_type": ctrl_type, "rep": rep, "wall": wall,
                   "texts": texts, "log": flightlog.read(rep.log_path)[1], "stderr": err,
                   "started_at": t0, "reported_at": reported_at}
        finally:
            if link is not None:
                link.close()
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=20)
            reader.join(5)


def test_launch_prints_where_ground_stations_connect(launched):
    sim_port, gcs_port, fc_port = ports(launched["instance"])
    assert gcs_port == 14550 + 10 * launched["instance"] and fc_port == 18570 + 10 * launched["instance"]
    banner = launched["banner"]
    assert banner[0].startswith(f"instance {launched['instance']}: simulator udp 127.0.0.1:{sim_port}")
    assert "2x real time" in banner[0]
    assert f"sends to udp 127.0.0.1:{gcs_port} and answers on udp port {fc_port}" in banner[1]
    by_client = {line.split(":", 1)[0].strip(): line.split(":", 1)[1].strip() for line in banner[2:6]}
    assert list(by_client) == ["QGroundControl", "MAVProxy", "MAVSDK", "pymavlink"]
    assert f"Comm Links > Add, type UDP, port {gcs_port}" in by_client["QGroundControl"]   # not 14550: instance > 0
    assert by_client["MAVProxy"] == f"mavproxy.py --master=udpin:127.0.0.1:{gcs_port}"
    assert by_client["MAVSDK"] == f'add_any_connection("udpin://0.0.0.0:{gcs_port}")'
    assert by_client["pymavlink"] == f'mavutil.mavlink_connection("udpin:127.0.0.1:{gcs_port}")'


@pytest.mark.parametrize("instance, port, qgc", [
    (0, 14550, "nothing to do: its default UDP link listens on 14550"),
    (3, 14580, "its default link listens on 14550, not 14580: Application Settings > Comm Links > Add, type UDP, "
               "port 14580, then Connect"),
])
def test_the_qgroundcontrol_line_says_whether_its_default_link_is_enough(instance, port, qgc):
    from gcs.__main__ import connect_lines

    lines = connect_lines(instance)
    assert lines[0] == f"  QGroundControl: {qgc}"
    assert f"udpin:127.0.0.1:{port}" in lines[1] and f"udpin://0.0.0.0:{port}" in lines[2]


def test_launch_copies_the_flight_controllers_own_lines_to_its_stderr_as_they_come(launched):
    err = launched["stderr"]
    ended = "fc: flight 1 ended: landed at the end of the mission"
    deadline = time.monotonic() + 10.0   # the FC's line passes two pipes and launch's echo thread: let it arrive
    while not any(line == ended for _, line in list(err)) and time.monotonic() < deadline:
        time.sleep(0.05)
    lines = [line for _, line in list(err)]
    assert any(re.fullmatch(rf"fc: instance {launched['instance']}, pid, .*", line) for line in lines), lines
    assert any(line.startswith(f"sitl: instance {launched['instance']} ") for line in lines), lines
    at = {line: t for t, line in list(err)}
    started = "fc: flight 1 started: pid, mission"
    assert "fc: armed" in at and started in at and ended in at, lines
    assert at["fc: armed"] <= at[started] < at[ended]
    # as they come: the start is on stderr while the flight (3.7 s of wall time) still runs
    assert at[started] < launched["started_at"] + 1.0 < launched["reported_at"]


def test_the_mavsdk_string_launch_prints_connects_mavsdk(launched):
    from mavsdk import ComponentType, Configuration, Mavsdk

    url = re.search(r'add_any_connection\("([^"]+)"\)', "".join(launched["banner"])).group(1)
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(url)
        system = sdk.first_autopilot(20.0)
        assert system is not None and system.get_system_id() == 1
        del system
    finally:
        sdk.destroy()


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
