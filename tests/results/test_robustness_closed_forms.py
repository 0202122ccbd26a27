"""The robustness table explained by closed forms: each controller's PSO-tuned gains — the
paper's protocol's best (results/campaigns/, eq 42's outer loop) and the shipped ones
(fc/gains/, protocol c) — flown in process on the off-nominal vehicles of ``gcs reproduce``,
with the controller keeping the nominal model. Mid-flight, where the figure-8 asks for no climb:
- true mass +20 %: the steady altitude error each law leaves without integral action,
  PID  e = 0.2 m g / P_z (its hover feed-forward uses the nominal mass); with I_z > 0, the
  force balance P_z e + I_z ∫e dt = 0.2 m g, the integral summed from the log as the law sums it,
  backstepping  e = 0.2 g / (1 + α7 α8)  (z7 + g − α7(z8 + α7 z7) − α8 z8 = 1.2 g, z8 = −α7 z7),
  SMC  e = ε4/K4 · 1.2 m g / (m g + σ4)  (inside the boundary layer, eq 30);
  the shipped gains' stiff outer loops tilt the vehicle hard enough on the 8 that its z error
  is the path's, not this offset (SMC's 1.5 mm against 0.59), so they are held on a hover;
- 2 m/s wind: the outer loop (eq 42) is PD, so the drag k w is held by a position error
  k w / (m kp) downwind, the same for every law."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fc.param_store import ParamStore
from gcs import missionfile, reproduce
from harness.closed_loop import fly_mission
from quadlib import mission as M
from quadlib.config import from_mapping
from quadlib.flightlog import COL
from quadlib.vehicle import Disturbances, load_vehicle
from tests.paths import paper_best_gains

NOMINAL = load_vehicle()
MISSION = missionfile.load(reproduce.MISSION)
SCENARIO = {slug: dist for slug, _, dist in reproduce.SCENARIOS}
LAWS = ("pid", "backstepping", "smc")
GAINS = ("a", "shipped")


def gains_path(controller: str, which: str):
    """(a)'s best campaign's best.yaml, or None: the FC's own default, fc/gains/ (c's)."""
    return None if which == "shipped" else paper_best_gains(controller)


HOVER_S = 40.0   # the shipped PID's altitude loop is lightly damped (ζ ≈ 0.02, decay 1/0.19 s): let it settle
HOVER = [M.Item(M.NAV_TAKEOFF, M.FRAME_LOCAL_ENU, z=1.0),             # up 1 m where it stands, hold HOVER_S
         M.Item(M.NAV_LOITER_TIME, M.FRAME_LOCAL_ENU, param1=HOVER_S, x=3.0, y=0.0, z=1.0),
         M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=3.0, y=0.0, z=0.0)]


def fly(controller: str, slug: str, which: str = "a", hover: bool = False):
    """The figure-8 (or HOVER) on the ``slug`` vehicle: (store, its rows mid-flight — 8–22 s of
    the 8, the last 5 s of the hold —, ∫(zd − z) dt at those rows: the backward-Euler sum PID
    keeps (fc/control/pid.py), from the flight's first period)."""
    dist = from_mapping(Disturbances, SCENARIO[slug], slug)
    true = dataclasses.replace(NOMINAL, disturbances=dist)
    store = ParamStore(controller, gains_path(controller, which))
    items, start, window = (HOVER, (3.0, 0.0, 0.0), (HOVER_S - 4.0, HOVER_S + 1.0)) if hover else \
        (MISSION.items, (*MISSION.start_m, 0.0), (8.0, 22.0))
    f = fly_mission(true, NOMINAL, store, items, MISSION.home, start_position_m=start)
    assert f.summary()["completed"]
    d = np.asarray(f.rows)
    mid = (d[:, COL["t_s"]] > window[0]) & (d[:, COL["t_s"]] < window[1])
    integral = np.cumsum((d[:, COL["zd_m"]] - d[:, COL["z_m"]]) * (d[1, COL["t_s"]] - d[0, COL["t_s"]]))
    return store, d[mid], integral[mid]


def mean_error(d, axis: str) -> float:
    return float(np.mean(d[:, COL[f"{axis}d_m"]] - d[:, COL[f"{axis}_m"]]))


@pytest.mark.parametrize("which", GAINS)
@pytest.mark.parametrize("controller", LAWS)
def test_mass_plus_20_percent_altitude_offset_is_the_closed_form(controller, which):
    store, d, integral = fly(controller, "mass", which, hover=which == "shipped")
    g = store.values
    mg = NOMINAL.mass_kg * NOMINAL.gravity_m_s2
    if controller == "pid":
        expected = 0.2 * mg / g["PID_Z_P"]
        if g["PID_Z_I"] != 0.0:   # integral action: P e and I ∫e share the missing weight
            e = d[:, COL["zd_m"]] - d[:, COL["z_m"]]
            share = g["PID_Z_I"] * integral
            assert np.mean(g["PID_Z_P"] * e + share) == pytest.approx(0.2 * mg, rel=1e-3)
            assert np.mean(share) > 5e-3 * 0.2 * mg    # the integral's share is more than the tolerance
            return
    elif controller == "backstepping":
        expected = 0.2 * NOMINAL.gravity_m_s2 / (1.0 + g["BS_A7"] * g["BS_A8"])
    else:
        expected = g["SMC_EPS4"] / g["SMC_K4"] * 1.2 * mg / (mg + g["SMC_SIG4"])
    assert mean_error(d, "z") == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize("which", GAINS)
@pytest.mark.parametrize("controller", LAWS)
def test_wind_is_held_by_a_downwind_offset_of_drag_over_m_kp(controller, which):
    store, d, _ = fly(controller, "wind", which)
    w = SCENARIO["wind"]
    drag_n = w["drag_linear_n_s_m"] * math.hypot(*w["wind_ned_m_s"])
    expected = drag_n / (NOMINAL.mass_kg * store.values["POS_KP"])   # wind blows toward East = +x
    assert -mean_error(d, "x") == pytest.approx(expected, rel=0.05)
