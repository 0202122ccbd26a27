"""GIVEN error signals whose integrals are known in closed form THEN the indices of eq 45–48
(IAE ∫|e|, ISE ∫e², ITAE ∫t|e|, ITSE ∫t e², t from the first sample) equal them, and equal
scipy's trapezoid and Simpson integrals of the same samples; the log's per-axis indices
read x, y, z and yaw from the right columns. These are the PSO fitness and every table in
the README, so the oracle here is never quadlib itself."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from quadlib import flightlog
from quadlib.indices import axis_indices, indices

DT = 0.004     # the control period: indices are taken on the control-rate samples
T = 2.0
t = np.arange(0, round(T / DT) + 1) * DT


def oracle(ts, e, rule=integrate.trapezoid) -> dict:
    """The four integrals by scipy, with t measured from the first sample."""
    tau = ts - ts[0]
    return {"iae": rule(np.abs(e), x=tau), "ise": rule(e * e, x=tau),
            "itae": rule(tau * np.abs(e), x=tau), "itse": rule(tau * e * e, x=tau)}


def test_a_constant_error_gives_the_closed_forms_exactly():
    # |e| and t|e| are linear in t: the trapezoid rule is exact, a Riemann sum is off by c·DT
    c = -0.3
    got = indices(t, np.full_like(t, c))
    assert got["iae"] == pytest.approx(abs(c) * T, rel=1e-12)
    assert got["ise"] == pytest.approx(c * c * T, rel=1e-12)
    assert got["itae"] == pytest.approx(abs(c) * T * T / 2, rel=1e-12)
    assert got["itse"] == pytest.approx(c * c * T * T / 2, rel=1e-12)


def test_error_equal_to_time_gives_the_closed_forms_to_the_trapezoids_own_error():
    got = indices(t, t)
    # IAE of e = t is exact for the trapezoid: T²/2. ISE = T³/3, ITAE = T³/3, ITSE = T⁴/4, each
    # with the trapezoid's known error: +DT²/12 · [f']_0^T (Euler–Maclaurin, exact for cubics).
    assert got["iae"] == pytest.approx(T * T / 2, rel=1e-12)
    assert got["ise"] == pytest.approx(T ** 3 / 3 + DT * DT / 12 * (2 * T), rel=1e-12)
    assert got["itae"] == pytest.approx(T ** 3 / 3 + DT * DT / 12 * (2 * T), rel=1e-12)
    assert got["itse"] == pytest.approx(T ** 4 / 4 + DT * DT / 12 * (3 * T * T), rel=1e-9)


def test_time_is_measured_from_the_first_sample():
    later = t + 7.25      # a flight whose first sample is stamped 7.25 s
    assert indices(later, t) == pytest.approx(indices(t, t), rel=1e-12)
    assert indices(later, t)["itae"] == pytest.approx(T ** 3 / 3 + DT * DT / 6 * T, rel=1e-12)


@pytest.mark.parametrize("amplitude, omega", [(0.2, 2.0), (1.5, 0.7), (0.01, 9.0)])
def test_a_sine_error_matches_scipy_and_the_closed_forms(amplitude, omega):
    e = amplitude * np.sin(omega * t)
    got = indices(t, e)
    want = oracle(t, e)
    assert got == pytest.approx(want, rel=1e-12)
    # and the exact integrals, to the trapezoid's O(DT²) error
    ise = amplitude ** 2 * (T / 2 - math.sin(2 * omega * T) / (4 * omega))
    itse = amplitude ** 2 * (T * T / 4 - T * math.sin(2 * omega * T) / (4 * omega)
                             - (math.cos(2 * omega * T) - 1) / (8 * omega * omega))
    simpson = oracle(t, e, integrate.simpson)
    assert got["ise"] == pytest.approx(ise, rel=1e-4) and simpson["ise"] == pytest.approx(ise, rel=1e-7)
    assert got["itse"] == pytest.approx(itse, rel=1e-4)
    assert got["iae"] == pytest.approx(simpson["iae"], rel=1e-3)


def test_unevenly_spaced_samples_use_their_own_intervals():
    rng = np.random.default_rng(5)
    ts = np.cumsum(rng.uniform(0.001, 0.01, 400))
    e = rng.normal(0, 1, ts.size)
    assert indices(ts, e) == pytest.approx(oracle(ts, e), rel=1e-12)


def test_fewer_than_two_samples_integrate_to_zero():
    assert indices([0.0], [3.0]) == dict.fromkeys(("iae", "ise", "itae", "itse"), 0.0)


def test_axis_indices_are_per_axis_and_the_total_is_their_sum():
    err = np.stack([0.1 * np.ones_like(t), -0.2 * t, 0.05 * np.sin(3 * t)], axis=1)
    got = axis_indices(t, err)
    for i, axis in enumerate("xyz"):
        assert got[axis] == pytest.approx(oracle(t, err[:, i]), rel=1e-12)
    for k in ("iae", "ise", "itae", "itse"):
        assert got["total"][k] == pytest.approx(sum(oracle(t, err[:, i])[k] for i in range(3)), rel=1e-12)
    assert got["x"]["iae"] == pytest.approx(0.1 * T, rel=1e-12)


def test_the_log_indices_take_e9_e11_e7_and_yaw_from_their_columns():
    C = flightlog.COL
    data = np.zeros((t.size, len(flightlog.COLUMNS)))
    data[:, C["t_s"]] = t + 1.0
    data[:, C["x_m"]], data[:, C["xd_m"]] = 1.0, 0.75          # e9 = 0.25
    data[:, C["y_m"]], data[:, C["yd_m"]] = -t, 0.0            # e11 = −t
    data[:, C["z_m"]], data[:, C["zd_m"]] = 2.0, 2.0 + 0.01    # e7 = −0.01
    data[:, C["psi_rad"]], data[:, C["psid_rad"]] = math.pi - 0.05, -math.pi + 0.05   # wraps to −0.1
    data[:, C["vx_m_s"]] = 99.0                                # no other column counts
    got = flightlog.log_indices(data)
    assert got["x"]["iae"] == pytest.approx(0.25 * T, rel=1e-12)
    assert got["y"]["iae"] == pytest.approx(T * T / 2, rel=1e-12)
    assert got["z"]["ise"] == pytest.approx(1e-4 * T, rel=1e-9)
    assert got["yaw"]["iae"] == pytest.approx(0.1 * T, rel=1e-9)
    assert got["total"]["iae"] == pytest.approx(0.25 * T + T * T / 2 + 0.01 * T, rel=1e-12)
