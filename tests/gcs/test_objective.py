"""GIVEN a flight's summary and log THEN the campaign's fitness is what the user chose —
the paper's total IAE by default, any index per axis with weights, effort and saturation
terms, physical limits, the mean or worst over scenarios — each checked against a hand
computation; and the flight metrics it scores are those of a log built by hand."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gcs import campaign
from gcs.objective import LIMIT_PENALTY, PENALTY, Objective, parse_limits, parse_weights
from quadlib import flightlog
from quadlib.config import ConfigError
from quadlib.flightlog import COL, COLUMNS

PER_AXIS = {"x": {"iae": 0.25, "ise": 0.01, "itae": 3.0, "itse": 0.2},
            "y": {"iae": 0.5, "ise": 0.02, "itae": 4.0, "itse": 0.3},
            "z": {"iae": 0.125, "ise": 0.005, "itae": 1.0, "itse": 0.05}}
METRICS = {"tilt_max_rad": 0.6, "tilt_rate_max_rad_s": 2.0, "saturated": 0.02, "effort": 40.0, "rmse_3d_m": 0.01}


def summary(completed=True, **over):
    total = {k: PER_AXIS["x"][k] + PER_AXIS["y"][k] + PER_AXIS["z"][k] for k in ("iae", "ise", "itae", "itse")}
    return {"completed": completed, **total, "per_axis": {**PER_AXIS, "total": total}, "metrics": dict(METRICS), **over}


def test_the_default_is_the_papers_fitness_total_iae_plus_the_penalty_for_a_failed_flight():
    assert Objective().score(summary()) == 0.875 == campaign.fitness(summary())
    assert Objective().score(summary(completed=False)) == PENALTY + 0.875
    assert Objective().score(summary(completed=False, iae=math.nan)) == PENALTY   # a flight that flew nothing
    assert Objective().is_papers and Objective().describe() == "total IAE"


def test_an_index_per_axis_with_weights_is_the_weighted_sum_by_hand():
    o = Objective(index="ise", weights=(1.0, 2.0, 0.0))
    assert o.score(summary()) == pytest.approx(0.01 + 2 * 0.02)
    assert o.describe() == "1·ISE_x + 2·ISE_y"
    assert Objective(index="itae").score(summary()) == 8.0


def test_effort_and_saturation_weights_add_their_terms():
    o = Objective(effort=0.01, saturation=10.0)
    assert o.score(summary()) == pytest.approx(0.875 + 0.01 * 40.0 + 10.0 * 0.02)


def test_a_limit_passed_adds_its_penalty_in_proportion_and_one_kept_adds_nothing():
    o = Objective(limits=(("tilt", 0.5), ("tilt_rate", 3.0), ("saturation", 0.0)))
    tilt = LIMIT_PENALTY * (1 + (0.6 - 0.5) / 0.5)       # 0.1 rad past 0.5: 120
    sat = LIMIT_PENALTY * (1 + 0.02 / 1.0)                # a zero limit counts the fraction itself: 102
    assert o.score(summary()) == pytest.approx(0.875 + tilt + sat)
    assert Objective(limits=(("tilt", 0.6),)).score(summary()) == 0.875   # on the limit is within it


def test_scenarios_combine_by_mean_or_worst():
    assert Objective().combine([1.0, 3.0, 2.0]) == 2.0
    assert Objective(robust="worst").combine([1.0, 3.0, 2.0]) == 3.0
    assert Objective().combine([0.7]) == 0.7


@pytest.mark.parametrize("kwargs, words", [
    ({"index": "rms"}, "--index: 'rms' is not one of iae, ise, itae, itse"),
    ({"weights": (0.0, 0.0, 0.0)}, "--weights: expected three finite weights"),
    ({"weights": (1.0, math.inf, 1.0)}, "--weights"),
    ({"effort": -1.0}, "--effort: the weight must be finite"),
    ({"limits": (("speed", 1.0),)}, "--limit: 'speed' is not one of tilt, tilt_rate, saturation"),
    ({"limits": (("tilt", math.nan),)}, "--limit: tilt must be finite"),
    ({"robust": "median"}, "--robust: 'median'"),
])
def test_a_bad_choice_is_refused_in_one_line_naming_the_option(kwargs, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace(")", r"\)")):
        Objective(**kwargs)


def test_limits_and_weights_parse_from_the_command_line_text():
    assert parse_limits(["tilt=0.5", "saturation=0"]) == (("tilt", 0.5), ("saturation", 0.0))
    assert parse_weights("1,1,0.5") == (1.0, 1.0, 0.5) and parse_weights(None) == (1.0, 1.0, 1.0)
    for bad, words in ((["tilt"], "expected NAME=VALUE"), (["tilt=x"], "'x' is not a number")):
        with pytest.raises(ConfigError, match=words):
            parse_limits(bad)
    with pytest.raises(ConfigError, match="three numbers"):
        parse_weights("1,2")


def test_flight_metrics_of_a_log_built_by_hand():
    n, dt = 101, 0.004
    data = np.zeros((n, len(COLUMNS)))
    data[:, COL["t_s"]] = np.arange(n) * dt
    data[:, COL["phi_rad"]], data[:, COL["theta_rad"]] = 0.3, 0.4
    data[:, COL["p_rad_s"]], data[:, COL["q_rad_s"]] = 3.0, 4.0
    ramp = 0.5 + 0.1 * np.arange(n) * dt                  # ċ = 0.1 /s on every rotor
    for c in ("c1", "c2", "c3", "c4"):
        data[:, COL[c]] = ramp
    data[:10, COL["c2"]] = 1.0                            # ten periods with rotor 2 at its maximum
    data[:, COL["x_m"]], data[:, COL["zd_m"]] = 0.03, 0.04   # a 5 cm error everywhere
    m = flightlog.flight_metrics(data)
    assert m["tilt_max_rad"] == pytest.approx(math.acos(math.cos(0.3) * math.cos(0.4)), abs=1e-15)
    assert m["tilt_rate_max_rad_s"] == pytest.approx(5.0)
    assert m["saturated"] == pytest.approx(10 / n)
    # Σ_j ċ_j² per period: three rotors at 0.1 /s while rotor 2 is held, its jump back down, then four
    jump = ((ramp[10] - 1.0) / dt) ** 2
    by_hand = (9 * 3 * 0.01 + (3 * 0.01 + jump) + 90 * 4 * 0.01) / 100
    assert m["effort"] == pytest.approx(by_hand, rel=1e-9)
    assert m["rmse_3d_m"] == pytest.approx(0.05, rel=1e-12)
