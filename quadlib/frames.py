"""Conversions between the paper's frames and MAVLink's, the only place they happen.

Paper (inside sitl/ and fc/control): world x East, y North, z Up; body x forward,
y left, z up (FLU). MAVLink: world North-East-Down; body forward-right-down (FRD).
Quaternions are (w, x, y, z), Hamilton convention, rotating body vectors into the world.
"""
from __future__ import annotations

import math

from quadlib.jit import njit

_S = math.sqrt(0.5)

# Compiled, so the flight controller's and the simulator's kernels call these very texts;
# typed float64, so a caller's float32 or int arguments are widened first, as in Python.
_V3 = "UniTuple(float64, 3)(float64, float64, float64)"
_Q4 = "UniTuple(float64, 4)(float64, float64, float64, float64)"
_E3Q = "UniTuple(float64, 3)(float64, float64, float64, float64)"
_Q3 = "UniTuple(float64, 4)(float64, float64, float64)"
_R9 = "UniTuple(float64, 9)(float64, float64, float64, float64)"


@njit(_V3, cache=True)
def pos_enu_to_ned(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Position or velocity: (x East, y North, z Up) → (North, East, Down)."""
    return (y, x, -z)


@njit(_V3, cache=True)
def pos_ned_to_enu(n: float, e: float, d: float) -> tuple[float, float, float]:
    return (e, n, -d)


@njit(_V3, cache=True)
def rates_flu_to_frd(p: float, q: float, r: float) -> tuple[float, float, float]:
    return (p, -q, -r)


rates_frd_to_flu = rates_flu_to_frd


@njit(_Q4, cache=True)
def quat_enu_flu_to_ned_frd(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """q_NED_FRD = q_A ⊗ q ⊗ q_B, q_A = π about (1,1,0)/√2 (ENU→NED), q_B = π about x (FRD→FLU)."""
    return (_S * (w + z), _S * (x + y), _S * (x - y), _S * (w - z))


@njit(_Q4, cache=True)
def quat_ned_frd_to_enu_flu(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:
    return (_S * (w + z), _S * (x + y), _S * (x - y), _S * (w - z))


@njit(_E3Q, cache=True)
def euler_zyx_from_quat(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(φ roll, θ pitch, ψ yaw) in rad of the ZYX sequence (eq 2) from a unit quaternion."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


@njit(_Q3, cache=True)
def quat_from_euler_zyx(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


@njit(_R9, cache=True)
def rotation_from_quat(w: float, x: float, y: float, z: float) -> tuple[float, ...]:
    """R_world_body, row-major 9-tuple, for a unit quaternion."""
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


@njit("UniTuple(float64, 3)(float64, float64, float64, float64, float64)", cache=True)
def euler_rates_from_body_rates(phi: float, theta: float, p: float, q: float, r: float) -> tuple[float, float, float]:
    """(φ̇, θ̇, ψ̇) from body rates (p, q, r) of the same frame (eq 3–4: η̇ = W⁻¹ ω, ZYX)."""
    sp, cp = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    return p + (q * sp + r * cp) * math.tan(theta), q * cp - r * sp, (q * sp + r * cp) / ct
