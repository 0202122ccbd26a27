"""GIVEN the flight controller's failsafe limits (FS_POS_ERR_MAX, FS_TIME_MAX) and its
flight core in process (harness.fly_mission, no sockets) WHEN a flight passes one THEN it
ends at the instant a hand computation gives, aborted and marked diverged, with finite
indices up to the event (checked against scipy's quad); a touchdown before the mission's
NAV_LAND ends it as landed early; and the campaign fitness is the total IAE of a completed
flight and 1000 more for one that crashed, diverged or landed early. The same limits on a
real pair, set by PARAM_SET: tests/fc/test_failsafes.py."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from fc.control import ControlModel
from fc.executor import hold_plan
from fc.flight import Flight, Outcome
from fc.param_store import ParamStore
from gcs import campaign
from harness.closed_loop import fly_mission
from quadlib import mission as M
from quadlib.flightlog import COL
from quadlib.simlink import VehicleSample, f32
from quadlib.vehicle import Disturbances, load_vehicle
from tests.missions import hop_items

VEHICLE = load_vehicle()


PERIOD_S = 0.004                 # 250 Hz, the default control rate


TAKEOFF_M, TAKEOFF_SPD = 1.0, 0.5          # hop_items() climbs 1 m at MIS_TAKEOFF_SPD's default


HOP_TAKEOFF_S = TAKEOFF_M / TAKEOFF_SPD    # README: takeoff on a minimum-jerk profile, Δz / MIS_TAKEOFF_SPD


HEAVY = VEHICLE.replace(disturbances=Disturbances(true_mass_scale=2.1))


LAND_SPD, ACCEL = f32(0.4), f32(1.0)   # MIS_LAND_SPD, MIS_ACCEL defaults, float32 as the FC holds them


def in_process(items, vehicle=VEHICLE, controller="smc", start=(3.0, 0.0, 0.0), home=M.Home(), **params):
    store = ParamStore(controller)
    for k, v in params.items():
        assert store.set(k, v) is None
    return fly_mission(vehicle, VEHICLE, store, items, home, start_position_m=start)


def min_jerk_z(t: float) -> float:
    """Takeoff reference height (m) t seconds into hop_items(): 10u³ − 15u⁴ + 6u⁵ of 1 m."""
    u = min(max(t / HOP_TAKEOFF_S, 0.0), 1.0)
    return TAKEOFF_M * (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5)


def grounded_indices(t_end: float) -> dict:
    """IAE, ISE, ITAE, ITSE of a vehicle that stays on the ground while the takeoff
    reference rises: the error is the reference height itself (x, y errors are zero)."""
    return {"iae": quad(min_jerk_z, 0, t_end)[0], "ise": quad(lambda t: min_jerk_z(t) ** 2, 0, t_end)[0],
            "itae": quad(lambda t: t * min_jerk_z(t), 0, t_end)[0],
            "itse": quad(lambda t: t * min_jerk_z(t) ** 2, 0, t_end)[0]}


def underground_items() -> list[M.Item]:
    """Up to 1 m, then a waypoint half a metre below the ground: it touches down on the way."""
    return [M.Item(M.NAV_TAKEOFF, M.FRAME_LOCAL_ENU, z=1.0),
            M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=4.0, y=0.0, z=-0.5),
            M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=4.0, y=0.0, z=0.0)]


def long_items() -> list[M.Item]:
    """Up to 1 m and 200 m East at 1 m/s: over three minutes of simulated flight."""
    return [M.Item(M.NAV_TAKEOFF, M.FRAME_LOCAL_ENU, z=1.0),
            M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=203.0, y=0.0, z=1.0),
            M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=203.0, y=0.0, z=0.0)]


def pos_error(data) -> np.ndarray:
    return np.linalg.norm(data[:, [COL["x_m"], COL["y_m"], COL["z_m"]]]
                          - data[:, [COL["xd_m"], COL["yd_m"], COL["zd_m"]]], axis=1)


def test_position_error_past_fs_pos_err_max_aborts_as_diverged_at_the_hand_computed_instant():
    """The grounded vehicle's error is the takeoff reference's height: it passes 0.5 m at
    half the takeoff, t = 1 s (the quintic is symmetric), so the flight ends on the first
    period after it, t = 1.004 s."""
    f = in_process(hop_items(), HEAVY, FS_POS_ERR_MAX=0.5)
    data = f.log_array()
    assert f.outcome is Outcome.DIVERGED_POSITION
    assert HOP_TAKEOFF_S / 2 < data[-1, 0] <= HOP_TAKEOFF_S / 2 + PERIOD_S + 1e-9
    err = pos_error(data)
    assert err[-1] > 0.5 and np.all(err[:-1] <= 0.5)
    assert np.all(data[:, COL["z_m"]] == 0.0) and np.all(data[:, COL["x_m"]] == 3.0)   # never left the ground
    s = f.summary(data)
    assert s["diverged"] and not s["completed"] and not s["crashed"]
    want = grounded_indices(data[-1, 0])
    for k in ("iae", "ise", "itae", "itse"):
        assert math.isfinite(s[k]) and s[k] == pytest.approx(want[k], rel=1e-4)
        assert s["per_axis"]["x"][k] == 0.0 and s["per_axis"]["y"][k] == 0.0


def test_flight_past_fs_time_max_aborts_as_diverged_within_one_control_period():
    f = in_process(hop_items(), FS_TIME_MAX=3.0)   # the hop lasts about 7 s
    data = f.log_array()
    assert f.outcome is Outcome.DIVERGED_TIME
    assert 3.0 < data[-1, 0] <= 3.0 + PERIOD_S + 1e-9
    assert data[-1, COL["z_m"]] > 0.5                 # aborted in the air, not landed
    s = f.summary(data)
    assert s["diverged"] and not s["completed"]
    assert all(math.isfinite(s[k]) and s[k] > 0 for k in ("iae", "ise", "itae", "itse"))


def test_touchdown_before_the_missions_landing_ends_the_flight_as_landed_early():
    f = in_process(underground_items())
    data = f.log_array()
    assert f.outcome is Outcome.LANDED_EARLY
    assert data[-1, COL["z_m"]] == 0.0 and data[:, COL["z_m"]].max() > 0.9      # up, then down on the ground
    assert data[-1, COL["seq"]] == 1              # still flying the waypoint, not the NAV_LAND (seq 2)
    s = f.summary(data)
    assert not s["completed"] and not s["crashed"] and not s["diverged"]
    assert all(math.isfinite(s[k]) for k in ("iae", "ise", "itae", "itse"))


FRAGILE = VEHICLE.replace(crash_speed_m_s=0.1)     # the 0.4 m/s landing breaks it


FLIGHTS = {   # one in-process flight ending each way
    Outcome.COMPLETED: lambda: in_process(hop_items()),
    Outcome.CRASHED: lambda: in_process(hop_items(), FRAGILE),
    Outcome.DIVERGED_TILT: lambda: in_process(hop_items(), controller="pid", PID_PITCH_P=100.0, PID_PITCH_D=0.0),
    Outcome.DIVERGED_POSITION: lambda: in_process(hop_items(), HEAVY, FS_POS_ERR_MAX=0.5),
    Outcome.DIVERGED_TIME: lambda: in_process(hop_items(), FS_TIME_MAX=3.0),
    Outcome.LANDED_EARLY: lambda: in_process(underground_items()),
}


@pytest.mark.parametrize("outcome", list(FLIGHTS), ids=lambda o: o.name)
def test_fitness_is_the_total_iae_plus_1000_unless_the_flight_completed(outcome):
    f = FLIGHTS[outcome]()
    assert f.outcome is outcome
    s = f.summary()
    iae = sum(s["per_axis"][a]["iae"] for a in "xyz")
    assert math.isfinite(iae) and iae > 0
    want = iae if outcome is Outcome.COMPLETED else 1000.0 + iae
    assert campaign.fitness(s) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("phi, theta", [(0.0, 1.25), (1.25, 0.0), (0.95, 0.95), (0.8, 0.0), (0.0, -1.15)])
def test_the_tilt_failsafe_is_the_angle_between_body_z_and_up(phi, theta):
    """tilt = acos(cos φ cos θ), the angle of body z from the vertical, against FS_TILT_MAX
    = 1.2 rad: pitch counts as much as roll, and both together more than either alone
    (0.95 and 0.95 make 1.2256 rad)."""
    store = ParamStore("smc")
    f = Flight(store.make_controller(ControlModel.from_params(VEHICLE), PERIOD_S), hold_plan((0.0, 0.0, 2.0)),
               store.limits(), 0)
    airborne = VehicleSample(0, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False, False)
    x = (phi, 0.0, theta, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    outcome = f._judge(airborne, 0.1, x, (0.0, 0.0, 2.0), None)
    tilt = {(0.0, 1.25): 1.25, (1.25, 0.0): 1.25, (0.95, 0.95): 1.2256, (0.8, 0.0): 0.8, (0.0, -1.15): 1.15}[(phi, theta)]
    assert math.acos(math.cos(phi) * math.cos(theta)) == pytest.approx(tilt, abs=1e-4)   # by hand
    assert outcome is (Outcome.DIVERGED_TILT if tilt > 1.2 else None)


@pytest.mark.parametrize("limit_ulps, diverges", [(0, False), (-1, True)])
def test_the_position_failsafe_is_decided_with_math_dist_where_the_plain_formula_rounds_differently(limit_ulps,
                                                                                                   diverges):
    """GIVEN a position error where math.dist (the correctly rounded norm the judge always
    used) and sqrt(dx² + dy² + dz²) (what compiled code computes) differ by one ulp WHEN
    FS_POS_ERR_MAX is math.dist's value (or one ulp below it) THEN the flight goes on (or
    diverges) as math.dist says, on the readable judge and the compiled step alike."""
    import dataclasses

    from fc import compiled_step as kernel

    p, q = (0.7111327441846864, 1.441513625343143, 5.28745506508756), (0.08432179134791795, -0.8257013588288071,
                                                                       2.6437350257296615)
    d = math.dist(p, q)
    assert math.sqrt(sum((a - b) ** 2 for a, b in zip(p, q))) == math.nextafter(d, math.inf)   # one ulp above
    limit = d
    for _ in range(-limit_ulps):
        limit = math.nextafter(limit, 0.0)
    store = ParamStore("smc")
    f = Flight(store.make_controller(ControlModel.from_params(VEHICLE), PERIOD_S), hold_plan(q),
               dataclasses.replace(store.limits(), pos_err_max_m=limit), 0)
    airborne = VehicleSample(0, (p[1], p[0], -p[2]), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False,
                             False)
    x = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, p[2], 0.0, p[0], 0.0, p[1], 0.0)
    assert f._judge(airborne, 0.1, x, q, None) is (Outcome.DIVERGED_POSITION if diverges else None)
    f.step(airborne)                                   # the compiled step: the state, the hold at q
    assert kernel.COMPILED and f.outcome is (Outcome.DIVERGED_POSITION if diverges else None)
