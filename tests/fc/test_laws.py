"""Each law against the paper's formulas evaluated by hand at non-trivial states."""
from __future__ import annotations

import math

import pytest

from fc.control import backstepping, pid, smc
from fc.control.gains import BacksteppingGains, PIDGains, SMCGains
from fc.control.model import ControlModel
from fc.control.types import AttitudeRef, State
from quadlib.vehicle import load_vehicle

MODEL = ControlModel.from_params(load_vehicle())
m, g, Ix, Iy, Iz, JR, l = 0.65, 9.81, 7.5e-3, 7.5e-3, 1.3e-2, 6e-5, 0.23
SMC = SMCGains(K1=6, K2=5, K3=3, K4=4, eps1=1.5, eps2=1.2, eps3=1.0, eps4=0.5,
               sigma1=0.6, sigma2=0.5, sigma3=0.1, sigma4=4.0)
BS = BacksteppingGains(alpha1=8, alpha2=7, alpha3=6, alpha4=5, alpha5=4, alpha6=3, alpha7=2.5, alpha8=1.5)

# x1 φ, x2 φ̇, x3 θ, x4 θ̇, x5 ψ, x6 ψ̇, x7 z, x8 ż, x9..x12
STATE = State(x=(0.1, -0.2, -0.05, 0.3, 0.2, 0.1, 1.8, 0.4, 0, 0, 0, 0), Omega_rad_s=12.0)
REF = AttitudeRef(phi=(0.05, 0.1, 0.2), theta=(0.02, -0.1, 0.3), psi=(0.0, 0.0, 0.0), z=(2.0, 0.5, 0.1))


def test_coefficients_follow_eq20_and_the_vehicle_file():
    assert (MODEL.a1, MODEL.a2, MODEL.a3, MODEL.a4, MODEL.a5) == pytest.approx(
        ((Iy - Iz) / Ix, -JR / Ix, (Iz - Ix) / Iy, JR / Iy, (Ix - Iy) / Iz))
    assert (MODEL.b1, MODEL.b2, MODEL.b3) == pytest.approx((l / Ix, l / Iy, 1 / Iz))


def test_smc_attitude_matches_eq38_by_hand():
    (U2, U3, U4), _ = smc.attitude(STATE, REF, SMC, MODEL, None, 0.004)
    # roll: e1 = 0.05, e2 = −0.3, S1 = 6·0.05 − 0.3 = 0 → inside the layer, U2 = 0
    assert U2 == pytest.approx(0.0, abs=1e-12)
    # pitch: e3 = −0.07, e4 = 0.4, S3 = 5(−0.07) + 0.4 = 0.05, S3/ε2 = 0.041667 (inside)
    a3x2x6 = (Iz - Ix) / Iy * (-0.2) * 0.1
    a4 = JR / Iy * 12.0 * (-0.2)
    beta3 = abs(5 * 0.4 + a3x2x6 + a4 - 0.3) / (l / Iy) + 0.5
    assert U3 == pytest.approx(-beta3 * 0.05 / 1.2, rel=1e-12)
    # on paper: |2.0 − 0.014667 − 0.0192 − 0.3| / 30.6667 + 0.5 = 0.554330; × 0.05/1.2
    assert U3 == pytest.approx(-0.0230971, rel=1e-5)
    # yaw: e5 = 0.2, e6 = 0.1, S5 = 0.7 (inside); β4 = |0.3 + a5·x2·x4| Iz + 0.1, a5 = 0
    assert U4 == pytest.approx(-(0.3 * Iz + 0.1) * 0.7, rel=1e-12)


@pytest.mark.parametrize("z, zdot, branch", [(1.0, 0.0, +1), (3.0, 0.0, -1), (1.95, 0.55, 0)])
def test_smc_altitude_switches_on_both_sides_of_the_boundary_layer(z, zdot, branch):
    s = State(x=(0.1, 0, -0.05, 0, 0, 0, z, zdot, 0, 0, 0, 0))
    U1, _ = smc.altitude(s, REF, SMC, MODEL, None, 0.004)
    e7, e8 = z - 2.0, zdot - 0.5
    S7 = 4 * e7 + e8
    beta1 = abs(4 * e8 - g - 0.1) / (math.cos(0.1) * math.cos(-0.05) / m) + 4.0
    if branch == +1:    # far below: S7/ε4 < −1, full β1
        assert S7 / 0.5 < -1 and U1 == pytest.approx(beta1, rel=1e-12)
    elif branch == -1:  # far above: −β1 < 0, clamped to zero thrust
        assert S7 / 0.5 > 1 and U1 == 0.0
    else:
        assert abs(S7 / 0.5) <= 1 and U1 == pytest.approx(-beta1 * S7 / 0.5, rel=1e-12)


def test_smc_roll_saturates_outside_the_boundary_layer():
    s = State(x=(0.5, 0.0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0))
    (U2, _, _), _ = smc.attitude(s, REF, SMC, MODEL, None, 0.004)
    beta2 = abs(6 * (0 - 0.1) - 0.2) / (l / Ix) + 0.6   # x4 = x6 = 0
    assert U2 == pytest.approx(-beta2, rel=1e-12)        # S1 = 6·0.45 − 0.1 > ε1


def test_backstepping_matches_eq42_by_hand():
    U1, _ = backstepping.altitude(STATE, REF, BS, MODEL, None, 0.004)
    z7 = 2.0 - 1.8
    z8 = 0.4 - 0.5 - 2.5 * z7
    want = m / (math.cos(0.1) * math.cos(-0.05)) * (z7 + g - 2.5 * (z8 + 2.5 * z7) - 1.5 * z8 + 0.1)
    assert U1 == pytest.approx(want, rel=1e-12)
    (U2, U3, U4), _ = backstepping.attitude(STATE, REF, BS, MODEL, None, 0.004)
    z1 = 0.05 - 0.1
    z2 = -0.2 - 0.1 - 8 * z1
    a1 = (Iy - Iz) / Ix
    want2 = (z1 - a1 * 0.3 * 0.1 - (-JR / Ix) * 0.3 * 12.0 - 8 * (z2 + 8 * z1) - 7 * z2 + 0.2) / (l / Ix)
    assert U2 == pytest.approx(want2, rel=1e-12)
    z3 = 0.02 + 0.05
    z4 = 0.3 + 0.1 - 6 * z3
    a3 = (Iz - Ix) / Iy
    want3 = (z3 - a3 * -0.2 * 0.1 - JR / Iy * -0.2 * 12.0 - 6 * (z4 + 6 * z3) - 5 * z4 + 0.3) / (l / Iy)
    assert U3 == pytest.approx(want3, rel=1e-12)
    z5 = -0.2
    z6 = 0.1 - 0 - 4 * z5
    assert U4 == pytest.approx((z5 - 4 * (z6 + 4 * z5) - 3 * z6) * Iz, rel=1e-12)


def test_pid_matches_the_discretised_transfer_function():
    gains = PIDGains(P_phi=2, I_phi=0.5, D_phi=0.4, P_theta=0, I_theta=0, D_theta=0, P_psi=0, I_psi=0,
                     D_psi=0, P_z=6, I_z=2, D_z=3, N=50)
    dt = 0.004
    mem = pid.INITIAL_MEMORY
    U1, mem = pid.altitude(STATE, REF, gains, MODEL, mem, dt)
    e7 = 0.2
    ff = m * g / (math.cos(0.1) * math.cos(-0.05))
    assert U1 == pytest.approx(ff + 6 * e7 + 2 * e7 * dt, rel=1e-12)  # no derivative kick
    (U2, _, _), mem = pid.attitude(STATE, REF, gains, MODEL, mem, dt)
    e1 = -0.05
    assert U2 == pytest.approx(2 * e1 + 0.5 * e1 * dt, rel=1e-12)
    # second step, error moved: derivative = D N (e − f), f = e_prev after one exact filter step
    s2 = State(x=(0.08,) + STATE.x[1:], Omega_rad_s=12.0)
    (U2b, _, _), _ = pid.attitude(s2, REF, gains, MODEL, mem, dt)
    e1b = -0.03
    f = e1  # a·f + (1−a)·e with f = e = e1
    assert U2b == pytest.approx(2 * e1b + 0.5 * (e1 + e1b) * dt + 0.4 * 50 * (e1b - f), rel=1e-12)


def test_sat_is_identity_inside_and_sign_outside():
    assert [smc.sat(s) for s in (-3.0, -1.0, -0.25, 0.0, 0.7, 1.0, 2.0)] == [-1, -1, -0.25, 0, 0.7, 1, 1]
