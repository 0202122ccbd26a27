"""GIVEN a yawed, moving vehicle THEN the shared outer loop (eq 41–42) asks for the tilt a
hand computation gives, with both the position and the velocity term, rotated by ψ; a
position error large enough saturates it on the ±0.5 rad clamp, in the readable law and
in the compiled step that flies, and the first step's filtered command is that clamp."""
from __future__ import annotations

import math

import pytest

from fc.control import Controller, ControlModel, Reference, load_gains, outer
from fc.control.gains import OuterLoopGains
from fc.control.types import State
from fc.step import control_step, control_step_plain
from quadlib import frames
from quadlib.simlink import VehicleSample, f32s
from quadlib.vehicle import load_vehicle

MODEL = ControlModel.from_params(load_vehicle())
m, g = 0.65, 9.81


def state(psi, pos, vel):
    """x1..x12 with yaw ψ, position (x, y) and velocity (ẋ, ẏ), level at 2 m."""
    return State(x=(0.0, 0.0, 0.0, 0.0, psi, 0.0, 2.0, 0.0, pos[0], vel[0], pos[1], vel[1]))


def test_tilt_by_hand_at_a_yawed_moving_state():
    # GIVEN ψ = 0.7 rad, 0.1 m East and 0.05 m South of the reference, moving (0.2, −0.1) m/s
    # against a reference moving (0.5, 0.3) m/s and accelerating (0.1, −0.2) m/s²
    gains = OuterLoopGains(kp=2.0, kd=1.5)
    s = state(0.7, (1.1, 2.95), (0.2, -0.1))
    ref = Reference(pos_m=(1.0, 3.0, 2.0), vel_m_s=(0.5, 0.3, 0.0), acc_m_s2=(0.1, -0.2, 0.0))
    U1 = 7.0
    # THEN ẍc = 0.1 + 1.5 (0.5 − 0.2) + 2 (1.0 − 1.1) = 0.35, ÿc = −0.2 + 1.5 (0.3 + 0.1) + 2 (3.0 − 2.95) = 0.5
    ax, ay = 0.35, 0.5
    k = m / U1
    phi = k * (math.sin(0.7) * ax - math.cos(0.7) * ay)
    theta = k * (math.cos(0.7) * ax + math.sin(0.7) * ay)
    # on paper: k = 0.65/7 = 0.092857, sin 0.7 = 0.644218, cos 0.7 = 0.764842
    assert (phi, theta) == pytest.approx((0.092857 * -0.156945, 0.092857 * 0.589804), abs=1e-6)
    assert outer.desired_tilt(s, ref, U1, gains, MODEL) == pytest.approx((phi, theta), rel=1e-12)


def test_the_divisor_is_floored_at_half_the_weight():
    gains = OuterLoopGains(kp=2.0, kd=1.0)
    s = state(0.0, (0.0, 0.0), (0.0, 0.0))
    ref = Reference(pos_m=(0.05, 0.0, 2.0))
    # ẍc = 2 · 0.05 = 0.1; with U1 = 0.1 N the floor mg/2 = 3.188 N divides instead
    assert outer.desired_tilt(s, ref, 0.1, gains, MODEL)[1] == pytest.approx(m * 0.1 / (0.5 * m * g), rel=1e-12)


@pytest.mark.parametrize("psi", [0.0, 0.9, -2.5])
def test_a_large_position_error_saturates_both_tilts_on_half_a_radian(psi):
    gains = OuterLoopGains()
    assert gains.tilt_max == 0.5       # the README's clamp
    s = state(psi, (0.0, 0.0), (0.0, 0.0))
    # 20 m away along the body's −y and +x at this yaw: φd → +∞·, θd → +∞ before the clamp
    east = 20.0 * (math.cos(psi) + math.sin(psi))
    north = 20.0 * (math.sin(psi) - math.cos(psi))
    got = outer.desired_tilt(s, Reference(pos_m=(east, north, 2.0)), m * g, gains, MODEL)
    assert got == (0.5, 0.5)
    got = outer.desired_tilt(s, Reference(pos_m=(-east, -north, 2.0)), m * g, gains, MODEL)
    assert got == (-0.5, -0.5)


def sample_at(pos_ned, yaw):
    q = frames.quat_enu_flu_to_ned_frd(*frames.quat_from_euler_zyx(0.0, 0.0, yaw))
    return VehicleSample(0, tuple(f32s(pos_ned)), (0.0, 0.0, 0.0), tuple(f32s(q)), (0.0, 0.0, 0.0), False, False)


@pytest.mark.parametrize("law", ["pid", "backstepping", "smc"])
def test_the_flying_step_clamps_a_10_m_step_to_half_a_radian(law):
    # GIVEN hover at (0, 0, 2) z-up and a reference 10 m East: ẍc = 2 · 10 = 20 m/s², far
    # past g tan 0.5 = 5.4 m/s². WHEN one control step runs THEN the filter starts from the
    # clamped raw command, so θd = 0.5 exactly and φd = 0 (ψ = 0: East is the body's x).
    controller = Controller(law, load_gains(law), MODEL, 0.004)
    ref = Reference(pos_m=(10.0, 0.0, 2.0))
    plain = control_step_plain(controller, sample_at((0.0, 0.0, -2.0), 0.0), ref, controller.initial_memory())
    assert plain.output.attitude_ref.theta[0] == pytest.approx(0.5, abs=1e-15)
    assert plain.output.attitude_ref.phi[0] == pytest.approx(0.0, abs=1e-15)
    flown = control_step(controller, sample_at((0.0, 0.0, -2.0), 0.0), ref, controller.initial_memory())
    phi, phi_rate, theta, theta_rate = flown.output.memory.filt
    assert (phi, theta) == pytest.approx((0.0, 0.5), abs=1e-15)
    assert (phi_rate, theta_rate) == pytest.approx((0.0, 0.0), abs=1e-12)
    # and the clamp holds step after step while the error lasts: the filter settles on 0.5
    memory = flown.output.memory
    for _ in range(250):
        memory = control_step(controller, sample_at((0.0, 0.0, -2.0), 0.0), ref, memory).output.memory
    assert memory.filt[2] == pytest.approx(0.5, abs=1e-12)
