"""Each controller on the full-model simulator, in process (harness.closed_loop).

Bounds are the measured values with a margin, stated per test, for the hand-tuned gains
in tests/fc/gains/ (fixed, so the bounds do not move when PSO results change the shipped
defaults); the SMC altitude offset is checked against its closed form.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fc.control import Controller, ControlModel, load_gains
from harness import references as R
from harness.closed_loop import ExitStatus, fly
from quadlib.vehicle import load_vehicle
from tests.fc import HAND_TUNED

VEHICLE = load_vehicle()
MODEL = ControlModel.from_params(VEHICLE)
LAWS = ["smc", "backstepping", "pid"]


def controller(name):
    return Controller(name, load_gains(name, HAND_TUNED / f"{name}.yaml"), MODEL, 0.004)


def smc_offset_m():
    """Inside the boundary layer at hover: U1 = mg = −β1 S7/ε4 → e7 = −ε4/K4 · mg/(mg+σ4)."""
    g = load_gains("smc", HAND_TUNED / "smc.yaml")
    mg = MODEL.m * MODEL.g
    return g.eps4 / g.K4 * mg / (mg + g.sigma4)


@pytest.mark.parametrize("law", LAWS)
def test_hover_holds_for_twenty_seconds(law):
    f = fly(VEHICLE, controller(law), R.hover(0, 0, 2), 20.0, start_position_m=(0, 0, 2))
    assert f.status is ExitStatus.COMPLETE
    err = np.abs(f.error_m)
    assert err[:, :2].max() < 1e-9
    if law == "smc":  # measured 0.076814 m below; closed form 0.076814 m
        assert err[-1, 2] == pytest.approx(smc_offset_m(), abs=1e-4)
        assert f.error_m[-1, 2] < 0
    else:             # measured 6e-8 m
        assert err[:, 2].max() < 1e-6


@pytest.mark.parametrize("law", LAWS)
def test_recovers_from_tilt_and_position_offset(law):
    d = math.radians(10)
    f = fly(VEHICLE, controller(law), R.hover(0, 0, 2), 8.0, start_position_m=(0.5, -0.5, 2.5),
            start_euler_rad=(d, d, 0.0))
    assert f.status is ExitStatus.COMPLETE
    e = np.linalg.norm(f.error_m, axis=1)
    assert e[-1] < 0.12                       # measured 0.080 (SMC, its z offset), 0.024, 0.039
    assert e[int(5 / 0.004):].max() < 0.18    # measured 0.124, 0.109, 0.061
    assert f.pos_m[:, 2].min() > 1.8          # measured 1.923
    assert np.abs(f.euler_rad[-250:, :2]).max() < math.radians(2)


@pytest.mark.parametrize("law", LAWS)
def test_tracks_a_one_metre_altitude_step_with_bounded_overshoot(law):
    f = fly(VEHICLE, controller(law), R.step((0, 0, 1), (0, 0, 2), 1.0), 8.0, start_position_m=(0, 0, 1))
    z = f.pos_m[:, 2]
    assert z.max() - 2.0 < 0.2                # measured −0.077 (SMC), 1.4e-6, 0.145 (PID)
    tol = smc_offset_m() + 1e-3 if law == "smc" else 0.03
    assert abs(z[-1] - 2.0) < tol             # measured 0.077, 6e-8, 0.018
    assert f.t_s[np.argmax(z > 1.0 + 0.9 * (1.0 - (smc_offset_m() if law == "smc" else 0)))] - 1.0 < 1.5


@pytest.mark.parametrize("law", LAWS)
def test_flies_the_figure8_reference_with_bounded_error(law):
    f = fly(VEHICLE, controller(law), R.figure8(2 * math.pi / 25), 25.0, start_position_m=(3, 0, 2))
    assert f.status is ExitStatus.COMPLETE
    err = np.abs(f.error_m)
    assert err.max() < 0.5                     # measured 0.42, 0.42, 0.41 (start from rest, y)
    settled = err[int(5 / 0.004):]
    assert settled[:, 0].max() < 0.01          # measured 0.0024, 0.0034, 0.0033
    assert settled[:, 1].max() < 0.1           # measured 0.055, 0.070, 0.047
    assert settled[:, 2].max() < (smc_offset_m() + 0.005 if law == "smc" else 1e-4)
