"""The committed campaign outcomes still hold: each best.yaml, flown on the figure-8 by the
in-process loop (bit-identical to the two-process system, see tests/fc), scores exactly the
best fitness its campaign recorded. A change to dynamics, laws or executor that moves a
single bit shows up here and means the results must be re-flown."""
from __future__ import annotations

import hashlib
import json

import pytest

from fc.param_store import ParamStore
from gcs import missionfile
from harness.closed_loop import fly_mission
from quadlib import flightlog
from quadlib.config import load_yaml_mapping
from quadlib.params import gains_file_to_params
from quadlib.vehicle import load_vehicle
from tests.paths import ROOT, RESULTS as COMMITTED

RESULTS = COMMITTED / "campaigns"
CAMPAIGNS = sorted(p.name for p in RESULTS.iterdir())   # no directory: an error, never an empty list
# the fair-comparison study's protocols b and c (README Results), as far as they have been flown
STUDY = sorted(f"{d.name}/{p.name}" for d in COMMITTED.glob("campaigns-*") for p in d.iterdir()
               if (p / "result.json").exists())
# and the optimizers' comparison (README, issue 17): protocol b's parameters, another optimizer
STUDY += sorted(f"optimizers/{d.name}/{p.name}" for d in (COMMITTED / "optimizers").iterdir() if d.is_dir()
                for p in d.iterdir() if (p / "result.json").exists())


def test_the_committed_campaigns_are_all_here():
    assert len(CAMPAIGNS) == 15   # 3 controllers × 5 seeds (README Results)


def _store(controller: str, params: dict) -> ParamStore:
    store = ParamStore(controller)
    for name, value in params.items():
        assert store.set(name, value) is None
    return store


@pytest.mark.parametrize("campaign", CAMPAIGNS)
def test_committed_best_gains_reproduce_the_recorded_fitness(campaign):
    d = RESULTS / campaign
    result = json.loads((d / "result.json").read_text())
    controller = result["controller"]
    store = _store(controller, gains_file_to_params(controller, load_yaml_mapping(d / "best.yaml"), str(d)))
    mission = missionfile.load(ROOT / json.loads((d / "campaign.json").read_text())["mission"])
    v = load_vehicle()
    flight = fly_mission(v, v, store, mission.items, mission.home, start_position_m=(*mission.start_m, 0.0))
    s = flight.summary()
    assert s["completed"]
    assert s["iae"] == result["best_fitness"]
    assert s["iae"] == json.loads((d / "best" / "summary.json").read_text())["iae"]


@pytest.mark.parametrize("campaign", STUDY)
def test_each_study_campaigns_best_scores_its_recorded_fitness_on_each_of_its_scenarios(campaign):
    """The best gains (best.yaml) flown in process on each scenario vehicle the campaign
    recorded (found by its sha256 among the study's vehicle files) score, with the campaign's
    own objective, the fitness it recorded: the mean over scenarios for protocol c."""
    from gcs.objective import Objective

    d = COMMITTED / campaign
    spec = json.loads((d / "campaign.json").read_text())
    result = json.loads((d / "result.json").read_text())
    controller = result["controller"]
    objective = Objective(**{k: tuple(tuple(x) for x in v) if k == "limits" else tuple(v) if k == "weights" else v
                             for k, v in spec.get("objective", {}).items()})
    store = _store(controller, gains_file_to_params(controller, load_yaml_mapping(d / "best.yaml"), str(d)))
    mission = missionfile.load(ROOT / spec["mission"])
    nominal = load_vehicle()
    vehicles = {hashlib.sha256(f.read_bytes()).hexdigest(): f for f in (COMMITTED / "robustness" / "vehicles").iterdir()}
    scores = []
    for sc in spec.get("scenarios", [{"name": "nominal", "sha256": None}]):
        true = load_vehicle(vehicles[sc["sha256"]]) if sc["sha256"] else nominal
        flight = fly_mission(true, nominal, store, mission.items, mission.home, start_position_m=(*mission.start_m, 0.0))
        s = flight.summary()
        s["metrics"] = flightlog.flight_metrics(flight.log_array())
        scores.append(objective.score({**s, "per_axis": s["per_axis"]}))
    assert objective.combine(scores) == result["best_fitness"]
