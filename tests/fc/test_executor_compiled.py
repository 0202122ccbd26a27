"""GIVEN the legs the FC flies — take-off, landing, hold, path — WHEN the compiled answer
fills a leg's reference (fc.executor.leg_fill, the shape and constants Leg.compiled holds)
THEN it writes the bits the leg's own fn gives (the readable path's Plan.fill), signed zeros
included, at every time of the leg and past its ends; and a mission's plan gives every leg but
a velocity one a compiled fill (Plan.window)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fc import executor
from fc.executor import Speeds, hold_plan, land_plan, mission_plan, takeoff_plan
from gcs.missionfile import load
from tests.paths import ROOT

RNG = np.random.default_rng(15)


def times(duration: float, n: int = 4000) -> list[float]:
    end = duration if math.isfinite(duration) else 40.0
    edges = [0.0, -0.0, 1e-9, end, end - 1e-9, end + 1e-9, end * 2, -1.0]
    return edges + RNG.uniform(-0.1 * end, 1.1 * end, n).tolist()


def bits(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).view(np.uint64)


def assert_fills_as_fn(leg):
    shape, ramp, knots, coef, seqs = leg.compiled
    buf = np.zeros(20)
    for tau in times(leg.duration_s):
        passed = executor.leg_fill(shape, tau, ramp, knots, coef, buf, 2)
        want = [v for triple in leg.fn(tau) for v in triple]
        assert np.array_equal(bits(buf[2:17]), bits(want)), (leg.kind, tau, buf[2:17].tolist(), want)
        assert seqs[min(passed, len(seqs) - 1)] == leg.seq_at(tau)


@pytest.mark.parametrize("start,altitude,speed", [((3.0, 0.0, 0.0), 2.0, 0.5), ((0.1, -2.5, 0.3), 7.25, 1.3),
                                                  ((1.0, 1.0, 2.0), 2.2, 0.5), ((0.0, 0.0, 5.0), 1.0, 0.4)])
def test_the_take_off_fill_is_the_take_offs_fn(start, altitude, speed):
    leg = takeoff_plan(start, altitude, Speeds(takeoff_m_s=speed)).legs[0]
    assert leg.kind == "takeoff" and leg.compiled[0] == executor.TAKEOFF
    assert_fills_as_fn(leg)


@pytest.mark.parametrize("start,speed,accel", [((3.0, 0.0, 2.0), 0.4, 1.0), ((-1.5, 2.25, 7.0), 0.9, 0.6),
                                               ((0.0, 0.0, 0.3), 0.25, 2.0)])
def test_the_landing_fill_is_the_landings_fn(start, speed, accel):
    leg = land_plan(start, Speeds(land_m_s=speed, accel_m_s2=accel)).legs[0]
    assert leg.kind == "land" and leg.compiled[0] == executor.LAND
    assert_fills_as_fn(leg)


def test_the_hold_fill_is_the_holds_fn_and_a_path_still_its_splines():
    assert_fills_as_fn(hold_plan((1.5, -0.25, 3.0)).legs[0])
    leg = executor.warm_up()
    assert leg.compiled[0] == executor.SPLINE
    assert_fills_as_fn(leg)


def test_every_leg_of_the_figure_8_has_a_compiled_fill():
    m = load(ROOT / "missions" / "figure8.yaml")
    plan = mission_plan(m.items, m.home, (*m.start_m, 0.0), Speeds())   # as harness.fly_mission starts
    assert [leg.kind for leg in plan.legs] == ["takeoff", "path", "land"]
    for start, leg in zip(plan.starts, plan.legs):
        w = plan.window(start + 0.5)
        assert w is not None and w[0] == start and w[2] is leg.compiled
        assert_fills_as_fn(leg)
