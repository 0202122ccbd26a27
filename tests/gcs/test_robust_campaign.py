"""GIVEN a small real campaign tuning a law's gains with its outer loop and command filter,
with a parameter held, a physical limit and two scenarios (the nominal vehicle and a heavier
true one) THEN every candidate flies once on each, its fitness is the mean of the two as
scored by hand from their logged flights, each flight is the one the in-process loop flies
with those parameters on that vehicle (bit for bit), and the result does not depend on the
worker count or on a kill and --resume."""
from __future__ import annotations

import json
import signal

import numpy as np
import pytest

from fc.param_store import ParamStore
from gcs import missionfile
from gcs.objective import LIMIT_PENALTY
from harness.closed_loop import fly_mission
from quadlib import flightlog
from quadlib.simlink import f32
from quadlib.vehicle import load_vehicle
from tests.gcs.campaigns import TILT_LIMIT, TUNED, records, result, robust_args, tune, wait_for_trials


def test_every_candidate_flies_each_scenario_and_scores_their_mean(robust):
    recs = records(robust)
    assert sorted(recs) == [(i, j, s) for i in range(3) for j in range(3) for s in range(2)]
    best, history = float("inf"), []
    for i in range(3):
        for j in range(3):
            a, b = recs[(i, j, 0)], recs[(i, j, 1)]
            assert a["params"] == b["params"] and sorted(a["params"]) == sorted(
                ["PID_ROLL_P", "PID_PITCH_P", "POS_KP", "POS_KD", "POS_FILT_W", "POS_TILT_MAX"])
            assert a["summary"]["iae"] != b["summary"]["iae"]          # the heavier true vehicle flies otherwise
            for r in (a, b):
                s = r["summary"]
                over = s["metrics"]["tilt_max_rad"] - TILT_LIMIT
                by_hand = s["iae"] + (LIMIT_PENALTY * (1 + over / TILT_LIMIT) if over > 0 else 0.0)
                assert r["fitness"] == pytest.approx(by_hand if s["completed"] else 1000 + by_hand, rel=1e-12)
                assert s["gains"]["POS_TILT_MAX"] == f32(0.4)        # held for every trial
                assert all(s["gains"][n] == v for n, v in r["params"].items())   # flown as asked
            best = min(best, (a["fitness"] + b["fitness"]) / 2)
        history.append(best)
    r = result(robust)
    assert r["convergence"] == history and r["best_fitness"] == history[-1]
    assert set(r["scenarios"]) == {"os4", "heavy"} and r["fixed"] == {"POS_TILT_MAX": f32(0.4)}


def test_each_scenarios_flight_is_the_in_process_loops_with_those_parameters(robust, mission, heavy):
    recs = records(robust)
    m = missionfile.load(mission)
    nominal = load_vehicle()
    for (i, j, sc) in ((0, 0, 0), (2, 1, 1)):
        rec = recs[(i, j, sc)]
        store = ParamStore("pid")
        for name, value in rec["params"].items():
            assert store.set(name, value) is None
        flight = fly_mission(load_vehicle(heavy) if sc else nominal, nominal, store, m.items, m.home,
                             start_position_m=(*m.start_m, 0.0))
        s = flight.summary()
        assert s["iae"] == rec["summary"]["iae"] and s["outcome"] == rec["summary"]["outcome"]
        metrics = flightlog.flight_metrics(flight.log_array())
        assert metrics == rec["summary"]["metrics"]


def test_two_workers_and_a_killed_resumed_run_give_the_same_campaign(robust, mission, heavy, tmp_path):
    tune(mission, tmp_path / "two", *robust_args(heavy), "--workers", "2")
    assert result(tmp_path / "two") == result(robust)
    assert {k: r["fitness"] for k, r in records(tmp_path / "two").items()} == \
        {k: r["fitness"] for k, r in records(robust).items()}
    out = tmp_path / "killed"
    proc = tune(mission, out, *robust_args(heavy), "--workers", "2", wait=False)
    wait_for_trials(out, 5)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    stdout, _ = tune(mission, out, *robust_args(heavy), "--workers", "2", "--resume")
    assert result(out) == result(robust)
    other = tune(mission, out, *TUNED, "--resume", wait=False)   # another objective: not this campaign
    _, err = other.communicate(timeout=120)
    assert other.returncode == 2 and "differs from this campaign's settings" in err


def test_the_best_flight_is_refown_on_the_first_scenario_with_its_figures(robust):
    recs = records(robust)
    r = result(robust)
    means = {(i, j): (recs[(i, j, 0)]["fitness"] + recs[(i, j, 1)]["fitness"]) / 2 for i in range(3) for j in range(3)}
    i, j = min(means, key=lambda k: (means[k], k))
    best = json.loads((robust / "best" / "summary.json").read_text())
    assert best["iae"] == recs[(i, j, 0)]["summary"]["iae"]
    assert r["best_params"] == {k: v for k, v in recs[(i, j, 0)]["params"].items() if k != "POS_TILT_MAX"}
    assert np.isclose(r["scenarios"]["os4"], recs[(i, j, 0)]["fitness"], rtol=0, atol=0)
    assert (robust / "best" / "errors.png").exists() and "POS_FILT_W" not in (robust / "best.yaml").read_text()
    assert "omega_f:" in (robust / "best.yaml").read_text()
