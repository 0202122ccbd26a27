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

from fc.control.model import ControlModel


def rotor_speeds_squared(U, model: ControlModel) -> tuple:
    """Ω_j² of the unsaturated inverse of eq 22."""
    U1, U2, U3, U4 = U
    t = U1 / (4.0 * model.c)
    r = U2 / (2.0 * model.c)
    p = U3 / (2.0 * model.c)
    y = U4 / (4.0 * model.d)
    return (t - p - y, t - r + y, t + p - y, t + r + y)


def forces_from_rotor_speeds(omega, model: ControlModel) -> tuple:
    """eq 22: U from Ω."""
    s = [o * o for o in omega]
    return (model.c * sum(s), model.c * (s[3] - s[1]), model.c * (s[2] - s[0]),
            model.d * (s[1] + s[3] - s[0] - s[2]))


def saturate(U, model: ControlModel) -> tuple:
    """U after the priority above: what the rotors can actually produce."""
    U1, U2, U3, U4 = U
    W = model.omega_max ** 2
    U1 = min(max(U1, 0.0), 4.0 * model.c * W)
    t = U1 / (4.0 * model.c)
    tilt = (-U3 / (2.0 * model.c), -U2 / (2.0 * model.c), U3 / (2.0 * model.c), U2 / (2.0 * model.c))
    k = 1.0
    for a in tilt:  # largest k in [0, 1] with 0 ≤ t + k a ≤ W for every rotor
        if a > 0.0:
            k = min(k, (W - t) / a)
        elif a < 0.0:
            k = min(k, t / -a)
    k = max(k, 0.0)
    base = [t + k * a for a in tilt]
    lo, hi = -math.inf, math.inf  # bounds on y = U4/4d with 0 ≤ base ∓ y ≤ W
    for b, sign in zip(base, (-1.0, 1.0, -1.0, 1.0)):
        if sign > 0.0:
            lo, hi = max(lo, -b), min(hi, W - b)
        else:
            lo, hi = max(lo, b - W), min(hi, b)
    y = min(max(U4 / (4.0 * model.d), lo), hi) if lo <= hi else 0.0
    return (U1, k * U2, k * U3, 4.0 * model.d * y)


def mix(U, model: ControlModel) -> tuple:
    """Normalised rotor commands Ω_j / Ω_max in [0, 1] for rotors 1..4."""
    sq = rotor_speeds_squared(saturate(U, model), model)
    top = model.omega_max
    return tuple(min(math.sqrt(max(s, 0.0)) / top, 1.0) for s in sq)


def residual_speed(commands, model: ControlModel) -> float:
    """Ω = Ω2 + Ω4 − Ω1 − Ω3 (eq 23) of normalised commands, rad/s."""
    c1, c2, c3, c4 = commands
    return model.omega_max * (c2 + c4 - c1 - c3)
