"""What every controller takes and returns: state, reference, output (z-up frame)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

from quadlib.jit import njit


class State(NamedTuple):
    """The control-model state of eq 21 and the residual rotor speed of eq 23.

    x1 φ roll, x2 φ̇, x3 θ pitch, x4 θ̇, x5 ψ yaw, x6 ψ̇ (rad, rad/s; Euler rates, not body
    rates), x7 z, x8 ż, x9 x, x10 ẋ, x11 y, x12 ẏ (m, m/s; world z-up).
    Omega_rad_s: Ω = Ω2 + Ω4 − Ω1 − Ω3 of the last rotor command, rad/s.
    """

    x: tuple
    Omega_rad_s: float = 0.0

    def finite(self) -> bool:
        """A sum is non-finite when any term is (or when finite terms overflow: also a fault)."""
        return math.isfinite(sum(self.x) + self.Omega_rad_s)


class Reference(NamedTuple):
    """What to track: position and its derivatives (world z-up), yaw and its rates.

    jerk_m_s3, snap_m_s4: the third and fourth derivatives of pos_m, used only by the
    analytic attitude references (POS_REF_MODE 1, fc.control.outer.tilt_analytic); they come
    after the other fields so a Reference built positionally keeps its meaning.
    """

    pos_m: tuple = (0.0, 0.0, 0.0)
    vel_m_s: tuple = (0.0, 0.0, 0.0)
    acc_m_s2: tuple = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    yaw_acc_rad_s2: float = 0.0
    jerk_m_s3: tuple = (0.0, 0.0, 0.0)
    snap_m_s4: tuple = (0.0, 0.0, 0.0)

    def finite(self) -> bool:
        return math.isfinite(sum(self.pos_m) + sum(self.vel_m_s) + sum(self.acc_m_s2) + self.yaw_rad
                             + self.yaw_rate_rad_s + self.yaw_acc_rad_s2 + sum(self.jerk_m_s3)
                             + sum(self.snap_m_s4))


@dataclass(frozen=True)
class AttitudeRef:
    """Inner-loop references x1d, x3d, x5d, x7d with first and second derivatives."""

    phi: tuple       # (φd, φ̇d, φ̈d)
    theta: tuple     # (θd, θ̇d, θ̈d)
    psi: tuple       # (ψd, ψ̇d, ψ̈d)
    z: tuple         # (zd, żd, z̈d)


class ControlOutput(NamedTuple):
    """U = (U1 thrust N, U2 roll force N, U3 pitch force N, U4 yaw torque N·m) of eq 22."""

    U: tuple
    memory: Any
    fault: str | None = None
    attitude_ref: AttitudeRef | None = None


@njit(cache=True)
def wrap_pi(a: float) -> float:
    """Angle in [−π, π)."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


# CPython's min/max (the first argument is kept on ties), so the compiled laws give the bits
# plain Python gives, signed zeros included; numba's own min/max may pick the other one.
@njit(cache=True)
def fmin(a: float, b: float) -> float:
    return b if b < a else a


@njit(cache=True)
def fmax(a: float, b: float) -> float:
    return b if b > a else a
