"""GIVEN a real sitl + fc pair WHEN the README's "Connecting a ground station" recipes are
followed with the real clients — MAVProxy 1.8 typed at its prompt (tests/mavproxy.py), the
README's MAVSDK and pymavlink snippets run as written (only the port and file name
changed) — THEN MAVProxy uploads the exported .waypoints with `wp load`, shows and sets a
parameter, arms and starts the mission with `long MISSION_START` or with
`long DO_SET_MODE 1 4 4` then `arm throttle`, and fails on `mode MISSION` in its own code
without sending anything, as the README says; the snippets fly the mission to the FC's own
end-of-flight report (its log's outcome COMPLETED)."""
from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from gcs.link import Link
from gcs.missionfile import load
from quadlib.simlink import gcs_port
from tests.mavproxy import session
from tests.pairs import FIRST_HEARTBEAT, hop_items, pair
from tests.paths import FIGURE8, README

MODULES = "signing,cmdlong,arm,mode,wp,param"
LANDED = "AP: flight 1 ended: landed at the end of the mission"


def gcs(*args):
    r = subprocess.run([sys.executable, "-m", "gcs", *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def outcome(log_dir, instance: int) -> str:
    return json.loads((log_dir / f"instance{instance}" / "flight-0001.json").read_text())["outcome"]


def test_mavproxy_wp_load_uploads_the_exported_waypoints_file(tmp_path, instance):
    gcs("export", str(FIGURE8), "--format", "waypoints", "-o", str(tmp_path / "f8.waypoints"))
    with pair(instance, tmp_path / "logs", connect=False):
        out = session(gcs_port(instance), [(1.0, f"wp load {tmp_path / 'f8.waypoints'}"), (4.0, "")], tmp_path,
                      modules=MODULES)
        link = Link(f"udpin:127.0.0.1:{gcs_port(instance)}", timeout_s=20)
        try:
            held = link.download()
        finally:
            link.close()
    assert "Got MISSION_ACK: TYPE_MISSION: ACCEPTED" in out, out
    want = load(FIGURE8).items
    # MAVProxy also sends the file's home line, as item 0: the FC keeps it (and does not fly it)
    assert len(held) == len(want) + 1 and held[0].command == 16 and held[0].frame == 0
    assert [i.command for i in held[-len(want):]] == [i.command for i in want]
    for got, it in zip(held[-len(want):], want):
        assert got.x == pytest.approx(it.x, abs=1) and got.y == pytest.approx(it.y, abs=1) and got.z == it.z


def test_mavproxy_shows_and_sets_a_parameter_arms_and_long_mission_start_flies_the_mission(tmp_path, instance):
    port = gcs_port(instance)
    with pair(instance, tmp_path / "logs", connect=False):
        gcs("upload", str(FIGURE8), "--connect", f"udpin:127.0.0.1:{port}", *FIRST_HEARTBEAT)
        out = session(port, [(r"Received \d+ parameters", "param show MIS_CRUISE_SPD"),
                             (1.0, "param set MIS_CRUISE_SPD 1.5"), (1.0, "param show MIS_CRUISE_SPD"),
                             (1.0, "arm throttle"), (2.0, "long MISSION_START"), (LANDED, "")], tmp_path,
                      modules=MODULES)
        link = Link(f"udpin:127.0.0.1:{port}", timeout_s=20)
        try:
            cruise = link.params()["MIS_CRUISE_SPD"]
        finally:
            link.close()
    assert re.search(r"MIS_CRUISE_SPD\s+1\.0\b", out) and re.search(r"MIS_CRUISE_SPD\s+1\.5\b", out), out
    assert cruise == 1.5
    assert "Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED" in out
    assert "Got COMMAND_ACK: MISSION_START: ACCEPTED" in out
    assert "AP: flight 1 started: smc, mission" in out and LANDED in out, out
    assert outcome(tmp_path / "logs", instance) == "COMPLETED"


def test_mavproxy_do_set_mode_1_4_4_then_arm_starts_the_mission(tmp_path, instance):
    port = gcs_port(instance)
    with pair(instance, tmp_path / "logs", connect=False):
        gcs("upload", str(FIGURE8), "--connect", f"udpin:127.0.0.1:{port}", *FIRST_HEARTBEAT)
        out = session(port, [(1.0, "long DO_SET_MODE 1 4 4"), (2.0, "arm throttle"), (LANDED, "")], tmp_path,
                      modules=MODULES)
    assert "Got COMMAND_ACK: DO_SET_MODE: ACCEPTED" in out and "Mode MISSION" in out, out
    assert out.index("Mode MISSION") < out.index("AP: flight 1 started: smc, mission") < out.index(LANDED)
    assert outcome(tmp_path / "logs", instance) == "COMPLETED"


@pytest.mark.parametrize("mode", ["MISSION", "LOITER"])
def test_mavproxy_mode_by_name_fails_for_a_px4_vehicle_and_sends_nothing(mode, tmp_path, instance):
    port = gcs_port(instance)
    with pair(instance, tmp_path / "logs", connect=False):
        # MAVProxy knows the vehicle is PX4 only once it has its HEARTBEAT (before that it says
        # "Unknown mode"): session types after "online system"; typed twice all the same
        out = session(port, [(1.0, f"mode {mode}"), (4.0, f"mode {mode}"), (2.0, "")], tmp_path, modules=MODULES)
    assert f"ERROR in command ['{mode}']: required argument is not a float" in out, out
    assert "DO_SET_MODE" not in out          # no COMMAND_ACK: nothing reached the FC


def snippets() -> list[str]:
    text = README.read_text()
    section = text[text.index("## Connecting a ground station"):text.index("## The control laws")]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def run_snippet(code: str, port: int, cwd) -> subprocess.CompletedProcess:
    (cwd / "snippet.py").write_text(code.replace("14550", str(port)))
    return subprocess.run([sys.executable, "snippet.py"], capture_output=True, text=True, timeout=120, cwd=cwd)


def test_the_readme_mavsdk_snippet_uploads_the_exported_plan_and_flies_it(tmp_path, instance):
    mavsdk_code = snippets()[0]
    assert 'add_any_connection("udpin://0.0.0.0:14550")' in mavsdk_code
    gcs("export", str(FIGURE8), "--format", "plan", "-o", str(tmp_path / "f8.plan"))
    with pair(instance, tmp_path / "logs") as (link, _, _):
        link.close()           # it was ready (the FC hears its simulator), as after `gcs launch`
        r = run_snippet(mavsdk_code, gcs_port(instance), tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert outcome(tmp_path / "logs", instance) == "COMPLETED"


def test_the_readme_pymavlink_snippet_flies_an_uploaded_mission(tmp_path, instance):
    code = snippets()[1]
    assert 'mavutil.mavlink_connection("udpin:127.0.0.1:14550")' in code
    # real time, so the 1 Hz HEARTBEAT sees the vehicle armed before the hop (7.3 s) lands
    with pair(instance, tmp_path / "logs", sim_args=("--speedup", "1")) as (link, _, _):
        from quadlib import mission as M
        assert link.upload(hop_items()) == M.ACCEPTED
        link.close()
        r = run_snippet(code, gcs_port(instance), tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout == "LOITER\n"
    assert outcome(tmp_path / "logs", instance) == "COMPLETED"
