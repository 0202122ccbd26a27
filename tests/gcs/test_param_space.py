"""GIVEN a bounds file and ``--params`` globs THEN the campaign tunes exactly the parameters
named, in the file's order, by their MAVLink names; the paper's space (no --params) is the
law's own gains as before; a log-scale entry is searched in log10 and flown at its value;
``--set`` holds a parameter for every trial; each bad request is refused in one line."""
from __future__ import annotations


import numpy as np
import pytest

from gcs import campaign
from gcs.pso import PSO, PSOConfig
from quadlib.config import ConfigError
from quadlib.params import section_params
from quadlib.simlink import f32


def bounds(tmp_path, text: str):
    p = tmp_path / "b.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("law", ["smc", "backstepping", "pid"])
def test_without_params_the_space_is_the_laws_own_gains_in_the_files_order(law):
    space = campaign.load_bounds(law)
    own = [p.name for p in section_params(law) if p.name != "PID_N"]   # PID's N is not tuned (Table 1)
    assert list(space.names) == own and space.scale == ()
    assert "scale" not in space.describe()          # recorded as before: old campaigns still resume


def test_globs_pick_the_named_parameters_with_their_bounds_in_the_files_order():
    space = campaign.load_bounds("smc", None, ["POS_FILT_W", "SMC_K?", "POS_K*"])
    assert space.names == ("SMC_K1", "SMC_K2", "SMC_K3", "SMC_K4", "POS_KP", "POS_KD", "POS_FILT_W")
    assert space.keys[-3:] == ("kp", "kd", "omega_f")
    assert (space.lower[-3:], space.upper[-3:]) == ((0.5, 0.5, 10.0), (25.0, 10.0, 200.0))


def test_bounds_by_mavlink_name_and_by_gains_key_are_the_same_entry(tmp_path):
    a = campaign.load_bounds("pid", bounds(tmp_path, "P_phi: [1, 2]\nPOS_KP: [1, 9]\n"), ["PID_ROLL_P", "POS_KP"])
    b = campaign.load_bounds("pid", bounds(tmp_path, "PID_ROLL_P: [1, 2]\nkp: [1, 9]\n"), ["PID_ROLL_P", "POS_KP"])
    assert a == b and a.names == ("PID_ROLL_P", "POS_KP")


def test_a_log_scale_entry_is_searched_in_log10_and_flown_at_its_value(tmp_path):
    space = campaign.load_bounds("smc", bounds(tmp_path, "K1: [0.1, 100, log]\nK2: [1, 20]\n"))
    lo, hi = space.search_bounds()
    assert lo == [-1.0, 1.0] and hi == [2.0, 20.0]
    assert space.params([1.5, 7.0]) == {"SMC_K1": f32(10 ** 1.5), "SMC_K2": f32(7.0)}
    assert space.params(hi)["SMC_K1"] == f32(100.0) and space.params(lo)["SMC_K1"] == f32(0.1)   # the ends exactly
    # the swarm's first positions are uniform in log10: their own generator, by hand
    swarm = PSO(lo, hi, PSOConfig(particles=4, iterations=1, seed=3)).start()
    u = np.random.Generator(np.random.PCG64(3)).random((4, 2))
    assert [space.params(x)["SMC_K1"] for x in swarm.x] == [f32(10 ** (-1.0 + 3.0 * r)) for r in u[:, 0]]


@pytest.mark.parametrize("text, params, words", [
    ("K1: [1, 2]\n", ["SMC_Q*"], "--params: 'SMC_Q*' matches no tunable parameter of smc"),
    ("K1: [1, 2]\n", ["BS_A1"], "(BS_A1 cannot be tuned for it)"),
    ("K1: [1, 2]\n", ["POS_REF_MODE"], "(POS_REF_MODE cannot be tuned for it)"),
    ("K1: [1, 2]\n", ["SMC_K1", "POS_KP"], "b.yaml: no bounds for POS_KP: add e.g. `POS_KP: [lower, upper]`"),
    ("alpha1: [1, 2]\n", None, "b.yaml: alpha1: a gain of backstepping, not of smc"),
    ("POS_REF_MODE: [0, 1]\n", None, "b.yaml: POS_REF_MODE: POS_REF_MODE is an integer: fix it with --set"),
    ("MIS_ACCEL: [0.5, 1]\n", None, "b.yaml: MIS_ACCEL: not a flight-controller gain"),
    ("K1: [1, 2, cubic]\n", None, "b.yaml: K1: the third entry is the search scale, lin or log, not 'cubic'"),
    ("K1: [0, 2, log]\n", None, "b.yaml: K1: a log scale needs a lower bound above 0"),
    ("K1: [1, 2]\nSMC_K1: [1, 3]\n", None, "b.yaml: SMC_K1: bounds given twice"),
    ("POS_KP: [1, 2]\n", None, "b.yaml: no parameters to tune"),
])
def test_a_bad_space_is_refused_in_one_line(tmp_path, text, params, words):
    with pytest.raises(ConfigError) as err:
        campaign.load_bounds("smc", bounds(tmp_path, text), params)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_set_holds_parameters_checked_against_their_ranges():
    assert campaign.parse_fixed("smc", ["POS_REF_MODE=1", "POS_TILT_MAX=0.4"]) == {"POS_REF_MODE": 1.0,
                                                                                  "POS_TILT_MAX": f32(0.4)}
    for bad, words in ((["POS_KP"], "--set: expected NAME=VALUE"), (["NOPE=1"], "--set: NOPE: unknown parameter"),
                       (["BS_A1=2"], "--set: BS_A1: a gain of backstepping, not of smc"),
                       (["CTRL_TYPE=0"], "the law is --controller"),
                       (["POS_REF_MODE=0.5"], "POS_REF_MODE must be an integer"),
                       (["POS_KP=99"], "POS_KP = 99 is outside [0, 50]"), (["POS_KP=nan"], "POS_KP must be finite")):
        with pytest.raises(ConfigError, match=words.replace("[", r"\[").replace("]", r"\]")):
            campaign.parse_fixed("smc", bad)
