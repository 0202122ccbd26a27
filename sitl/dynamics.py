"""Full rigid-body quadrotor model of Baldini et al. (2017) §2, eq 5–18, as pure functions.

Frames: world x East, y North, z Up (the paper's {R}); body x forward, y left, z up.
State vector ``x`` (17 floats):

    0–2   xi      position of the body origin O_B in the world, m
    3–5   nu_v    (u, v, w) linear velocity of O_B in the body frame, m/s
    6–9   q       attitude quaternion (w, x, y, z), body → world
    10–12 nu_w    (p, q, r) body rates, rad/s
    13–16 Omega   rotor speeds Ω1..Ω4, rad/s (a state only with motor lag)

O_B is the centre of the rotor cross; the centre of gravity sits at r_g from it
(eq 7–9), and the inertia in the vehicle file is taken about the CoG and moved to O_B
by the parallel-axis theorem. Rotors 1 (front, +x) and 3 (back) spin counter-clockwise
seen from above, 2 (−y) and 4 (+y) clockwise, so the drag reaction gives eq 22's
U4 = d(Ω2² + Ω4² − Ω1² − Ω3²), and the gyroscopic moment of eq 17 is −ω × h with
h = J_R (Ω1 + Ω3 − Ω2 − Ω4) z_B.

The dynamics are written in scalar arithmetic on purpose: at 13 states a Python float
expression is several times faster than numpy's per-call overhead.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadlib.vehicle import VehicleParams

N_STATE = 17


@dataclass(frozen=True)
class RigidBody:
    """Constants of eq 6–18 derived once from the vehicle parameters (true values)."""

    m: float
    g: float
    l: float
    c: float
    d: float
    J_R: float
    tau_motor_s: float
    omega_max: float
    r_g: tuple            # CoG offset, body, m
    I_o: tuple            # inertia about O_B, row-major 3×3, kg·m²
    M_inv: tuple          # inverse of the 6×6 rigid-body inertia matrix (eq 7), row-major
    drag_lin: float
    drag_quad: float

    @classmethod
    def from_params(cls, p: VehicleParams) -> "RigidBody":
        dist = p.disturbances
        m = p.mass_kg * dist.true_mass_scale
        k = dist.true_inertia_scale
        I_g = np.array([[p.Ix_kg_m2, -p.Ixy_kg_m2, -p.Ixz_kg_m2],
                        [-p.Ixy_kg_m2, p.Iy_kg_m2, -p.Iyz_kg_m2],
                        [-p.Ixz_kg_m2, -p.Iyz_kg_m2, p.Iz_kg_m2]]) * k   # eq 5
        rg = np.array(p.cog_offset_m, dtype=float)
        S = np.array([[0, -rg[2], rg[1]], [rg[2], 0, -rg[0]], [-rg[1], rg[0], 0]])
        I_o = I_g - m * S @ S                                             # parallel axis
        M = np.block([[m * np.eye(3), -m * S], [m * S, I_o]])             # eq 7
        return cls(m=m, g=p.gravity_m_s2, l=p.arm_length_m, c=p.thrust_coeff_n_s2,
                   d=p.drag_coeff_n_m_s2, J_R=p.rotor_inertia_kg_m2,
                   tau_motor_s=p.motor_time_constant_s, omega_max=p.max_rotor_speed_rad_s,
                   r_g=tuple(rg.tolist()), I_o=tuple(I_o.ravel().tolist()),
                   M_inv=tuple(np.linalg.inv(M).ravel().tolist()),
                   drag_lin=dist.drag_linear_n_s_m, drag_quad=dist.drag_quadratic_n_s2_m2)

    @property
    def M(self) -> np.ndarray:
        return np.linalg.inv(np.array(self.M_inv).reshape(6, 6))


def generalized_force(body: RigidBody, x, omega_rotor, wind_world=(0.0, 0.0, 0.0)):
    """τ = (f, m) of eq 18c in the body frame, about O_B: thrust (eq 12), its moments
    (eq 13–14), rotor drag (eq 16), gyroscopic moment (eq 17), gravity (eq 10) and air drag."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    u, v, w = x[3], x[4], x[5]
    p, q = x[10], x[11]
    R00 = 1 - 2 * (qy * qy + qz * qz); R01 = 2 * (qx * qy - qw * qz); R02 = 2 * (qx * qz + qw * qy)
    R10 = 2 * (qx * qy + qw * qz); R11 = 1 - 2 * (qx * qx + qz * qz); R12 = 2 * (qy * qz - qw * qx)
    R20 = 2 * (qx * qz - qw * qy); R21 = 2 * (qy * qz + qw * qx); R22 = 1 - 2 * (qx * qx + qy * qy)
    O1, O2, O3, O4 = omega_rotor
    c, d, l = body.c, body.d, body.l
    T1 = c * O1 * O1; T2 = c * O2 * O2; T3 = c * O3 * O3; T4 = c * O4 * O4
    mg = body.m * body.g
    fx = -mg * R20
    fy = -mg * R21
    fz = T1 + T2 + T3 + T4 - mg * R22
    h = body.J_R * (O1 + O3 - O2 - O4)
    K = l * (T4 - T2) - h * q
    M = l * (T3 - T1) + h * p
    N = d * (O2 * O2 + O4 * O4 - O1 * O1 - O3 * O3)
    rgx, rgy, rgz = body.r_g
    if rgx or rgy or rgz:  # moment of gravity about O_B when the CoG is offset
        gx, gy, gz = -mg * R20, -mg * R21, -mg * R22
        K += rgy * gz - rgz * gy
        M += rgz * gx - rgx * gz
        N += rgx * gy - rgy * gx
    if body.drag_lin or body.drag_quad:
        ax = R00 * u + R01 * v + R02 * w - wind_world[0]
        ay = R10 * u + R11 * v + R12 * w - wind_world[1]
        az = R20 * u + R21 * v + R22 * w - wind_world[2]
        k = body.drag_lin + body.drag_quad * math.sqrt(ax * ax + ay * ay + az * az)
        fx -= k * (R00 * ax + R10 * ay + R20 * az)
        fy -= k * (R01 * ax + R11 * ay + R21 * az)
        fz -= k * (R02 * ax + R12 * ay + R22 * az)
    return (fx, fy, fz, K, M, N)


def derivative(body: RigidBody, x, omega_cmd, wind_world=(0.0, 0.0, 0.0)):
    """ẋ of the full model: M ν̇ + C(ν) ν = τ (eq 6), ξ̇ = R v (18a), q̇ = ½ q ⊗ ω (18b)."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    u, v, w = x[3], x[4], x[5]
    p, q, r = x[10], x[11], x[12]
    if body.tau_motor_s > 0.0:
        omega_rotor = (x[13], x[14], x[15], x[16])
        k = 1.0 / body.tau_motor_s
        dO = tuple(k * (cmd - cur) for cmd, cur in zip(omega_cmd, omega_rotor))
    else:
        omega_rotor = omega_cmd
        dO = (0.0, 0.0, 0.0, 0.0)
    fx, fy, fz, K, M, N = generalized_force(body, x, omega_rotor, wind_world)
    m = body.m
    rgx, rgy, rgz = body.r_g
    # C(ν)ν of eq 8–9 in vector form: [m(ω×v + ω×(ω×r_g)); ω×(I_o ω) + m r_g×(ω×v)]
    wvx = q * w - r * v; wvy = r * u - p * w; wvz = p * v - q * u
    wrx = q * rgz - r * rgy; wry = r * rgx - p * rgz; wrz = p * rgy - q * rgx
    I = body.I_o
    hx = I[0] * p + I[1] * q + I[2] * r
    hy = I[3] * p + I[4] * q + I[5] * r
    hz = I[6] * p + I[7] * q + I[8] * r
    b = (fx - m * (wvx + q * wrz - r * wry),
         fy - m * (wvy + r * wrx - p * wrz),
         fz - m * (wvz + p * wry - q * wrx),
         K - (q * hz - r * hy) - m * (rgy * wvz - rgz * wvy),
         M - (r * hx - p * hz) - m * (rgz * wvx - rgx * wvz),
         N - (p * hy - q * hx) - m * (rgx * wvy - rgy * wvx))
    Mi = body.M_inv
    acc = [Mi[6 * i] * b[0] + Mi[6 * i + 1] * b[1] + Mi[6 * i + 2] * b[2]
           + Mi[6 * i + 3] * b[3] + Mi[6 * i + 4] * b[4] + Mi[6 * i + 5] * b[5] for i in range(6)]
    R00 = 1 - 2 * (qy * qy + qz * qz); R01 = 2 * (qx * qy - qw * qz); R02 = 2 * (qx * qz + qw * qy)
    R10 = 2 * (qx * qy + qw * qz); R11 = 1 - 2 * (qx * qx + qz * qz); R12 = 2 * (qy * qz - qw * qx)
    R20 = 2 * (qx * qz - qw * qy); R21 = 2 * (qy * qz + qw * qx); R22 = 1 - 2 * (qx * qx + qy * qy)
    return (R00 * u + R01 * v + R02 * w,
            R10 * u + R11 * v + R12 * w,
            R20 * u + R21 * v + R22 * w,
            acc[0], acc[1], acc[2],
            0.5 * (-qx * p - qy * q - qz * r),
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q + qz * p - qx * r),
            0.5 * (qw * r + qx * q - qy * p),
            acc[3], acc[4], acc[5],
            dO[0], dO[1], dO[2], dO[3])


def rk4_step(body: RigidBody, x, omega_cmd, h: float, wind_world=(0.0, 0.0, 0.0)):
    """One classical Runge–Kutta step of length h (s), quaternion renormalised after."""
    k1 = derivative(body, x, omega_cmd, wind_world)
    x2 = [xi + 0.5 * h * ki for xi, ki in zip(x, k1)]
    k2 = derivative(body, x2, omega_cmd, wind_world)
    x3 = [xi + 0.5 * h * ki for xi, ki in zip(x, k2)]
    k3 = derivative(body, x3, omega_cmd, wind_world)
    x4 = [xi + h * ki for xi, ki in zip(x, k3)]
    k4 = derivative(body, x4, omega_cmd, wind_world)
    h6 = h / 6.0
    out = [xi + h6 * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
    n = 1.0 / math.sqrt(out[6] * out[6] + out[7] * out[7] + out[8] * out[8] + out[9] * out[9])
    out[6] *= n; out[7] *= n; out[8] *= n; out[9] *= n
    return out


def initial_state(position_m=(0.0, 0.0, 0.0), yaw_rad: float = 0.0, omega_rotor=(0.0,) * 4):
    """A vehicle at rest, level, facing ``yaw_rad`` (0 = body x along world x, East)."""
    return [float(position_m[0]), float(position_m[1]), float(position_m[2]), 0.0, 0.0, 0.0,
            math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2), 0.0, 0.0, 0.0,
            *map(float, omega_rotor)]
