"""``python -m gcs`` as a user runs it: fly writes a correct summary; upload reports the
ACK; broken inputs get one line and exit status 2, with nothing sent."""
from __future__ import annotations

import json
import subprocess
import sys

import matplotlib.image
import pytest

from fc.control import load_gains
from quadlib import flightlog
from quadlib.simlink import f32, gcs_port
from tests.pairs import FIRST_HEARTBEAT, pair
from tests.paths import ROOT


def gcs(*args, timeout=300):
    """``python -m gcs ARGS`` run from the checkout, as the README's user runs it."""
    return subprocess.run([sys.executable, "-m", "gcs", *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    out = tmp_path_factory.mktemp("fly") / "bs"
    r = gcs("fly", "missions/figure8.yaml", "--controller", "backstepping", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out, r


def test_fly_writes_summary_matching_a_recomputation_from_the_log(flown):
    out, r = flown
    s = json.loads((out / "summary.json").read_text())
    for key in ("controller", "completed", "crashed", "diverged", "iae", "ise", "itae", "itse", "per_axis",
                "flight_time_s", "wall_time_s", "gains"):
        assert key in s
    assert s["controller"] == "backstepping" and s["completed"] and not s["crashed"] and not s["diverged"]
    data, _ = flightlog.read(out / "flight.csv")
    idx = flightlog.log_indices(data)
    for k in ("iae", "ise", "itae", "itse"):
        assert s[k] == pytest.approx(idx["total"][k], abs=1e-9)
        assert s[k] == pytest.approx(sum(s["per_axis"][a][k] for a in "xyz"), abs=1e-9)
    assert set(s["gains"]) >= {f"BS_A{i}" for i in range(1, 9)} and s["gains"]["BS_A1"] == f32(load_gains("backstepping").alpha1)
    assert 27 < s["flight_time_s"] < 33
    for png, inches in (("path3d.png", (7, 5.5)), ("errors.png", (8, 7)), ("indices.png", (9, 6))):
        assert matplotlib.image.imread(out / png).shape[:2] == (round(inches[1] * 110), round(inches[0] * 110))
    assert "total" in r.stdout and "IAE" in r.stdout


def test_fly_with_a_gains_file_flies_those_gains(tmp_path):
    gains = tmp_path / "g.yaml"
    gains.write_text(open(ROOT / "tests" / "fc" / "gains" / "pid.yaml").read().replace("P_z: 5.9", "P_z: 4.5"))
    out = tmp_path / "run"
    r = gcs("fly", "missions/figure8.yaml", "--controller", "pid", "--gains", str(gains), "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "summary.json").read_text())["gains"]["PID_Z_P"] == 4.5


@pytest.mark.parametrize("args, words", [
    (("fly", "missions/nope.yaml"), "cannot read"),
    (("fly", "missions/figure8.yaml", "--controller", "pid", "--gains", "fc/gains/smc.yaml"), "unknown key"),
])
def test_bad_inputs_get_one_line_and_status_2(args, words):
    r = gcs(*args, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and words in r.stderr and r.stdout == ""


def test_upload_reports_the_mission_ack(tmp_path, instance):
    with pair(instance, tmp_path, connect=False):
        r = gcs("upload", "missions/figure8.yaml", "--connect", f"udpin:127.0.0.1:{gcs_port(instance)}",
                *FIRST_HEARTBEAT, timeout=90)
    assert r.returncode == 0, r.stderr
    assert "MAV_MISSION_ACCEPTED (67 items)" in r.stdout


def test_report_tables_the_four_indices_and_overlays_the_figures(flown, tmp_path):
    out, _ = flown
    r = gcs("report", str(out), "--out", str(tmp_path / "rep"), timeout=120)
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "| IAE | ISE | ITAE | ITSE |" in md and "backstepping" in md
    assert f"| {s['per_axis']['total']['iae']:.4f} |" in md
    assert (tmp_path / "rep" / "path3d.png").exists() and (tmp_path / "rep" / "indices.png").exists()


@pytest.mark.parametrize("args, words", [
    (["--controllers", "pid,lqr"], "--controllers: unknown lqr"),
    (["--seeds", "0,one"], "--seeds: expected comma-separated integers"),
])
def test_reproduce_refuses_bad_arguments_in_one_line(args, words, tmp_path):
    r = gcs("reproduce", "--out", str(tmp_path / "r"), *args, timeout=60)
    assert r.returncode == 2 and words in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "r").exists()
