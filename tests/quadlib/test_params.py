"""GIVEN the parameter table (quadlib.params) THEN it is the one statement of every gain:
the laws' gains dataclasses have exactly its keys with its units and ranges, the
compiled kernel's slots follow the same fields, and a gains file is read against it alone
— an unknown key at any depth (a typo inside ``outer_loop:`` too) names file and key."""
from __future__ import annotations

import dataclasses

import pytest

from fc import compiled_step as kernel
from fc.control.gains import GAINS_TYPES, OuterLoopGains, gains_from_params, load_gains
from quadlib.config import ConfigError
from quadlib.params import BY_NAME, CONTROLLERS, OUTER_LOOP, PARAMS, gains_file_to_params, section_params


@pytest.mark.parametrize("law", CONTROLLERS)
def test_each_gains_dataclass_is_made_of_its_rows(law):
    fields = [f for f in dataclasses.fields(GAINS_TYPES[law]) if f.name != "outer_loop"]
    assert [f.name for f in fields] == [p.key for p in section_params(law)]
    assert all(f.metadata["param"] is BY_NAME[f.metadata["param"].name] for f in fields)
    assert list(kernel.LAW_GAINS[law]) == [f.name for f in fields]          # the kernel's slot order
    assert [f.name for f in dataclasses.fields(OuterLoopGains)] == [p.key for p in section_params(OUTER_LOOP)]


def test_every_gain_row_has_a_unit_a_range_and_a_meaning():
    gains = [p for p in PARAMS if p.section]
    assert len(gains) == 12 + 8 + 13 + 5      # + kp, kd, ωf, tilt clamp, reference mode
    for p in gains:
        assert p.unit and p.doc and p.min < p.max and p.key


def test_gains_round_trip_through_parameter_values():
    g = load_gains("smc")
    values = {p.name: getattr(g, p.key) for p in section_params("smc")}
    values.update({"POS_KP": 3.0, "POS_KD": 1.5})
    back = gains_from_params("smc", values)
    assert back.K1 == g.K1 and back.outer_loop.kp == 3.0 and back.outer_loop.kd == 1.5


def test_an_outer_loop_key_a_file_leaves_out_is_eq_42s_default_not_the_shipped_files():
    """A campaign's best.yaml from before POS_FILT_W existed flies the 30 rad/s it was tuned
    with, whatever outer loop fc/gains ships (the study's (c) gains have their own)."""
    import yaml

    from fc.control.gains import GAINS_DIR

    shipped = yaml.safe_load((GAINS_DIR / "pid.yaml").read_text())
    law = {k: v for k, v in shipped.items() if k != OUTER_LOOP}
    got = gains_file_to_params("pid", {**law, OUTER_LOOP: {"kp": 2.0}}, "old.yaml")
    assert shipped[OUTER_LOOP]["omega_f"] != 30.0
    assert {n: got[n] for n in ("POS_KP", "POS_KD", "POS_FILT_W", "POS_TILT_MAX", "POS_REF_MODE")} == \
        {"POS_KP": 2.0, "POS_KD": 1.0, "POS_FILT_W": 30.0, "POS_TILT_MAX": 0.5, "POS_REF_MODE": 0}


@pytest.mark.parametrize("edit, words", [
    ({"outer_loop": {"kpp": 2.0}}, "g.yaml: outer_loop.kpp: unknown key"),
    ({"outer_loop": 3}, "g.yaml: outer_loop: expected a section"),
    ({"K9": 1.0}, "g.yaml: K9: unknown key for smc"),
    ({"K1": -1.0}, "g.yaml: K1: "),
    ({"outer_loop": {"kp": 99.0}}, "g.yaml: outer_loop.kp: POS_KP = 99 is outside [0, 50]"),
    ({"outer_loop": {"omega_f": 0.5}}, "g.yaml: outer_loop.omega_f: POS_FILT_W = 0.5 is outside [1, 1000]"),
    ({"outer_loop": {"ref_mode": 0.5}}, "g.yaml: outer_loop.ref_mode: POS_REF_MODE must be an integer"),
])
def test_a_bad_gains_file_names_the_file_and_the_key(edit, words):
    mapping = {k: getattr(load_gains("smc"), k) for k in (p.key for p in section_params("smc"))}
    mapping.update(edit)
    with pytest.raises(ConfigError, match=words.replace("[", r"\[").replace("]", r"\]")):
        gains_file_to_params("smc", mapping, "g.yaml")
