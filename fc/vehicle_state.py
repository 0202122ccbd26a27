"""The flight controller's one NED edge: a simulator sample (NED/FRD) → the paper's
z-up control state x1..x12 of eq 21 (Euler rates from body rates by η̇ = W⁻¹ ω, eq 3–4)."""
from __future__ import annotations

from fc.control.types import State
from quadlib import frames
from quadlib.jit import cache_follows, njit
from quadlib.simlink import VehicleSample


@njit(cache=True)
def state_x(n, e, d, vn, ve, vd, qw, qx, qy, qz, p_frd, q_frd, r_frd):
    """x1..x12 of eq 21 (z-up world, Euler angles and rates) from a NED/FRD sample."""
    x, y, z = frames.pos_ned_to_enu(n, e, d)
    vx, vy, vz = frames.pos_ned_to_enu(vn, ve, vd)
    w, a, b, c = frames.quat_ned_frd_to_enu_flu(qw, qx, qy, qz)
    p, q, r = frames.rates_frd_to_flu(p_frd, q_frd, r_frd)
    phi, theta, psi = frames.euler_zyx_from_quat(w, a, b, c)
    phi_dot, theta_dot, psi_dot = frames.euler_rates_from_body_rates(phi, theta, p, q, r)
    return (phi, phi_dot, theta, theta_dot, psi, psi_dot, z, vz, x, vx, y, vy)


def control_state(s: VehicleSample, Omega_rad_s: float = 0.0) -> State:
    return State(x=state_x(*s.pos_ned_m, *s.vel_ned_m_s, *s.q_ned_frd, *s.rates_frd_rad_s), Omega_rad_s=Omega_rad_s)


cache_follows(__name__, frames)   # the compiled functions here inline these modules' code
