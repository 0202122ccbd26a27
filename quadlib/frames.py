"""Conversions between the paper's frames and MAVLink's, the only place they happen.

Paper (inside sitl/ and fc/control): world x East, y North, z Up; body x forward,
y left, z up (FLU). MAVLink: world North-East-Down; body forward-right-down (FRD).
Quaternions are (w, x, y, z), Hamilton convention, rotating body vectors into the world.
"""
from __future__ import annotations

import math

_S = math.sqrt(0.5)


def pos_enu_to_ned(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Position or velocity: (x East, y North, z Up) → (North, East, Down)."""
    return (y, x, -z)


def pos_ned_to_enu(n: float, e: float, d: float) -> tuple[float, float, float]:
    return (e, n, -d)


def rates_flu_to_frd(p: float, q: float, r: float) -> tuple[float, float, float]:
    return (p, -q, -r)


rates_frd_to_flu = rates_flu_to_frd


def quat_enu_flu_to_ned_frd(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """q_NED_FRD = q_A ⊗ q ⊗ q_B, q_A = π about (1,1,0)/√2 (ENU→NED), q_B = π about x (FRD→FLU)."""
    return (_S * (w + z), _S * (x + y), _S * (x - y), _S * (w - z))


def quat_ned_frd_to_enu_flu(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:
    return (_S * (w + z), _S * (x + y), _S * (x - y), _S * (w - z))


def euler_zyx_from_quat(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(φ roll, θ pitch, ψ yaw) in rad of the ZYX sequence (eq 2) from a unit quaternion."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def quat_from_euler_zyx(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def rotation_from_quat(w: float, x: float, y: float, z: float) -> tuple[float, ...]:
    """R_world_body, row-major 9-tuple, for a unit quaternion."""
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
