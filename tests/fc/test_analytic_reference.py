"""POS_REF_MODE 1: the analytic attitude references of fc.control.outer.tilt_analytic.

GIVEN a smooth state trajectory that obeys the control model (integrated by scipy's
solve_ivp, an independent computation) THEN the analytic φ̇d, φ̈d, θ̇d, θ̈d are the central
differences of the raw φd, θd of eq 41 (``outer.tilt``, the mode-0 command) along it, and
a clamped axis has none. GIVEN random inputs THEN the readable Controller and the compiled
step give the same bits in mode 1, for all three laws, and so do whole missions. GIVEN the figure-8 mission flown
in-process THEN every law completes it in mode 1 and the φd the inner loop tracks no longer
lags: the command filter's lag (2/ω) is gone from it.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import fc.flight as flight_module
from fc import compiled_step as kernel
from fc.control import ControlModel, Controller, outer
from fc.control.controller import Memory
from fc.control.gains import OuterLoopGains
from fc.control.types import State
from fc.param_store import ParamStore
from fc.step import control_step, control_step_plain
from gcs import missionfile
from harness import references
from harness.closed_loop import fly_mission
from quadlib import flightlog
from quadlib.params import REF_ANALYTIC, REF_FILTER
from quadlib.vehicle import load_vehicle
from tests.fc.test_compiled_step import assert_same, random_case, random_gains
from tests.paths import FIGURE8, paper_best_gains

VEHICLE = load_vehicle()
MODEL = ControlModel.from_params(VEHICLE)
LAWS = ("pid", "backstepping", "smc")
m, g = MODEL.m, MODEL.g


# -- the analytic derivatives against finite differences -------------------------------------

def attitude(t):
    """A smooth attitude history (rad, rad/s): roll and pitch oscillate, yaw turns steadily
    (ψ̈ = 0, as tilt_analytic assumes)."""
    return (0.05 * math.sin(1.3 * t), 0.065 * math.cos(1.3 * t),
            0.04 * math.cos(0.9 * t + 0.3), -0.036 * math.sin(0.9 * t + 0.3),
            0.4 + 0.25 * t, 0.25)


def trajectory(U1):
    """x, ẋ, y, ẏ of the control model (eq 20) under that attitude at constant U1 (N)."""
    def rhs(t, s):
        phi, _, theta, _, psi, _ = attitude(t)
        ux = math.cos(phi) * math.sin(theta) * math.cos(psi) + math.sin(phi) * math.sin(psi)
        uy = math.cos(phi) * math.sin(theta) * math.sin(psi) - math.sin(phi) * math.cos(psi)
        return [s[1], U1 / m * ux, s[3], U1 / m * uy]
    return solve_ivp(rhs, (0.0, 6.0), [0.5, 0.1, -0.2, 0.3], method="DOP853", rtol=1e-13, atol=1e-13,
                     dense_output=True).sol


def along(sol, ref, t, U1, kp, kd, tilt_max):
    """(tilt_analytic's six values, tilt's raw (φd, θd)) at time t."""
    x, vx, y, vy = sol(t)
    a = attitude(t)
    r = ref(t)
    p, v, acc, j, s = r.pos_m, r.vel_m_s, r.acc_m_s2, r.jerk_m_s3, r.snap_m_s4
    analytic = outer.tilt_analytic(*a, x, vx, y, vy, p[0], v[0], acc[0], j[0], s[0], p[1], v[1], acc[1], j[1], s[1],
                                   U1, kp, kd, tilt_max, m, g)
    raw = outer.tilt(x, vx, y, vy, a[4], p[0], v[0], acc[0], p[1], v[1], acc[1], U1, kp, kd, tilt_max, m, g)
    return analytic, raw


# U1 = 7 N (about hover) and 2 N, below the floor m g / 2 = 3.19 N: the vehicle's acceleration
# then uses the 2 N it gets while eq 41's factor uses the floor; both held constant here, as
# tilt_analytic holds them, so the differences must agree to their own accuracy. h = 1e-3 s:
# truncation h²/6 φ⃛ and h²/12 φ⁗ ≈ 1e-7, the integration error (1e-13) / h² ≈ 1e-7 — against
# tolerances of 1e-6 rad/s and 1e-5 rad/s².
@pytest.mark.parametrize("U1", [7.0, 2.0])
def test_the_analytic_rates_are_the_central_differences_of_the_raw_tilt(U1):
    kp, kd, tilt_max, h = 2.0, 1.0, 10.0, 1e-3
    sol, ref = trajectory(U1), references.figure8(2 * math.pi / 10)
    for t in np.linspace(0.5, 5.5, 21):
        (lo, raw_lo), (mid, raw), (hi, raw_hi) = (along(sol, ref, t + d, U1, kp, kd, tilt_max) for d in (-h, 0.0, h))
        for analytic, angles in ((lo, raw_lo), (mid, raw), (hi, raw_hi)):
            assert (analytic[0], analytic[3]) == angles      # the angles are tilt's, bit for bit
        for axis, i in ((0, 0), (1, 3)):
            rate_fd = (raw_hi[axis] - raw_lo[axis]) / (2 * h)
            acc_fd = (raw_hi[axis] - 2 * raw[axis] + raw_lo[axis]) / (h * h)
            assert mid[i + 1] == pytest.approx(rate_fd, abs=1e-6), f"t = {t}, axis {axis}"
            assert mid[i + 2] == pytest.approx(acc_fd, abs=1e-5), f"t = {t}, axis {axis}"
        assert abs(mid[1]) + abs(mid[4]) > 1e-2 and abs(mid[2]) + abs(mid[5]) > 1e-2   # not trivially small


def test_a_clamped_axis_has_neither_rate_nor_acceleration():
    # GIVEN ψ = 0 and a reference 5 m East: θd (about 0.77 rad) is past the 0.5 rad clamp, φd is not
    gains = OuterLoopGains(ref_mode=REF_ANALYTIC)
    x = (0.02, 0.3, 0.01, -0.2, 0.0, 0.1, 2.0, 0.0, 0.0, 0.4, 0.0, -0.3)
    state = State(x=x)
    ref = references.figure8(2 * math.pi / 10)(1.0)._replace(pos_m=(5.0, 0.0, 2.0))
    phi, theta = outer.analytic_attitude(state, ref, m * g, gains, MODEL)
    assert theta == (0.5, 0.0, 0.0)
    wide = outer.analytic_attitude(state, ref, m * g, dataclasses.replace(gains, tilt_max=1.2), MODEL)
    assert phi == wide[0] and phi[1] != 0.0 and phi[2] != 0.0     # the free axis keeps its derivatives
    assert wide[1][0] > 0.5 and wide[1][1] != 0.0                  # and θ had some before the clamp


# -- readable == compiled in mode 1 ----------------------------------------------------------

def analytic_gains(law, rng):
    gains = random_gains(law, rng)
    return dataclasses.replace(gains, outer_loop=dataclasses.replace(gains.outer_loop, ref_mode=float(REF_ANALYTIC)))


@pytest.mark.parametrize("law", LAWS)
def test_compiled_step_equals_the_plain_one_bit_for_bit_in_mode_1(law):
    rng = np.random.default_rng(16)
    clamped = free = 0
    for n in range(400):
        c = Controller(law, analytic_gains(law, rng), MODEL, 0.004)
        assert kernel.consts(c)[kernel.REF_MODE] == 1.0
        s, ref, last = random_case(rng)
        ref = ref._replace(jerk_m_s3=tuple(rng.normal(0, 2, 3)), snap_m_s4=tuple(rng.normal(0, 4, 3)))
        mem = Memory()
        for _ in range(3):
            a = control_step(c, s, ref, mem, last)
            b = control_step_plain(c, s, ref, mem, last)
            assert_same(a, b)
            att = b.output.attitude_ref
            assert a.output.memory.filt == (att.phi[0], att.phi[1], att.theta[0], att.theta[1])
            mem, last = a.output.memory, a.controls
            clamped += abs(att.theta[0]) == c.gains.outer_loop.tilt_max
            free += abs(att.theta[0]) < c.gains.outer_loop.tilt_max and att.theta[2] != 0.0
    assert clamped > 100 and free > 100, "the cases must reach both sides of the tilt clamp"


@pytest.mark.parametrize("law", LAWS)
def test_a_whole_mission_flies_the_same_bits_compiled_and_plain_in_mode_1(law, monkeypatch):
    mission = missionfile.load(FIGURE8)
    store = ParamStore(law)
    assert store.set("POS_REF_MODE", REF_ANALYTIC) is None

    def fly_it():
        f = fly_mission(VEHICLE, VEHICLE, store, mission.items, mission.home, start_position_m=(*mission.start_m, 0.0))
        return np.asarray(f.rows)
    compiled = fly_it()
    monkeypatch.setattr(flight_module.kernel, "COMPILED", False)
    plain = fly_it()
    assert compiled.shape == plain.shape and np.array_equal(compiled.view(np.uint64), plain.view(np.uint64))


def test_a_non_finite_jerk_is_a_reference_fault_in_both_paths():
    c = Controller("smc", analytic_gains("smc", np.random.default_rng(0)), MODEL, 0.004)
    s, ref, last = random_case(np.random.default_rng(1))
    bad = ref._replace(snap_m_s4=(0.0, math.nan, 0.0))
    assert control_step(c, s, bad, Memory(), last).output.fault == "reference is not finite"
    assert control_step_plain(c, s, bad, Memory(), last).output.fault == "reference is not finite"


# -- the figure-8 in closed loop -------------------------------------------------------------

def fly(law, mode, gains_path=None):
    """The figure-8 mission in-process with POS_REF_MODE = mode, the shipped gains or those of
    ``gains_path``: (fc.flight.Flight, log array, per-step (φd, φ̇d, θd, θ̇d) the inner loop was given)."""
    store = ParamStore(law, gains_path)
    assert store.set("POS_REF_MODE", mode) is None
    mission = missionfile.load(FIGURE8)
    tracked = []
    step = flight_module.Flight.step

    def recording(self, sample):
        controls = step(self, sample)
        tracked.append(self.memory.filt)
        return controls
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(flight_module.Flight, "step", recording)
        f = fly_mission(VEHICLE, VEHICLE, store, mission.items, mission.home, start_position_m=(*mission.start_m, 0.0))
    return f, f.log_array(), np.array(tracked)


@pytest.fixture(scope="module")
def flights():
    return {(law, mode): fly(law, mode) for law in LAWS for mode in (REF_FILTER, REF_ANALYTIC)}


@pytest.fixture(scope="module")
def paper_flights():
    """As ``flights`` with the paper's protocol's best gains (results/campaigns/: eq 42's kp 2,
    kd 1 and the 30 rad/s filter whose lag the analytic references remove)."""
    return {(law, mode): fly(law, mode, paper_best_gains(law)) for law in LAWS for mode in (REF_FILTER, REF_ANALYTIC)}


def lag_s(a, b, dt, max_lag=60):
    """How long b lags a, s: the peak of their cross-correlation, refined by a parabola."""
    a, b = a - a.mean(), b - b.mean()
    n = len(a)
    c = np.array([np.dot(a[max(0, -k):n - max(0, k)], b[max(0, k):n - max(0, -k)])
                  for k in range(-max_lag, max_lag + 1)])
    i = int(np.argmax(c))
    assert 0 < i < len(c) - 1, "the peak must lie inside the searched lags"
    y0, y1, y2 = c[i - 1], c[i], c[i + 1]
    return (i - max_lag + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)) * dt


@pytest.mark.parametrize("law", LAWS)
def test_the_figure8_completes_in_mode_1_with_the_shipped_gains(law, flights, paper_flights, record_property):
    C = flightlog.COL
    for mode in (REF_FILTER, REF_ANALYTIC):
        f, data, tracked = flights[law, mode]
        assert f.outcome is flight_module.Outcome.COMPLETED
        s = f.summary(data)
        phi_rms = float(np.sqrt(np.mean((data[:, C["phi_rad"]] - tracked[:, 0]) ** 2)))
        theta_rms = float(np.sqrt(np.mean((data[:, C["theta_rad"]] - tracked[:, 2]) ** 2)))
        record_property(f"mode{mode}", {"iae": s["iae"], "phi_rms_rad": phi_rms, "theta_rms_rad": theta_rms})
        print(f"{law} POS_REF_MODE {mode}: IAE {s['iae']:.4f} (x {s['per_axis']['x']['iae']:.4f}, "
              f"y {s['per_axis']['y']['iae']:.4f}, z {s['per_axis']['z']['iae']:.4f}), "
              f"phi - phid rms {phi_rms:.5f} rad, theta - thetad rms {theta_rms:.5f} rad")
    if law != "pid":
        # the 30 rad/s filter's lag was what the position loop tracked with: without it the 8 is flown closer
        assert paper_flights[law, REF_ANALYTIC][1].shape[0] > 7000
        assert (paper_flights[law, REF_ANALYTIC][0].summary()["iae"]
                < 0.5 * paper_flights[law, REF_FILTER][0].summary()["iae"])


@pytest.mark.parametrize("law", ["backstepping", "smc"])
def test_the_analytic_phid_leads_the_filtered_one_by_about_the_filters_lag(law, paper_flights):
    # GIVEN both flights' tracked (φd, θd) over the 8 (6 s to 22 s, past the takeoff, before
    # the landing) THEN the filtered φd lags the analytic one by 0.6 to 1.1 times 2/ω (a
    # critically damped filter's low-frequency delay). Less than the full 2/ω: in mode 0 the
    # position error the lag causes feeds back into φd through kp, kd with a phase lead. And
    # the analytic φd, θd lag the reference's own feed-forward tilt (−ÿd/g, ẍd/g at ψ = 0)
    # by less than a control period, the filtered by at least half that 0.6 · 2/ω on φ.
    C = flightlog.COL
    w = paper_flights[law, REF_FILTER][0].controller.gains.outer_loop.omega_f   # the 30 rad/s filter
    (_, d0, f0), (_, d1, f1) = paper_flights[law, REF_FILTER], paper_flights[law, REF_ANALYTIC]
    dt = float(d0[1, 0] - d0[0, 0])
    n = min(len(d0), len(d1))
    sel = (d0[:n, 0] > 6.0) & (d0[:n, 0] < 22.0)
    assert np.array_equal(d0[:n, C["ayd_m_s2"]], d1[:n, C["ayd_m_s2"]])   # one reference, two flights
    phi_lag = lag_s(f1[:n][sel, 0], f0[:n][sel, 0], dt)
    theta_lag = lag_s(f1[:n][sel, 2], f0[:n][sel, 2], dt)
    print(f"{law}: filtered φd lags the analytic by {phi_lag * 1e3:.1f} ms, θd by {theta_lag * 1e3:.1f} ms "
          f"(2/ω = {2e3 / w:.1f} ms)")
    assert 0.6 * 2 / w < phi_lag < 1.1 * 2 / w
    assert 0.2 * 2 / w < theta_lag < 1.1 * 2 / w
    ff_phi, ff_theta = -d1[:n][sel, C["ayd_m_s2"]] / g, d1[:n][sel, C["axd_m_s2"]] / g
    assert abs(lag_s(ff_phi, f1[:n][sel, 0], dt)) < dt and abs(lag_s(ff_theta, f1[:n][sel, 2], dt)) < dt
    assert lag_s(ff_phi, f0[:n][sel, 0], dt) > 0.3 * 2 / w
