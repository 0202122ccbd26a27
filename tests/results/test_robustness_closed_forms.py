"""The robustness table explained by closed forms: each controller's shipped (PSO-tuned)
gains flown in process on the off-nominal vehicles of ``gcs reproduce``, with the
controller keeping the nominal model. Mid-flight, where the figure-8 asks for no climb:
- true mass +20 %: the steady altitude error each law leaves without integral action,
  PID  e = 0.2 m g / P_z (its hover feed-forward uses the nominal mass; less with I_z > 0),
  backstepping  e = 0.2 g / (1 + α7 α8)  (z7 + g − α7(z8 + α7 z7) − α8 z8 = 1.2 g, z8 = −α7 z7),
  SMC  e = ε4/K4 · 1.2 m g / (m g + σ4)  (inside the boundary layer, eq 30);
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
from quadlib.config import from_mapping
from quadlib.flightlog import COL
from quadlib.vehicle import Disturbances, load_vehicle

NOMINAL = load_vehicle()
MISSION = missionfile.load(reproduce.MISSION)
SCENARIO = {slug: dist for slug, _, dist in reproduce.SCENARIOS}


def fly(controller: str, slug: str):
    dist = from_mapping(Disturbances, SCENARIO[slug], slug)
    true = dataclasses.replace(NOMINAL, disturbances=dist)
    store = ParamStore(controller)
    f = fly_mission(true, NOMINAL, store, MISSION.items, MISSION.home, start_position_m=(*MISSION.start_m, 0.0))
    assert f.summary()["completed"]
    d = np.asarray(f.rows)
    mid = (d[:, COL["t_s"]] > 8.0) & (d[:, COL["t_s"]] < 22.0)
    return store, d[mid]


def mean_error(d, axis: str) -> float:
    return float(np.mean(d[:, COL[f"{axis}d_m"]] - d[:, COL[f"{axis}_m"]]))


@pytest.mark.parametrize("controller", ["pid", "backstepping", "smc"])
def test_mass_plus_20_percent_altitude_offset_is_the_closed_form(controller):
    store, d = fly(controller, "mass")
    g = {p: store.values[p] for p in store.values}
    mg = NOMINAL.mass_kg * NOMINAL.gravity_m_s2
    if controller == "pid":
        expected = 0.2 * mg / g["PID_Z_P"]
        if g["PID_Z_I"] != 0.0:   # integral action: the offset it would have is being worked off
            assert 0.0 < mean_error(d, "z") < 0.9 * expected
            return
    elif controller == "backstepping":
        expected = 0.2 * NOMINAL.gravity_m_s2 / (1.0 + g["BS_A7"] * g["BS_A8"])
    else:
        expected = g["SMC_EPS4"] / g["SMC_K4"] * 1.2 * mg / (mg + g["SMC_SIG4"])
    assert mean_error(d, "z") == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize("controller", ["pid", "backstepping", "smc"])
def test_wind_is_held_by_a_downwind_offset_of_drag_over_m_kp(controller):
    store, d = fly(controller, "wind")
    w = SCENARIO["wind"]
    drag_n = w["drag_linear_n_s_m"] * math.hypot(*w["wind_ned_m_s"])
    expected = drag_n / (NOMINAL.mass_kg * store.values["POS_KP"])   # wind blows toward East = +x
    assert -mean_error(d, "x") == pytest.approx(expected, rel=0.05)
