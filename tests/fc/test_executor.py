"""The mission path: the compiled spline gives the plain Python path's bits, passes
through its waypoints, and its velocity and acceleration are the derivatives of its
position (checked against finite differences, an independent computation)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fc import executor

POINTS = [(3.0, 0.0, 2.0), (2.1, 1.2, 2.0), (0.0, 0.0, 2.5), (-2.1, -1.2, 2.0), (-3.0, 0.0, 1.5), (0.0, 1.0, 2.0)]


@pytest.fixture(scope="module")
def leg():
    return executor._path(POINTS, list(range(len(POINTS))), 1.0, 1.0)


def plain(fn):
    return getattr(fn, "py_func", fn)


def test_compiled_spline_equals_the_plain_path_bit_for_bit(leg, monkeypatch):
    taus = [k * 0.004 for k in range(int(leg.duration_s / 0.004) + 100)]
    compiled = [(leg.fn(t), leg.seq(t)) for t in taus]
    for name in ("_ramp", "_ramp_higher", "_axis", "_axis_higher", "_spline_point", "_spline_knot"):
        monkeypatch.setattr(executor, name, plain(getattr(executor, name)))
    again = executor._path(POINTS, list(range(len(POINTS))), 1.0, 1.0)
    assert [(again.fn(t), again.seq(t)) for t in taus] == compiled


def test_path_starts_and_ends_at_rest_on_its_end_points(leg):
    for t, point in ((0.0, POINTS[0]), (leg.duration_s, POINTS[-1])):
        pos, vel, acc, _, _ = leg.fn(t)
        assert pos == pytest.approx(point, abs=1e-12) and vel == (0.0, 0.0, 0.0) and max(map(abs, acc)) < 1e-9
    assert leg.fn(leg.duration_s + 5.0)[0] == pytest.approx(POINTS[-1], abs=1e-12)


def test_velocity_and_acceleration_are_the_derivatives_of_position(leg):
    h = 1e-5
    for t in np.linspace(0.05, leg.duration_s - 0.05, 40):
        (p0, *_), (p1, v, a, *_), (p2, *_) = leg.fn(t - h), leg.fn(t), leg.fn(t + h)
        v_fd = [(b - c) / (2 * h) for b, c in zip(p2, p0)]
        a_fd = [(b - 2 * m + c) / (h * h) for b, m, c in zip(p2, p1, p0)]
        assert v == pytest.approx(v_fd, abs=1e-6)
        assert a == pytest.approx(a_fd, abs=2e-3)
    cruise = [math.hypot(*leg.fn(t)[1]) for t in np.linspace(0.4 * leg.duration_s, 0.6 * leg.duration_s, 20)]
    assert max(cruise) < 1.3 and min(cruise) > 0.7   # ṡ = 1 m/s along a chord-length spline


def test_seq_advances_through_the_waypoints_in_order(leg):
    seqs = [leg.seq(t) for t in np.linspace(0.0, leg.duration_s, 500)]
    assert seqs == sorted(seqs) and seqs[0] == 1 and seqs[-1] == len(POINTS) - 1


# -- timing and speeds against closed forms ---------------------------------------------------
# Takeoff: a quintic over T = Δz / MIS_TAKEOFF_SPD (at least 1 s), peak climb rate 15/8 Δz/T.
# A straight leg of length L at speed v, peak acceleration a (raised cosine): ramps of
# Ta = π v / (2a) at each end, so T = L / v + Ta, |acceleration| peaks at a, cruise at v.
# Landing: the same ramp into a descent at MIS_LAND_SPD.

from fc.param_store import ParamStore   # noqa: E402
from harness.closed_loop import fly_mission   # noqa: E402
from quadlib import flightlog   # noqa: E402
from quadlib import mission as M   # noqa: E402
from quadlib.vehicle import load_vehicle   # noqa: E402

ENU = M.FRAME_LOCAL_ENU


def speed_mission():
    """Takeoff to 2 m, 10 m East at 2 m/s, hold 3 s, 5 m North at 0.5 m/s, land."""
    return [M.Item(M.NAV_TAKEOFF, ENU, z=2.0), M.Item(M.DO_CHANGE_SPEED, M.FRAME_MISSION, param2=2.0),
            M.Item(M.NAV_WAYPOINT, ENU, x=10.0, y=0.0, z=2.0), M.Item(M.NAV_LOITER_TIME, ENU, param1=3.0, x=10.0, z=2.0),
            M.Item(M.DO_CHANGE_SPEED, M.FRAME_MISSION, param2=0.5), M.Item(M.NAV_WAYPOINT, ENU, x=10.0, y=5.0, z=2.0),
            M.Item(M.NAV_LAND, ENU, x=10.0, y=5.0, z=0.0)]


def straight_leg_s(length, speed, accel):
    """Duration of a straight leg: T = L / v + π v / (2a), v capped at sqrt(2 a L / π)."""
    v = min(speed, math.sqrt(2 * accel * length / math.pi))
    return length / v + math.pi * v / (2 * accel)


def samples(plan, t0, t1, n=4001):
    ts = np.linspace(t0, t1, n)
    refs = [plan.reference(t)[0] for t in ts]
    return ts, np.array([r.pos_m for r in refs]), np.array([r.vel_m_s for r in refs]), np.array([r.acc_m_s2 for r in refs])


def test_the_fc_defaults_are_the_readmes_speeds():
    got = ParamStore("smc").speeds()   # float32, as MAVLink carries them
    assert (got.takeoff_m_s, got.cruise_m_s, got.land_m_s, got.accel_m_s2) == pytest.approx((0.5, 1.0, 0.4, 1.0), rel=1e-7)


@pytest.mark.parametrize("takeoff, accel, land", [(0.5, 1.0, 0.4), (1.0, 2.0, 0.3), (0.25, 0.7, 1.0)])
def test_each_leg_lasts_and_moves_as_its_closed_form(takeoff, accel, land):
    speeds = executor.Speeds(takeoff_m_s=takeoff, cruise_m_s=1.0, land_m_s=land, accel_m_s2=accel)
    plan = executor.mission_plan(speed_mission(), M.Home(), (0.0, 0.0, 0.0), speeds)
    kinds = [leg.kind for leg in plan.legs]
    assert kinds == ["takeoff", "path", "hold", "path", "land"]
    T_to = max(2.0 / takeoff, 1.0)
    want = [T_to, straight_leg_s(10.0, 2.0, accel), 3.0, straight_leg_s(5.0, 0.5, accel), math.inf]
    assert [leg.duration_s for leg in plan.legs] == pytest.approx(want, rel=1e-12)
    starts = np.concatenate([[0.0], np.cumsum(want[:-1])])

    ts, pos, vel, acc = samples(plan, 0.0, T_to)          # takeoff
    assert pos[-1] == pytest.approx((0.0, 0.0, 2.0), abs=1e-12)
    assert vel[:, 2].max() == pytest.approx(15 / 8 * 2.0 / T_to, rel=1e-6)
    ts, pos, vel, acc = samples(plan, starts[1], starts[2])   # 10 m East at 2 m/s
    assert np.abs(acc[:, 0]).max() == pytest.approx(accel, rel=1e-5)
    assert np.abs(acc[:, 1:]).max() < 1e-9
    v1 = min(2.0, math.sqrt(2 * accel * 10.0 / math.pi))
    mid = (ts > starts[1] + math.pi * v1 / (2 * accel) + 1e-6) & (ts < starts[2] - math.pi * v1 / (2 * accel) - 1e-6)
    assert vel[mid, 0] == pytest.approx(v1, rel=1e-12) and mid.sum() > 10
    assert pos[-1] == pytest.approx((10.0, 0.0, 2.0), abs=1e-9)
    ts, pos, vel, _ = samples(plan, starts[2] + 1e-9, starts[3] - 1e-9)   # the loiter holds
    assert np.all(pos == pos[0]) and pos[0] == pytest.approx((10.0, 0.0, 2.0), abs=1e-9) and np.all(vel == 0)
    ts, pos, vel, _ = samples(plan, starts[3], starts[4])    # 5 m North at 0.5 m/s
    mid = (ts > starts[3] + math.pi * 0.25 / accel + 1e-6) & (ts < starts[4] - math.pi * 0.25 / accel - 1e-6)
    assert vel[mid, 1] == pytest.approx(0.5, rel=1e-12) and mid.sum() > 10
    Ta = math.pi * land / (2 * accel)                          # landing
    ts, pos, vel, _ = samples(plan, starts[4] + Ta, starts[4] + Ta + 2.0, 50)
    assert vel[:, 2] == pytest.approx(-land, rel=1e-12)
    assert pos[:, 2] == pytest.approx(2.0 - land * Ta / 2 - land * (ts - starts[4] - Ta), rel=1e-12)


def test_a_mission_without_do_change_speed_cruises_at_mis_cruise_spd():
    items = [it for it in speed_mission() if it.command != M.DO_CHANGE_SPEED]
    plan = executor.mission_plan(items, M.Home(), (0.0, 0.0, 0.0), executor.Speeds(cruise_m_s=1.5, accel_m_s2=1.0))
    assert plan.legs[1].duration_s == pytest.approx(10.0 / 1.5 + math.pi * 1.5 / 2, rel=1e-12)
    assert plan.legs[3].duration_s == pytest.approx(5.0 / 1.5 + math.pi * 1.5 / 2, rel=1e-12)


def test_a_leg_too_short_for_its_speed_peaks_at_the_speed_its_length_allows():
    # L < π v² / (2a): v = sqrt(2 a L / π), T = 2 Ta with Ta = π v / (2a)
    leg = executor._path([(0.0, 0.0, 1.0), (0.5, 0.0, 1.0)], [0, 1], 3.0, 1.0)
    v = math.sqrt(2 * 1.0 * 0.5 / math.pi)
    assert leg.duration_s == pytest.approx(2 * math.pi * v / 2, rel=1e-12)
    assert leg.fn(leg.duration_s / 2)[1][0] == pytest.approx(v, rel=1e-12)


def test_the_mission_parameters_reach_the_reference_a_flight_logs():
    # GIVEN MIS_* set as a ground station would WHEN the mission is flown in-process (the FC's
    # own Flight) THEN the logged reference moves at those speeds
    store = ParamStore("smc")
    for name, value in (("MIS_TAKEOFF_SPD", 1.0), ("MIS_ACCEL", 2.0), ("MIS_LAND_SPD", 0.5), ("MIS_CRUISE_SPD", 1.5)):
        assert store.set(name, value) is None
    items = [it for it in speed_mission() if it.command != M.DO_CHANGE_SPEED]
    vehicle = load_vehicle()
    data = np.array(fly_mission(vehicle, vehicle, store, items, M.Home(), start_position_m=(0.0, 0.0, 0.0)).rows)
    C = flightlog.COL
    t, zd, vxd, vyd, vzd, axd = (data[:, C[k]] for k in ("t_s", "zd_m", "vxd_m_s", "vyd_m_s", "vzd_m_s", "axd_m_s2"))
    assert t[np.argmax(zd >= 2.0)] == pytest.approx(2.0, abs=0.004)            # Δz / MIS_TAKEOFF_SPD
    assert vxd.max() == pytest.approx(1.5, rel=1e-12) and vyd.max() == pytest.approx(1.5, rel=1e-12)
    assert np.abs(axd).max() == pytest.approx(2.0, rel=1e-3)
    T_path = straight_leg_s(10.0, 1.5, 2.0)
    period = 0.004
    assert 2.0 < t[np.argmax(vxd > 0)] <= 2.0 + period + 1e-9             # the path starts at 2 s
    assert 2.0 + T_path + 3.0 < t[np.argmax(vyd > 0)] <= 2.0 + T_path + 3.0 + period + 1e-9   # after the hold
    assert vzd.min() == pytest.approx(-0.5, rel=1e-12)
    assert data[-1, C["seq"]] == len(items) - 1


def test_a_waypoint_with_a_hold_time_holds_there_for_it():
    # GIVEN a waypoint with param1 = 2.5 s (its hold time) THEN the plan holds its point 2.5 s
    items = [M.Item(M.NAV_TAKEOFF, ENU, z=1.0), M.Item(M.NAV_WAYPOINT, ENU, param1=2.5, x=2.0, z=1.0),
             M.Item(M.NAV_WAYPOINT, ENU, x=2.0, y=2.0, z=1.0), M.Item(M.NAV_LAND, ENU, x=2.0, y=2.0)]
    plan = executor.mission_plan(items, M.Home(), (0.0, 0.0, 0.0), executor.Speeds())
    assert [leg.kind for leg in plan.legs] == ["takeoff", "path", "hold", "path", "land"]
    hold = plan.legs[2]
    assert hold.duration_s == 2.5 and hold.fn(1.0)[0] == pytest.approx((2.0, 0.0, 1.0), abs=1e-12)
    assert hold.seq == 1


# -- jerk and snap: the derivatives of acceleration and jerk -----------------------------------
# Central differences of the plan's own acc and jerk over whole plans, at every sample whose
# stencil stays inside one smooth piece: one leg, one spline interval (the mission's seq
# changes at each knot), one phase of the raised-cosine ramp (speed-up, cruise, slow-down).
# With h = 1e-4 s the differences' truncation error is h²/6 times the next derivative (below
# 1e-7 here) and their rounding about 1e-12: the tolerances 1e-6 (jerk, m/s³) and 1e-5
# (snap, m/s⁴) plus 1e-6 relative leave room for neither a wrong term nor a wrong sign.

H = 1e-4


def _ramp_ends(plan, speeds):
    """{leg index: the τ in it where a raised-cosine ramp starts or ends} (legs at full speed)."""
    out = {}
    for i, leg in enumerate(plan.legs):
        if leg.kind == "land":
            out[i] = [math.pi * speeds.land_m_s / (2 * speeds.accel_m_s2)]
        elif leg.kind in ("path", "goto", "rtl"):   # an RTL's climb gets two needless gaps too
            Ta = math.pi * speeds.cruise_m_s / (2 * speeds.accel_m_s2)
            out[i] = [Ta, leg.duration_s - Ta]
    return out


def _piece(plan, ends, t):
    """What smooth piece of ``plan`` time t is in: (leg, mission item, ramp phase)."""
    leg, tau = plan.locate(t)
    i = next(k for k, other in enumerate(plan.legs) if other is leg)
    seq = leg.seq(tau) if callable(leg.seq) else leg.seq
    return i, seq, sum(tau >= e for e in ends.get(i, ()))


def _check_higher_derivatives(plan, speeds, t_end, n=6000):
    checked = 0
    ends = _ramp_ends(plan, speeds)
    for t in np.linspace(2 * H, t_end, n):
        if len({_piece(plan, ends, t + k * H) for k in (-2, -1, 0, 1, 2)}) > 1:
            continue
        r_m, r, r_p = (plan.reference(t + d)[0] for d in (-H, 0.0, H))
        jerk_fd = [(b - a) / (2 * H) for a, b in zip(r_m.acc_m_s2, r_p.acc_m_s2)]
        snap_fd = [(b - a) / (2 * H) for a, b in zip(r_m.jerk_m_s3, r_p.jerk_m_s3)]
        assert r.jerk_m_s3 == pytest.approx(jerk_fd, rel=1e-6, abs=1e-6), f"jerk at t = {t}"
        assert r.snap_m_s4 == pytest.approx(snap_fd, rel=1e-6, abs=1e-5), f"snap at t = {t}"
        checked += 1
    return checked


def test_the_figure8_missions_jerk_and_snap_are_the_derivatives_of_its_acceleration():
    from gcs import missionfile
    from tests.paths import FIGURE8

    mission = missionfile.load(FIGURE8)
    speeds = executor.Speeds()
    plan = executor.mission_plan(mission.items, mission.home, (*mission.start_m, 0.0), speeds)
    assert [leg.kind for leg in plan.legs] == ["takeoff", "path", "land"]
    checked = _check_higher_derivatives(plan, speeds, plan.starts[-1] + 8.0)
    assert checked > 5500
    # and they are not trivially zero: the 8's curvature and the ramps give real jerk and snap
    refs = [plan.reference(t)[0] for t in np.linspace(0.0, plan.starts[-1], 2000)]
    assert max(abs(c) for r in refs for c in r.jerk_m_s3[:2]) > 0.3
    assert max(abs(c) for r in refs for c in r.snap_m_s4[:2]) > 0.3


def test_a_takeoffs_jerk_and_snap_are_the_quintics():
    speeds = executor.Speeds(takeoff_m_s=0.5)
    plan = executor.takeoff_plan((1.0, -2.0, 0.0), 2.0, speeds)
    T = 4.0
    assert _check_higher_derivatives(plan, speeds, T + 2.0) > 5900
    # closed form at the start, middle and just past the end: s⃛(0) = 60/T³, s⁗(T/2) = 0
    assert plan.reference(0.0)[0].jerk_m_s3 == pytest.approx((0.0, 0.0, 2.0 * 60 / T ** 3), rel=1e-12)
    assert plan.reference(T / 2)[0].snap_m_s4 == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert plan.reference(T / 4)[0].snap_m_s4[2] == pytest.approx(2.0 * (720 / 4 - 360) / T ** 4, rel=1e-12)
    assert plan.reference(T + 0.1)[0].jerk_m_s3 == (0.0, 0.0, 0.0)


def test_a_velocity_plan_has_no_jerk_or_snap():
    plan = executor.velocity_plan((0.0, 0.0, 2.0), (0.2, 0.0, 0.0), (1.0, -0.5, 0.3), 1.0)
    speeds = executor.Speeds()
    assert _check_higher_derivatives(plan, speeds, 5.0, 2000) > 1900
    for t in (0.0, 0.5, 3.0):
        r = plan.reference(t)[0]
        assert r.jerk_m_s3 == (0.0, 0.0, 0.0) and r.snap_m_s4 == (0.0, 0.0, 0.0)


def test_an_rtl_plans_jerk_and_snap_are_the_derivatives_of_its_acceleration():
    speeds = executor.Speeds()
    plan = executor.rtl_plan((4.0, 3.0, 1.0), (0.0, 0.0), 2.5, speeds)
    assert [leg.kind for leg in plan.legs] == ["rtl", "rtl", "land"]
    assert _check_higher_derivatives(plan, speeds, plan.starts[-1] + 4.0) > 5500
