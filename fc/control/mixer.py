"""Mixer: U1..U4 → rotor speeds by inverting eq 22, with saturation to [0, Ω_max].

Unsaturated, Ω_j² = U1/4c ∓ U3/2c (rotors 1, 3) or ∓ U2/2c (rotors 2, 4) ∓ U4/4d, which
eq 22 maps back to U exactly. Priority when a rotor would leave [0, Ω_max]:
1. thrust: U1 is clamped to [0, 4 c Ω_max²] and then kept;
2. roll and pitch: U2 and U3 are scaled down together, keeping their ratio, until every
   rotor fits with no yaw;
3. yaw: U4 is clamped to what the remaining headroom allows.
Output: Ω_j / Ω_max for rotors 1..4, the simulator's actuator contract.
"""
from __future__ import annotations

import math

from fc.control import types
from fc.control.model import ControlModel
from fc.control.types import fmax, fmin
from quadlib.jit import cache_follows, njit


@njit(cache=True)
def speeds_squared(U1, U2, U3, U4, c, d):
    """Ω_j² of the unsaturated inverse of eq 22, rotors 1..4."""
    t = U1 / (4.0 * c)
    r = U2 / (2.0 * c)
    p = U3 / (2.0 * c)
    y = U4 / (4.0 * d)
    return (t - p - y, t - r + y, t + p - y, t + r + y)


def rotor_speeds_squared(U, model: ControlModel) -> tuple:
    """Ω_j² of the unsaturated inverse of eq 22."""
    return speeds_squared(U[0], U[1], U[2], U[3], model.c, model.d)


def forces_from_rotor_speeds(omega, model: ControlModel) -> tuple:
    """eq 22: U from Ω."""
    s = [o * o for o in omega]
    return (model.c * sum(s), model.c * (s[3] - s[1]), model.c * (s[2] - s[0]),
            model.d * (s[1] + s[3] - s[0] - s[2]))


@njit(cache=True)
def saturated(U1, U2, U3, U4, c, d, W):
    """U after the priority above, with W = Ω_max²: what the rotors can actually produce."""
    U1 = fmin(fmax(U1, 0.0), 4.0 * c * W)
    t = U1 / (4.0 * c)
    tilt = (-U3 / (2.0 * c), -U2 / (2.0 * c), U3 / (2.0 * c), U2 / (2.0 * c))
    k = 1.0
    for a in tilt:  # largest k in [0, 1] with 0 ≤ t + k a ≤ W for every rotor
        if a > 0.0:
            k = fmin(k, (W - t) / a)
        elif a < 0.0:
            k = fmin(k, t / -a)
    k = fmax(k, 0.0)
    lo, hi = -math.inf, math.inf  # bounds on y = U4/4d with 0 ≤ t + k a ∓ y ≤ W
    for j in range(4):
        b = t + k * tilt[j]
        if j % 2 == 1:   # rotors 2 and 4 add y
            lo, hi = fmax(lo, -b), fmin(hi, W - b)
        else:
            lo, hi = fmax(lo, b - W), fmin(hi, b)
    y = fmin(fmax(U4 / (4.0 * d), lo), hi) if lo <= hi else 0.0
    return (U1, k * U2, k * U3, 4.0 * d * y)


def saturate(U, model: ControlModel) -> tuple:
    """U after the priority above: what the rotors can actually produce."""
    return saturated(U[0], U[1], U[2], U[3], model.c, model.d, model.omega_max ** 2)


@njit(cache=True)
def command(speed_squared, omega_max):
    """One rotor's normalised command Ω_j / Ω_max in [0, 1] from its Ω_j²."""
    return fmin(math.sqrt(fmax(speed_squared, 0.0)) / omega_max, 1.0)


def mix(U, model: ControlModel) -> tuple:
    """Normalised rotor commands Ω_j / Ω_max in [0, 1] for rotors 1..4."""
    sq = rotor_speeds_squared(saturate(U, model), model)
    return tuple(command(s, model.omega_max) for s in sq)


def residual_speed(commands, model: ControlModel) -> float:
    """Ω = Ω2 + Ω4 − Ω1 − Ω3 (eq 23) of normalised commands, rad/s."""
    c1, c2, c3, c4 = commands
    return model.omega_max * (c2 + c4 - c1 - c3)


cache_follows(__name__, types)   # the compiled functions here inline these modules' code
