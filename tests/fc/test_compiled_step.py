"""GIVEN the compiled control step (fc.compiled_step) and the plain modules it transcribes
THEN they give the same bits: on random states, references, memories and gains (tilts
near the limits, saturated rotors, wrapped yaw), on whole figure-8 missions of all three
laws, and on the fault path for non-finite input."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest

import fc.flight as flight_module
from fc.control import ControlModel, Controller, Reference, load_gains
from fc.control.controller import Memory
from fc.control.gains import PIDGains, SMCGains, BacksteppingGains
from fc.param_store import ParamStore
from fc.step import control_step, control_step_plain
from gcs import missionfile
from harness.closed_loop import fly_mission
from quadlib import frames
from quadlib.simlink import VehicleSample, f32s
from quadlib.vehicle import load_vehicle
from tests.fc import HAND_TUNED

VEHICLE = load_vehicle()
MODEL = ControlModel.from_params(VEHICLE)
LAWS = ("pid", "backstepping", "smc")
GAIN_TYPES = {"pid": PIDGains, "backstepping": BacksteppingGains, "smc": SMCGains}


def bits(values) -> tuple:
    """Each float as its 64-bit pattern: equal bits, not merely equal values (−0.0 ≠ 0.0)."""
    return tuple(struct.unpack("<Q", struct.pack("<d", v))[0] for v in values)


def random_gains(law, rng):
    base = load_gains(law, HAND_TUNED / f"{law}.yaml")
    fields = {k: v * rng.uniform(0.2, 3.0) for k, v in vars(base).items() if k != "outer_loop"}
    if law == "pid":
        fields["N"] = base.N
    return GAIN_TYPES[law](**fields, outer_loop=base.outer_loop)


def random_case(rng):
    euler = (rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-4, 4))
    q = frames.quat_enu_flu_to_ned_frd(*frames.quat_from_euler_zyx(*euler))
    s = VehicleSample(0, tuple(f32s(rng.normal(0, 3, 3))), tuple(f32s(rng.normal(0, 2, 3))), tuple(f32s(q)),
                      tuple(f32s(rng.normal(0, 2, 3))), False, False)
    ref = Reference(tuple(rng.normal(0, 3, 3)), tuple(rng.normal(0, 1, 3)), tuple(rng.normal(0, 2, 3)),
                    rng.uniform(-4, 4), rng.normal(0, 0.5), rng.normal(0, 0.5))
    last = tuple(f32s(rng.uniform(0, 1, 4)))
    return s, ref, last


def assert_same(a, b):
    assert bits(a.controls) == bits(b.controls)
    assert bits(a.output.U) == bits(b.output.U)
    assert bits(a.state.x) == bits(b.state.x) and bits([a.state.Omega_rad_s]) == bits([b.state.Omega_rad_s])
    assert bits(a.output.memory.filt) == bits(b.output.memory.filt)
    la, lb = a.output.memory.law, b.output.memory.law
    assert (la is None and lb is None) or bits(la) == bits(lb)
    assert a.output.fault == b.output.fault


@pytest.mark.parametrize("law", LAWS)
def test_compiled_step_equals_the_plain_one_bit_for_bit_on_random_inputs(law):
    rng = np.random.default_rng(11)
    saturated = 0
    for n in range(600):
        c = Controller(law, random_gains(law, rng), MODEL, 0.004)
        s, ref, last = random_case(rng)
        mem = Memory()
        for _ in range(3):   # first step (no memory), then with the memory each path returned
            a = control_step(c, s, ref, mem, last)
            b = control_step_plain(c, s, ref, mem, last)
            assert_same(a, b)
            mem, last = a.output.memory, a.controls
            saturated += any(v in (0.0, 1.0) for v in a.controls)
    assert saturated > 100, "the cases must reach the mixer's saturation branches"


@pytest.mark.parametrize("law", LAWS)
def test_non_finite_input_gets_the_plain_fault_output(law):
    c = Controller(law, load_gains(law, HAND_TUNED / f"{law}.yaml"), MODEL, 0.004)
    s = VehicleSample(0, (0.0, math.nan, -2.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False, False)
    a = control_step(c, s, Reference(pos_m=(0, 0, 2)), Memory())
    assert a.output.fault == "state is not finite"
    ok = VehicleSample(0, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False, False)
    b = control_step(c, ok, Reference(pos_m=(0, math.inf, 2)), Memory())
    assert b.output.fault == "reference is not finite"


@pytest.mark.parametrize("law", LAWS)
def test_a_whole_mission_flies_the_same_bits_compiled_and_plain(law, monkeypatch):
    mission = missionfile.load("missions/figure8.yaml")

    def fly():
        f = fly_mission(VEHICLE, VEHICLE, ParamStore(law), mission.items, mission.home,
                        start_position_m=(*mission.start_m, 0.0))
        return np.asarray(f.rows)
    compiled = fly()
    monkeypatch.setattr(flight_module.kernel, "COMPILED", False)
    plain = fly()
    assert compiled.shape == plain.shape and np.array_equal(compiled.view(np.uint64), plain.view(np.uint64))


def _fly_figure8(law, monkeypatch=None, bad_at=None):
    """The figure-8 in process; with ``bad_at`` the sample of that step has a NaN velocity."""
    from fc.flight import Outcome
    import harness.closed_loop as closed_loop

    mission = missionfile.load("missions/figure8.yaml")
    if bad_at is not None:
        sample, n = closed_loop.telemetry.sample, [0]

        def poisoned(*args):
            s = sample(*args)
            n[0] += 1
            return s._replace(vel_ned_m_s=(math.nan, 0.0, 0.0)) if n[0] == bad_at else s
        monkeypatch.setattr(closed_loop.telemetry, "sample", poisoned)
    f = fly_mission(VEHICLE, VEHICLE, ParamStore(law), mission.items, mission.home,
                    start_position_m=(*mission.start_m, 0.0))
    assert (f.outcome is Outcome.CONTROLLER_FAULT) == (bad_at is not None)
    return f


@pytest.mark.parametrize("law", LAWS)
def test_a_fault_in_the_middle_of_a_flight_ends_it_with_the_same_log_on_both_paths(law, monkeypatch):
    """A NaN in the 2,000th sample: the compiled period hands the step to the plain path,
    which reports the fault; the log up to it and its last row are the plain path's bits."""
    compiled = _fly_figure8(law, monkeypatch, bad_at=2000)
    rows = np.array(compiled.rows)
    assert len(rows) == 2000 and np.isnan(rows[-1, 5]) and not np.isnan(rows[:-1]).any()   # NED north = ENU y
    with monkeypatch.context() as mp:
        mp.setattr(flight_module.kernel, "COMPILED", False)
        plain = np.array(_fly_figure8(law, mp, bad_at=2000).rows)
    assert np.array_equal(rows.view(np.uint64), plain.view(np.uint64))


def test_a_log_longer_than_its_first_buffer_grows_without_changing_a_bit(monkeypatch):
    whole = np.array(_fly_figure8("smc").rows)
    monkeypatch.setattr(flight_module, "LOG_ROWS", 1000)     # 7,289 rows: the buffer doubles three times
    grown = _fly_figure8("smc")
    assert len(grown._log) == 8000
    assert np.array_equal(whole.view(np.uint64), np.array(grown.rows).view(np.uint64))
