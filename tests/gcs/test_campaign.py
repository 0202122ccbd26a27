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

import pytest

from tests.gcs.campaigns import ARGS, alive, children, result, trials, tune, wait_for_trials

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
    proc = tune(mission, out, "--workers", "2", wait=False, own_pairs=True)
    log = wait_for_trials(out, 4)
    kids = children(proc.pid, "fc") + children(proc.pid, "sitl")
    assert kids
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    end = time.monotonic() + 10
    while time.monotonic() < end and [k for k in kids if alive(k)]:
        time.sleep(0.1)
    assert not [k for k in kids if alive(k)], "orphaned sitl/fc processes"
    # However far the kill got (a fast machine may finish more), resume from one known point:
    # 4 finished trials and a fifth cut off mid-write, as kill -9 during the write leaves it
    lines = log.read_text().splitlines(keepends=True)
    assert len(lines) >= 4
    log.write_text("".join(lines[:4]) + lines[3][: len(lines[3]) // 2])
    stdout, _ = tune(mission, out, "--workers", "2", "--resume")
    assert result(out) == result(reference) and trials(out) == trials(reference)
    assert "(5 missions flown now)" in stdout
    stdout, _ = tune(mission, out, "--workers", "2", "--resume")   # and again: nothing left to fly
    assert "(0 missions flown now)" in stdout and result(out) == result(reference)


def test_a_flight_controller_killed_mid_campaign_is_restarted_and_its_trial_reflown(mission, reference, tmp_path):
    out = tmp_path / "fcdies"
    proc = tune(mission, out, "--workers", "1", wait=False, own_pairs=True)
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
