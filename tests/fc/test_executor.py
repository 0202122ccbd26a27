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
    for name in ("_ramp", "_axis", "_spline_point", "_spline_knot"):
        monkeypatch.setattr(executor, name, plain(getattr(executor, name)))
    again = executor._path(POINTS, list(range(len(POINTS))), 1.0, 1.0)
    assert [(again.fn(t), again.seq(t)) for t in taus] == compiled


def test_path_starts_and_ends_at_rest_on_its_end_points(leg):
    for t, point in ((0.0, POINTS[0]), (leg.duration_s, POINTS[-1])):
        pos, vel, acc = leg.fn(t)
        assert pos == pytest.approx(point, abs=1e-12) and vel == (0.0, 0.0, 0.0) and max(map(abs, acc)) < 1e-9
    assert leg.fn(leg.duration_s + 5.0)[0] == pytest.approx(POINTS[-1], abs=1e-12)


def test_velocity_and_acceleration_are_the_derivatives_of_position(leg):
    h = 1e-5
    for t in np.linspace(0.05, leg.duration_s - 0.05, 40):
        (p0, _, _), (p1, v, a), (p2, _, _) = leg.fn(t - h), leg.fn(t), leg.fn(t + h)
        v_fd = [(b - c) / (2 * h) for b, c in zip(p2, p0)]
        a_fd = [(b - 2 * m + c) / (h * h) for b, m, c in zip(p2, p1, p0)]
        assert v == pytest.approx(v_fd, abs=1e-6)
        assert a == pytest.approx(a_fd, abs=2e-3)
    cruise = [math.hypot(*leg.fn(t)[1]) for t in np.linspace(0.4 * leg.duration_s, 0.6 * leg.duration_s, 20)]
    assert max(cruise) < 1.3 and min(cruise) > 0.7   # ṡ = 1 m/s along a chord-length spline


def test_seq_advances_through_the_waypoints_in_order(leg):
    seqs = [leg.seq(t) for t in np.linspace(0.0, leg.duration_s, 500)]
    assert seqs == sorted(seqs) and seqs[0] == 1 and seqs[-1] == len(POINTS) - 1
