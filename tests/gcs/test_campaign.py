"""GIVEN small real campaigns (real sitl + fc pairs over MAVLink) THEN the result depends on
the seed only: not on the worker count, not on a kill and --resume, not on a flight
controller that dies mid-campaign."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

MISSION = """home: {latitude_deg: 43.5867, longitude_deg: 13.5150, altitude_amsl_m: 100.0}
start_m: [1.0, 0.0]
takeoff_altitude_m: 1.0
path: {shape: figure8, x_amplitude_m: 0.5, y_amplitude_m: 0.25, altitude_m: 1.0, waypoints: 8, speed_m_s: 1.0}
land: start
"""
ARGS = ("--controller", "pid", "--particles", "3", "--iterations", "3", "--seed", "7")


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    path = tmp_path_factory.mktemp("m") / "small8.yaml"
    path.write_text(MISSION)
    return path


def tune(mission, out, *extra, wait=True):
    cmd = [sys.executable, "-m", "gcs", "tune", *ARGS, "--mission", str(mission), "--out", str(out), *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if not wait:
        return proc
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    return stdout, stderr


def result(out: Path) -> dict:
    r = json.loads((out / "result.json").read_text())
    r.pop("trials_flown_now")
    return r


def trials(out: Path) -> dict:
    recs = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    return {(r["iteration"], r["particle"]): (r["params"], r["fitness"]) for r in recs}


def children(pid: int, module: str) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().split(b"\0")
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid and b"-m" in cmd and module.encode() in cmd:
            found.append(int(entry.name))
    return found


def wait_for_trials(out: Path, n: int, seconds: float = 120) -> Path:
    """The campaign's trial log, once it holds ``n`` finished trials (or the time is up)."""
    log = out / "trials.jsonl"
    end = time.monotonic() + seconds
    while time.monotonic() < end and (not log.exists() or len(log.read_text().splitlines()) < n):
        time.sleep(0.02)
    return log


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def reference(mission, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "one-worker"
    tune(mission, out, "--workers", "1")
    return out


def test_campaign_writes_best_gains_trials_convergence_and_best_flight(reference):
    r = result(reference)
    assert len(r["convergence"]) == 3 and r["best_fitness"] == min(f for _, f in trials(reference).values())
    assert all(a >= b for a, b in zip(r["convergence"], r["convergence"][1:]))
    assert len(trials(reference)) == 9
    best = (reference / "best.yaml").read_text()
    assert "controller: pid" in best and "outer_loop" in best
    for f in ("convergence.png", "best/summary.json", "best/path3d.png", "best/errors.png"):
        assert (reference / f).exists()
    assert json.loads((reference / "best" / "summary.json").read_text())["iae"] == pytest.approx(r["best_fitness"])


def test_two_workers_give_the_one_worker_result_bit_for_bit(mission, reference, tmp_path):
    tune(mission, tmp_path / "two", "--workers", "2")
    assert result(tmp_path / "two") == result(reference)
    assert trials(tmp_path / "two") == trials(reference)


def test_killed_campaign_resumes_to_the_same_result_without_reflying(mission, reference, tmp_path):
    out = tmp_path / "killed"
    proc = tune(mission, out, "--workers", "2", wait=False)
    log = wait_for_trials(out, 4)
    kids = children(proc.pid, "fc") + children(proc.pid, "sitl")
    assert kids
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done_before = len(log.read_text().splitlines())
    assert 4 <= done_before < 9
    end = time.monotonic() + 10
    while time.monotonic() < end and [k for k in kids if alive(k)]:
        time.sleep(0.1)
    assert not [k for k in kids if alive(k)], "orphaned sitl/fc processes"
    stdout, _ = tune(mission, out, "--workers", "2", "--resume")
    assert result(out) == result(reference) and trials(out) == trials(reference)
    assert f"({9 - done_before} missions flown now)" in stdout


def test_a_flight_controller_killed_mid_campaign_is_restarted_and_its_trial_reflown(mission, reference, tmp_path):
    out = tmp_path / "fcdies"
    proc = tune(mission, out, "--workers", "1", wait=False)
    wait_for_trials(out, 2)
    fcs = children(proc.pid, "fc")
    assert fcs
    os.kill(fcs[0], signal.SIGKILL)
    proc.communicate(timeout=600)
    assert proc.returncode == 0
    assert result(out) == result(reference) and trials(out) == trials(reference)


@pytest.mark.parametrize("text, words", [
    ("P_phi: [0.2, 8.0]\nQ_phi: [0, 1]\n", "Q_phi: not a pid gain"),
    ("P_phi: [8.0, 0.2]\n", "must be below upper"),
    ("P_phi: [0.2, 800.0]\n", "outside"),
    ("P_phi: 3\n", "expected [lower, upper]"),
])
def test_bad_bounds_file_gets_one_line_and_nothing_flies(mission, tmp_path, text, words):
    bounds = tmp_path / "b.yaml"
    bounds.write_text(text)
    r = subprocess.run([sys.executable, "-m", "gcs", "tune", *ARGS, "--mission", str(mission), "--bounds", str(bounds),
                        "--out", str(tmp_path / "x")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and words in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "x").exists()
