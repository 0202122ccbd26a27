"""The committed campaign outcomes still hold: each best.yaml, flown on the figure-8 by the
in-process loop (bit-identical to the two-process system, see tests/fc), scores exactly the
best fitness its campaign recorded. A change to dynamics, laws or executor that moves a
single bit shows up here and means the results must be re-flown."""
from __future__ import annotations

import json

import pytest

from fc.param_store import ParamStore
from gcs import missionfile
from harness.closed_loop import fly_mission
from quadlib.config import load_yaml_mapping
from quadlib.params import gains_file_to_params
from quadlib.vehicle import load_vehicle
from tests.paths import ROOT, RESULTS as COMMITTED

RESULTS = COMMITTED / "campaigns"
CAMPAIGNS = sorted(p.name for p in RESULTS.iterdir())   # no directory: an error, never an empty list


def test_the_committed_campaigns_are_all_here():
    assert len(CAMPAIGNS) == 15   # 3 controllers × 5 seeds (README Results)


@pytest.mark.parametrize("campaign", CAMPAIGNS)
def test_committed_best_gains_reproduce_the_recorded_fitness(campaign):
    d = RESULTS / campaign
    result = json.loads((d / "result.json").read_text())
    controller = result["controller"]
    store = ParamStore(controller)
    for name, value in gains_file_to_params(controller, load_yaml_mapping(d / "best.yaml"), str(d)).items():
        assert store.set(name, value) is None
    mission = missionfile.load(ROOT / json.loads((d / "campaign.json").read_text())["mission"])
    v = load_vehicle()
    flight = fly_mission(v, v, store, mission.items, mission.home, start_position_m=(*mission.start_m, 0.0))
    s = flight.summary()
    assert s["completed"]
    assert s["iae"] == result["best_fitness"]
    assert s["iae"] == json.loads((d / "best" / "summary.json").read_text())["iae"]
