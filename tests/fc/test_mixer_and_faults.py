"""Mixer round trip and priority, command filter, non-finite input, gains files."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fc.control import Controller, ControlModel, Reference, State, load_gains, mix
from tests.fc import HAND_TUNED
from fc.control.mixer import forces_from_rotor_speeds, saturate
from fc.control.outer import CommandFilter
from quadlib.config import ConfigError
from quadlib.vehicle import load_vehicle

MODEL = ControlModel.from_params(load_vehicle())
W = MODEL.omega_max


def U_of(commands):
    return forces_from_rotor_speeds([c * W for c in commands], MODEL)


@pytest.mark.parametrize("U", [(6.4, 0.1, -0.05, 0.01), (8.0, -0.3, 0.2, -0.02), (3.0, 0.0, 0.0, 0.0)])
def test_mixer_round_trips_when_not_saturated(U):
    assert saturate(U, MODEL) == U
    assert U_of(mix(U, MODEL)) == pytest.approx(U, rel=1e-12, abs=1e-15)


def test_mixer_keeps_thrust_then_roll_pitch_and_gives_yaw_what_is_left():
    U = (11.0, 0.5, 0.0, 0.1)  # near full thrust: roll fits, yaw does not
    out = U_of(mix(U, MODEL))
    assert out[0] == pytest.approx(11.0, rel=1e-12)
    assert out[1] == pytest.approx(0.5, rel=1e-12)
    assert 0 <= out[3] < 0.1
    assert max(mix(U, MODEL)) == pytest.approx(1.0, abs=1e-12)


def test_mixer_scales_roll_and_pitch_together_when_they_do_not_fit():
    U = (6.4, 4.0, 2.0, 0.0)
    out = U_of(mix(U, MODEL))
    assert out[0] == pytest.approx(6.4, rel=1e-12)
    assert out[1] / out[2] == pytest.approx(2.0, rel=1e-9) and out[1] < 4.0
    assert min(mix(U, MODEL)) == pytest.approx(0.0, abs=1e-9)


def test_mixer_clamps_thrust_to_the_rotors_range():
    assert mix((100.0, 0, 0, 0), MODEL) == (1.0,) * 4
    assert mix((-5.0, 0, 0, 0), MODEL) == (0.0,) * 4


def test_command_filter_matches_the_continuous_step_response():
    w, dt = 30.0, 0.004
    f = CommandFilter(w, dt)
    y, yd = 0.0, 0.0
    for _ in range(25):
        y, yd, ydd = f.step(y, yd, 1.0)
    t = 25 * dt
    assert y == pytest.approx(1 - (1 + w * t) * math.exp(-w * t), rel=1e-12)
    assert yd == pytest.approx(w * w * t * math.exp(-w * t), rel=1e-12)
    assert ydd == pytest.approx(w * w * (1 - w * t) * math.exp(-w * t), rel=1e-10)


@pytest.mark.parametrize("law", ["smc", "backstepping", "pid"])
@pytest.mark.parametrize("bad", ["state", "reference"])
def test_non_finite_input_reports_a_fault_and_commands_a_safe_output(law, bad):
    c = Controller(law, load_gains(law), MODEL, 0.004)
    x = [0.0] * 12
    x[6] = 2.0
    ref = Reference(pos_m=(0, 0, 2))
    if bad == "state":
        x[1] = math.nan
    else:
        ref = Reference(pos_m=(0, math.inf, 2))
    mem = c.initial_memory()
    out = c.update(State(x=tuple(x)), ref, mem)
    assert out.fault and bad in out.fault
    cmd = mix(out.U, MODEL)
    assert all(math.isfinite(v) for v in cmd)
    assert out.memory is mem
    assert forces_from_rotor_speeds([v * W for v in cmd], MODEL)[0] == pytest.approx(MODEL.m * MODEL.g)


@pytest.mark.parametrize("law, edit, key, reason", [
    ("smc", ("K1: 6.0", ""), "K1", "missing"),
    ("smc", ("K1: 6.0", "K1: -6.0"), "K1", "negative"),
    ("smc", ("eps4: 0.5", "eps4: 0"), "eps4", "greater than zero"),
    ("backstepping", ("alpha3: 8.0", "alpha3: .nan"), "alpha3", "finite"),
    ("pid", ("N: 50.0", "N: 50.0\nQ_z: 1"), "Q_z", "unknown"),
    ("pid", ("P_z: 5.9", "P_z: fast"), "P_z", "number"),
])
def test_bad_gains_file_is_refused_naming_the_entry(tmp_path, law, edit, key, reason):
    path = tmp_path / "g.yaml"
    path.write_text((HAND_TUNED / f"{law}.yaml").read_text().replace(*edit))
    with pytest.raises(ConfigError) as err:
        load_gains(law, path)
    msg = str(err.value)
    assert "\n" not in msg and key in msg and reason in msg


def test_every_shipped_gains_file_loads():
    for law in ("smc", "backstepping", "pid"):
        g = load_gains(law)
        assert all(np.isfinite(v) for k, v in vars(g).items() if k != "outer_loop")
