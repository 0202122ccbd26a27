"""GIVEN the flight controller's failsafe limits set by parameter (FS_POS_ERR_MAX,
FS_TIME_MAX, FS_GCS_ACTION with FS_GCS_TIMEOUT) WHEN a flight passes one — in process (the
FC's flight core in harness.fly_mission) and on a real sitl + fc pair set by PARAM_SET —
THEN the flight ends at the instant a hand computation gives, aborted and marked diverged
(or, for a silent ground station with FS_GCS_ACTION = 1, landed where it was and disarmed),
with finite indices up to the event; a touchdown before the mission's NAV_LAND ends the
flight as landed early; and the campaign fitness is the total IAE of a completed flight
and 1000 more for one that crashed, diverged or landed early."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fc.flight import Outcome
from gcs import campaign, missionfile
from quadlib import flightlog
from quadlib import mission as M
from quadlib.flightlog import COL
from quadlib.params import BY_NAME
from quadlib.vehicle import DEFAULT_VEHICLE
from tests.fc.test_failsafe_logic import (ACCEL, HEAVY, HOP_TAKEOFF_S, LAND_SPD, PERIOD_S, grounded_indices,
                                          in_process, long_items, underground_items)
from tests.gcs.campaigns import MISSION as SMALL_FIGURE8
from tests.pairs import claimed, hop_items, pair

def fly(link, items, timeout_s=60):
    link.reset_vehicle()   # a flight aborted in the air leaves the vehicle there
    assert link.upload(items) == M.ACCEPTED
    rep = link.fly_mission(timeout_s=timeout_s)
    data, meta = flightlog.read(rep.log_path)
    return rep, data, meta


def assert_aborted_as_diverged(rep, meta, outcome: Outcome):
    assert meta["outcome"] == outcome.name and rep.outcome_text == outcome.value
    assert rep.values["DIVERGED"] == 1 and rep.values["COMPLETED"] == 0 and rep.values["CRASHED"] == 0
    assert all(math.isfinite(rep.values[k]) for k in ("IAE", "ISE", "ITAE", "ITSE"))


def assert_disarmed(link):
    assert link.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HEARTBEAT) == mav.MAV_RESULT_ACCEPTED
    hb = link.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 3)
    assert hb is not None and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


@pytest.fixture(scope="module")
def nominal(tmp_path_factory):
    """A real pair with the OS4 as it is (a module's flights share it; each restores what it sets)."""
    with claimed() as instance, pair(instance, tmp_path_factory.mktemp("logs")) as (link, _, _):
        yield link


def restore(link, *names):
    for name in names:
        link.set_param(name, BY_NAME[name].default)


def test_position_error_failsafe_on_a_real_pair_set_by_param_set(tmp_path, instance):
    heavy = tmp_path / "heavy.yaml"
    heavy.write_text(DEFAULT_VEHICLE.read_text() + "disturbances:\n  true_mass_scale: 2.1\n")
    with pair(instance, tmp_path, sim_args=("--vehicle", str(heavy))) as (link, _, _):
        assert link.set_param("FS_POS_ERR_MAX", 0.5) == 0.5
        rep, data, meta = fly(link, hop_items())
        assert_disarmed(link)
    assert_aborted_as_diverged(rep, meta, Outcome.DIVERGED_POSITION)
    assert HOP_TAKEOFF_S / 2 < data[-1, 0] <= HOP_TAKEOFF_S / 2 + PERIOD_S + 1e-9
    assert rep.values["FLIGHT_T"] == pytest.approx(data[-1, 0], rel=1e-6)
    assert rep.values["IAE"] == pytest.approx(grounded_indices(data[-1, 0])["iae"], rel=1e-4)
    assert np.array_equal(data, in_process(hop_items(), HEAVY, FS_POS_ERR_MAX=0.5).log_array())


def test_flight_time_failsafe_on_a_real_pair_set_by_param_set(nominal):
    try:
        assert nominal.set_param("FS_TIME_MAX", 3.0) == 3.0
        rep, data, meta = fly(nominal, hop_items())
        assert_disarmed(nominal)
    finally:
        restore(nominal, "FS_TIME_MAX")
    assert_aborted_as_diverged(rep, meta, Outcome.DIVERGED_TIME)
    assert 3.0 < data[-1, 0] <= 3.0 + PERIOD_S + 1e-9
    idx = flightlog.log_indices(data)["total"]
    assert rep.values["IAE"] == pytest.approx(idx["iae"], rel=1e-6)
    assert np.array_equal(data, in_process(hop_items(), FS_TIME_MAX=3.0).log_array())


def test_early_touchdown_on_a_real_pair_is_reported_and_disarms(nominal):
    rep, data, meta = fly(nominal, underground_items())
    assert meta["outcome"] == "LANDED_EARLY" and rep.outcome_text == Outcome.LANDED_EARLY.value
    assert rep.values["COMPLETED"] == 0 and rep.values["DIVERGED"] == 0 and rep.values["CRASHED"] == 0
    assert_disarmed(nominal)
    assert np.array_equal(data, in_process(underground_items()).log_array())


def land_descent_m(tau: float) -> float:
    """How far a landing has descended tau s after it began: MIS_LAND_SPD reached on a
    raised-cosine ramp of peak acceleration MIS_ACCEL (README: landing at MIS_LAND_SPD)."""
    v, a = LAND_SPD, ACCEL
    ta = math.pi * v / (2 * a)
    if tau < ta:
        return v / 2 * (tau - ta / math.pi * math.sin(math.pi * tau / ta))
    return v * ta / 2 + v * (tau - ta)


def test_ground_station_silent_with_fs_gcs_action_1_lands_where_it_was_and_disarms(nominal):
    items = long_items()
    try:
        nominal.set_param("FS_GCS_ACTION", 1)
        nominal.set_param("FS_GCS_TIMEOUT", 0.5)
        nominal.reset_vehicle()
        assert nominal.upload(items) == M.ACCEPTED
        nominal.texts.clear()
        nominal.wait_ready()
        nominal.require(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arming")
        t_last_sent = time.monotonic()
        nominal.require(mav.MAV_CMD_MISSION_START, what="mission start")
        nominal.quiet = True        # from here on the ground station sends nothing
        lost = nominal.wait(lambda m: m.get_type() == "STATUSTEXT" and "GCS link lost" in m.text, 60)
        t_lost = time.monotonic()
        rep = nominal.wait_report(60)
    finally:
        nominal.quiet = False
        restore(nominal, "FS_GCS_ACTION", "FS_GCS_TIMEOUT")
    assert lost is not None and lost.text == "GCS link lost: landing"
    assert t_lost - t_last_sent >= 0.5            # not before FS_GCS_TIMEOUT of silence
    data, meta = flightlog.read(rep.log_path)
    assert meta["outcome"] == "LANDED_EARLY" and rep.values["COMPLETED"] == 0   # the mission was not finished
    assert_disarmed(nominal)
    seq = data[:, COL["seq"]]
    k = int(np.argmax(seq == -1))                 # first row flown on the landing plan
    assert k > 0 and np.all(seq[:k] >= 0) and np.all(seq[k:] == -1)
    e = k - 1                                     # the last reference of the mission: where it was
    xe, ye, ze = data[e, COL["xd_m"]], data[e, COL["yd_m"]], data[e, COL["zd_m"]]
    assert xe < 200.0 and seq[e] < len(items) - 1  # mid-mission, far from the mission's own landing at x = 203
    tau = np.round((data[e:, 0] - data[e, 0]) * 1e6) * 1e-6   # whole microseconds, as the FC stamps them
    assert np.all(data[e:, COL["xd_m"]] == xe) and np.all(data[e:, COL["yd_m"]] == ye)
    assert np.allclose(data[e:, COL["zd_m"]], [ze - land_descent_m(t) for t in tau], atol=1e-9, rtol=0)
    # touchdown where it was, when the descent at MIS_LAND_SPD reaches the ground
    assert data[-1, COL["z_m"]] == 0.0
    # (within the outer loop's tracking: at 1 m/s it lags the reference, then stops on it)
    assert math.hypot(data[-1, COL["x_m"]] - xe, data[-1, COL["y_m"]] - ye) < 0.5
    t_ground = ze / LAND_SPD + math.pi * LAND_SPD / (2 * ACCEL) / 2
    assert tau[-1] == pytest.approx(t_ground, abs=0.1)


def test_a_real_failing_trial_scores_1000_more_than_its_iae(tmp_path):
    """One campaign trial (gcs.campaign.Worker: its own pair, gains by PARAM_SET, reset,
    fly) with a pitch loop far too stiff and undamped."""
    path = tmp_path / "small8.yaml"
    path.write_text(SMALL_FIGURE8)
    mission = missionfile.load(path)
    gains = {"PID_PITCH_P": 100.0, "PID_PITCH_D": 0.0}
    w = campaign.Worker(0, "pid", mission, tmp_path / "logs")
    try:
        summary = w.fly(gains, 60.0)
    finally:
        w.stop()
    assert summary["outcome"] == "DIVERGED_TILT" and summary["diverged"] and not summary["completed"]
    f = in_process(mission.items, controller="pid", start=(*mission.start_m, 0.0), home=mission.home,
                   FS_TIME_MAX=campaign.CAMPAIGN_FS_TIME_MAX_S, **gains)
    assert f.outcome is Outcome.DIVERGED_TILT
    iae = f.summary()["iae"]
    assert summary["iae"] == iae and campaign.fitness(summary) == 1000.0 + iae
