"""The flight controller's one NED edge: a simulator sample (NED/FRD) → the paper's
z-up control state x1..x12 of eq 21 (Euler rates from body rates by η̇ = W⁻¹ ω, eq 3–4)."""
from __future__ import annotations

import math

from fc.control.types import State
from quadlib import frames
from quadlib.simlink import VehicleSample


def control_state(s: VehicleSample, Omega_rad_s: float = 0.0) -> State:
    x, y, z = frames.pos_ned_to_enu(*s.pos_ned_m)
    vx, vy, vz = frames.pos_ned_to_enu(*s.vel_ned_m_s)
    q = frames.quat_ned_frd_to_enu_flu(*s.q_ned_frd)
    p, qr, r = frames.rates_frd_to_flu(*s.rates_frd_rad_s)
    phi, theta, psi = frames.euler_zyx_from_quat(*q)
    sp, cp = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    phi_dot = p + (qr * sp + r * cp) * math.tan(theta)
    theta_dot = qr * cp - r * sp
    psi_dot = (qr * sp + r * cp) / ct
    return State(x=(phi, phi_dot, theta, theta_dot, psi, psi_dot, z, vz, x, vx, y, vy), Omega_rad_s=Omega_rad_s)
