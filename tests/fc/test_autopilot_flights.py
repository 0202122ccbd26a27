"""GIVEN a real sitl + fc pair WHEN missions are flown over MAVLink THEN they end on
touchdown with finite indices, repeat bit for bit (after reset, under 5 % loss, against
the in-process harness), and every failsafe ends the flight with the right flag."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fc.control import load_gains
from fc.param_store import ParamStore
from harness.closed_loop import fly_mission
from quadlib import flightlog
from quadlib import mission as M
from quadlib.simlink import f32
from quadlib.vehicle import DEFAULT_VEHICLE, load_vehicle
from tests.pairs import figure8_items, hop_items, pair

VEHICLE = load_vehicle()


def in_process(items, controller="smc", **params):
    store = ParamStore(controller)
    for k, v in params.items():
        assert store.set(k, v) is None
    return np.array(fly_mission(VEHICLE, VEHICLE, store, items, M.Home()).rows)


def fly(link, items, timeout_s=120):
    assert link.upload(items) == M.ACCEPTED
    rep = link.fly_mission(timeout_s=timeout_s)
    data, meta = flightlog.read(rep.log_path)
    return rep, data, meta


def test_figure8_mission_lands_disarms_and_repeats_bit_for_bit(tmp_path, instance):
    with pair(instance, tmp_path) as (link, _, _):
        rep, data, meta = fly(link, figure8_items())
        assert rep.outcome_text == "landed at the end of the mission" and meta["outcome"] == "COMPLETED"
        hb = link.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 3)
        assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
        idx = flightlog.log_indices(data)["total"]
        for k in ("iae", "ise", "itae", "itse"):
            assert math.isfinite(idx[k]) and rep.values[k.upper()] == pytest.approx(idx[k], rel=1e-6)
        assert 27.0 < data[-1, 0] < 33.0                 # about 30 s, as in the paper
        assert rep.values["FLIGHT_T"] == pytest.approx(data[-1, 0], rel=1e-6)
        assert np.array_equal(data, in_process(figure8_items()))
        link.reset_vehicle()
        rep2, data2, _ = fly(link, figure8_items())
        assert np.array_equal(data, data2) and rep2.log_path != rep.log_path


@pytest.mark.parametrize("pin", [(), ("--cpu", "0")], ids=["spinning", "pinned-blocking"])
def test_five_percent_loss_on_the_simulator_link_changes_no_bit(tmp_path, instance, pin):
    with pair(instance, tmp_path, sim_args=("--loss", "0.05", "--loss-seed", "9", "--resend-ms", "3", *pin),
              fc_args=pin) as (link, sim, _):
        _, data, _ = fly(link, hop_items())
    assert np.array_equal(data, in_process(hop_items()))


def test_simulator_link_lost_cuts_motors_and_disarms(tmp_path, instance):
    # paced to real time, so the simulator dies mid-flight however fast the lockstep loop is
    with pair(instance, tmp_path, fc_args=(), sim_args=("--speedup", "1")) as (link, sim, _):
        link.set_param("FS_SIM_TIMEOUT", 0.5)
        assert link.upload(figure8_items()) == M.ACCEPTED
        link.require(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arming")
        link.require(mav.MAV_CMD_MISSION_START, what="mission start")
        time.sleep(0.5)
        sim.kill()
        t_kill = time.monotonic()
        rep = link.wait_report(10)
        assert rep.outcome_text == "aborted: simulator link lost"
        assert time.monotonic() - t_kill < 3
        assert rep.values["COMPLETED"] == 0 and math.isfinite(rep.values["IAE"])
        assert link.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_DENIED


def test_crash_reported_by_the_simulator_disarms_and_flags_the_flight(tmp_path, instance):
    fragile = tmp_path / "fragile.yaml"  # a landing at MIS_LAND_SPD = 0.4 m/s breaks it
    fragile.write_text(DEFAULT_VEHICLE.read_text().replace("crash_speed_m_s: 2.0", "crash_speed_m_s: 0.1"))
    with pair(instance, tmp_path, sim_args=("--vehicle", str(fragile))) as (link, _, _):
        rep, data, meta = fly(link, hop_items())
        assert meta["outcome"] == "CRASHED" and rep.values["CRASHED"] == 1 and rep.values["COMPLETED"] == 0
        assert math.isfinite(rep.values["IAE"]) and rep.values["IAE"] > 0
        assert link.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_DENIED
        assert any("crashed" in t for t in link.texts)
        link.reset_vehicle()
        assert link.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED


def test_divergence_aborts_the_flight_with_finite_indices(tmp_path, instance):
    with pair(instance, tmp_path, fc_args=("--controller", "pid")) as (link, _, _):
        link.set_param("PID_PITCH_P", 100.0)   # no damping, far too stiff: unstable
        link.set_param("PID_PITCH_D", 0.0)
        rep, data, meta = fly(link, hop_items())
    assert meta["outcome"] == "DIVERGED_TILT" and rep.values["DIVERGED"] == 1
    assert math.isfinite(rep.values["IAE"]) and data.shape[0] > 100
    assert np.array_equal(data, in_process(hop_items(), "pid", PID_PITCH_P=100.0, PID_PITCH_D=0.0))


def test_ground_station_lost_mid_mission_lets_the_mission_continue(tmp_path, instance):
    # paced to 5x real time (about 6 s of wall time in flight), so the 0.5 s GCS timeout
    # expires mid-mission however fast the lockstep loop is
    with pair(instance, tmp_path, sim_args=("--speedup", "5")) as (link, _, _):
        link.set_param("FS_GCS_TIMEOUT", 0.5)
        assert link.upload(figure8_items()) == M.ACCEPTED
        link.require(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arming")
        link.require(mav.MAV_CMD_MISSION_START, what="mission start")
        link.quiet = True   # no more heartbeats or commands from us
        rep = link.wait_report(120)
        assert any("GCS link lost: mission continues" in t for t in link.texts)
        assert rep.outcome_text == "landed at the end of the mission"


def test_ctrl_type_switches_the_law_for_the_next_flight_without_a_restart(tmp_path, instance):
    with pair(instance, tmp_path) as (link, _, _):
        _, _, meta = fly(link, hop_items())
        assert meta["controller"] == "smc"
        link.set_param("CTRL_TYPE", 1)
        link.reset_vehicle()
        _, data, meta = fly(link, hop_items())
        # a POS_* set right after a switch is the one set, not the switch's announcement of it
        link.set_param("CTRL_TYPE", 0)
        assert link.set_param("POS_KP", 3.0) == 3.0 and link.params()["POS_KP"] == 3.0
    assert meta["controller"] == "backstepping"
    assert meta["gains"]["alpha1"] == f32(load_gains("backstepping").alpha1)   # the shipped default
    own = load_gains("backstepping").outer_loop                                 # and its own outer loop
    assert (meta["gains"]["outer_loop"]["kp"], meta["gains"]["outer_loop"]["omega_f"]) == (f32(own.kp), f32(own.omega_f))
    assert own.kp != load_gains("smc").outer_loop.kp
    assert np.array_equal(data, in_process(hop_items(), "backstepping"))
