"""GIVEN a vehicle that lifts off and settles back before it has risen TAKEOFF_CLEARANCE_M
(a hop: thrust just above the weight, a noisy state) THEN the takeoff goes on — it is not a
landing — while a touchdown after it has risen that far, or in any other leg, still ends
the flight; and a heavy, windy, noisy vehicle that used to end its figure-8 at lift-off as
"landed early" flies it."""
from __future__ import annotations

import pytest

from fc.control import ControlModel
from fc.executor import hold_plan, takeoff_plan
from fc.flight import Flight, Outcome
from fc.lockstep import TAKEOFF_CLEARANCE_M
from fc.param_store import ParamStore
from gcs import missionfile, reproduce
from harness.closed_loop import fly_mission
from quadlib.simlink import VehicleSample
from quadlib.vehicle import load_vehicle
from tests.paths import FIGURE8


def sample(t_s: float, up_m: float, landed: bool) -> VehicleSample:
    """On the spot at (3, 0), up_m above the ground (NED: z = −up), level, at rest."""
    return VehicleSample(time_usec=round(t_s * 1e6), pos_ned_m=(0.0, 3.0, -up_m), vel_ned_m_s=(0.0, 0.0, 0.0),
                         q_ned_frd=(1.0, 0.0, 0.0, 0.0), rates_frd_rad_s=(0.0, 0.0, 0.0), landed=landed,
                         crashed=False)


def flight(plan) -> Flight:
    store = ParamStore("pid")
    return Flight(store.make_controller(ControlModel.from_params(load_vehicle()), 0.004), plan, store.limits(), 0)


@pytest.mark.parametrize("risen, ends", [(TAKEOFF_CLEARANCE_M * 0.8, False), (TAKEOFF_CLEARANCE_M * 1.2, True)])
def test_a_touchdown_in_the_takeoff_is_a_hop_below_the_clearance_and_a_landing_above(risen, ends):
    f = flight(takeoff_plan((3.0, 0.0, 0.0), 2.0, ParamStore("pid").speeds()))
    for k, (up, landed) in enumerate([(0.0, True), (0.005, False), (risen, False), (0.0, True), (0.0, True)]):
        f.step(sample(0.004 * k, up, landed))
        if f.outcome is not None:
            break
    assert (f.outcome is Outcome.LANDED_EARLY) == ends
    if not ends:   # and it may lift off again and land for good once it has risen
        for k, (up, landed) in enumerate([(0.01, False), (0.3, False), (0.0, True)], start=5):
            f.step(sample(0.004 * k, up, landed))
        assert f.outcome is Outcome.LANDED_EARLY


def test_a_touchdown_in_another_leg_ends_the_flight_however_low():
    f = flight(hold_plan((3.0, 0.0, 0.01)))
    for k, (up, landed) in enumerate([(0.0, True), (0.01, False), (0.0, True)]):
        f.step(sample(0.004 * k, up, landed))
    assert f.outcome is Outcome.LANDED_EARLY


def test_the_heavy_windy_noisy_vehicle_flies_its_figure8_instead_of_ending_at_lift_off(tmp_path):
    slug, _, dist = reproduce.COMBINED
    true = load_vehicle(reproduce.scenario_vehicle(tmp_path, slug, dist))
    m = missionfile.load(FIGURE8)
    nominal = load_vehicle()
    f = fly_mission(true, nominal, ParamStore("backstepping"), m.items, m.home, start_position_m=(*m.start_m, 0.0))
    s = f.summary()
    assert s["outcome"] == "COMPLETED" and s["flight_time_s"] > 25.0   # it ended at 0.012 s as LANDED_EARLY
