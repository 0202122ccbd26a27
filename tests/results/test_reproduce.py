"""The committed Results section holds together: its tables are the ones ``gcs reproduce``
wrote, its mean ± std are those of the committed best flights (recomputed here with the
standard library), the flight controller's default gains are the best campaign's, the
robustness vehicles load with their disturbances, and ``gcs reproduce --check`` re-flies
PID's seed-0 best gains on two real processes and gets the table's row to the last bit."""
from __future__ import annotations

import json
import statistics
import subprocess
import sys

import pytest

from gcs import reproduce
from quadlib.config import load_yaml_mapping
from quadlib.indices import INDEX_NAMES
from quadlib.params import CONTROLLERS
from quadlib.simlink import f32
from quadlib.vehicle import load_vehicle
from tests.paths import README, RESULTS, ROOT


@pytest.fixture(scope="module")
def res() -> dict:
    return json.loads((RESULTS / "results.json").read_text())


def test_readme_results_tables_are_the_committed_ones():
    readme = README.read_text()
    table_lines = [ln for ln in (RESULTS / "results.md").read_text().splitlines() if ln.startswith("|")]
    assert len(table_lines) > 40
    missing = [ln for ln in table_lines if ln not in readme]
    assert not missing, f"README lacks {len(missing)} table lines, e.g. {missing[0]}"


def test_mean_and_std_are_those_of_the_committed_best_flights(res):
    for c in CONTROLLERS:
        flights = [json.loads((RESULTS / "campaigns" / f"{c}-seed{s}" / "best" / "summary.json").read_text())
                   for s in reproduce.SEEDS]
        for axis in reproduce.AXES:
            for k in INDEX_NAMES:
                values = [f["per_axis"][axis][k] for f in flights]
                mean, std = res["mean_std"][c][axis][k]
                assert mean == pytest.approx(statistics.fmean(values), rel=1e-12, abs=1e-300)
                assert std == pytest.approx(statistics.stdev(values), rel=1e-9, abs=1e-15)
        assert res["seed0"][c] == flights[0]["per_axis"]
        best = min(range(len(flights)), key=lambda s: (flights[s]["iae"], s))
        assert res["best_seed"][c] == reproduce.SEEDS[best]


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_flight_controller_defaults_are_the_shipped_campaigns_gains(res, controller):
    """fc/gains/ is what ``gcs reproduce`` wrote to results/gains/, byte for byte, and holds
    the best gains of the campaign results.json ships: (c)'s, on all five seeds."""
    shipped = res["shipped"][controller]
    assert shipped["protocol"] == "c" and res["study"]["protocols"]["c"]["seeds"] == list(reproduce.SEEDS)
    default = ROOT / "fc" / "gains" / f"{controller}.yaml"
    assert default.read_bytes() == (RESULTS / "gains" / f"{controller}.yaml").read_bytes()
    best = load_yaml_mapping(RESULTS / "campaigns-c" / f"{controller}-seed{shipped['seed']}" / "best.yaml")
    assert load_yaml_mapping(default) == {k: v for k, v in best.items() if k != "controller"}


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_protocol_a_study_flights_fly_eq_42s_outer_loop_and_the_committed_ones_are_those(res, controller):
    """(a)'s best flights name only kp and kd of the outer loop: the study takes the rest from
    eq 42 (not from fc/gains, now (c)'s), and the committed study flights flew exactly that."""
    gains = reproduce._study_gains(RESULTS, controller, res["best_seed"][controller], "a")
    assert {k: gains[k] for k in reproduce.PAPER_OUTER_LOOP} == \
        {"POS_KP": 2.0, "POS_KD": 1.0, "POS_FILT_W": 30.0, "POS_TILT_MAX": f32(0.5), "POS_REF_MODE": 0.0}
    assert reproduce._flown_with(RESULTS / "study" / "a" / f"{controller}-nominal", gains)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_shipped_seed_is_the_best_whose_gains_complete_every_scenario(res, controller):
    """Read from the committed flights: the seed results/gains/ holds completed all six
    scenarios and the analytic-reference flight, and every seed of lower fitness failed at
    least one of them, as its summary says."""
    shipped = res["shipped"][controller]
    if shipped["protocol"] == "a":
        assert shipped["seed"] == res["best_seed"][controller]
        return
    p = shipped["protocol"]
    seeds = sorted(res["study"]["protocols"][p]["seeds"],
                   key=lambda s: (json.loads((RESULTS / f"campaigns-{p}" / f"{controller}-seed{s}" / "result.json")
                                             .read_text())["best_fitness"], s))
    best = seeds[0]
    for s in seeds[:seeds.index(shipped["seed"]) + 1]:
        gains = json.loads((RESULTS / f"campaigns-{p}" / f"{controller}-seed{s}" / "best" / "summary.json")
                           .read_text())["gains"]
        completed = []
        slugs = [slug for slug, _, _ in reproduce.STUDY_SCENARIOS] + ["analytic"]
        for slug in slugs:
            d = RESULTS / "study" / p / (f"{controller}-{slug}" if s == best else f"candidates/{controller}-seed{s}-{slug}")
            flown = json.loads((d / "summary.json").read_text())
            want = {**gains, "POS_REF_MODE": 1.0 if slug == "analytic" else 0.0}
            assert all(flown["gains"][k] == v for k, v in want.items()), d   # flown with that seed's gains
            completed.append(flown["completed"])
        assert all(completed) == (s == shipped["seed"]), (s, completed)
        if s != shipped["seed"]:
            assert [slug for slug, ok in zip(slugs, completed) if not ok] == \
                next(f for q, f in shipped["passed_over"] if q == s)


def test_robustness_vehicles_load_with_their_disturbances(tmp_path):
    for slug, _, dist in reproduce.SCENARIOS:
        v = load_vehicle(reproduce.scenario_vehicle(tmp_path, slug, dist))
        for key, value in dist.items():
            assert getattr(v.disturbances, key) == (tuple(value) if isinstance(value, list) else value)
        assert v.disturbances.active == bool(dist)


def test_check_refies_pid_seed0_over_mavlink_and_the_row_holds(tmp_path):
    r = subprocess.run([sys.executable, "-m", "gcs", "reproduce", "--check", "--controllers", "pid"],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "the committed seed-0 rows hold" in r.stdout


def test_one_command_recreates_tables_figures_and_gains_and_a_rerun_keeps_finished_work(tmp_path):
    """GIVEN a tiny PSO (2 particles x 1 iteration), one controller, two seeds WHEN
    ``gcs reproduce`` runs from nothing THEN it writes campaigns, robustness flights, tables,
    figures and a gains file; run again, it flies nothing and writes the same numbers."""
    out = tmp_path / "r"
    cmd = [sys.executable, "-m", "gcs", "reproduce", "--out", str(out), "--controllers", "pid", "--seeds", "0,1",
           "--particles", "2", "--iterations", "1", "--workers", "2", "--protocols", "a"]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    for f in ("results.md", "results.json", "gains/pid.yaml", "figures/path3d.png", "figures/errors.png",
              "figures/indices.png", "figures/convergence.png", "figures/indices_mean_std.png",
              "campaigns/pid-seed1/best.yaml", "robustness/pid-wind/summary.json",
              "robustness/vehicles/os4-noise.yaml"):
        assert (out / f).exists(), f
    r = json.loads((out / "results.json").read_text())
    assert set(r["robustness"]["pid"]) == {slug for slug, _, _ in reproduce.SCENARIOS}
    assert r["robustness"]["pid"]["nominal"]["iae"] == min(r["best_fitness"]["pid"].values())
    assert r["outer_loop"]["pid"]["2/1"]["iae"] == r["robustness"]["pid"]["nominal"]["iae"]   # the paper's loop
    assert len(r["outer_loop"]["pid"]) == len(reproduce.OUTER_LOOPS)
    # protocol a flies eq 42's outer loop, pinned: not the shipped gains' own (tuned by c)
    flown = json.loads((out / "campaigns" / "pid-seed0" / "best" / "summary.json").read_text())["gains"]
    assert {k: flown[k] for k in reproduce.PAPER_OUTER_LOOP} == \
        {"POS_KP": 2.0, "POS_KD": 1.0, "POS_FILT_W": 30.0, "POS_TILT_MAX": f32(0.5), "POS_REF_MODE": 0.0}
    assert load_yaml_mapping(ROOT / "fc" / "gains" / "pid.yaml")["outer_loop"]["kp"] != 2.0
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0
    assert not any(f"[{step}" in again.stderr for step in ("campaign", "robustness", "outer loop", "study"))
    assert json.loads((out / "results.json").read_text()) == r
