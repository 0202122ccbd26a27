"""Full rigid-body quadrotor model of Baldini et al. (2017) §2, eq 5–18: its only text.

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
U4 = d(Ω2² + Ω4² − Ω1² − Ω3²) (rotor speeds are never negative: SimVehicle.saturate),
and the gyroscopic moment of eq 17 is −ω × h with h = J_R (Ω1 + Ω3 − Ω2 − Ω4) z_B.

Each formula is a small scalar function in the paper's symbols, compiled by numba
(quadlib.jit.njit; plain Python without it or under NUMBA_DISABLE_JIT=1, with the same
bits). ``derivative_into`` and ``rk4_step_in_place`` put them together on the state array
and the constants array of ``body_constants``; the lockstep loop (sitl.kernel) and the
readable functions below (``generalized_force``, ``derivative``, ``rk4_step``: a
RigidBody and plain sequences in, floats out) both call them, so there is one copy.
"""
from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass

import numpy as np

from quadlib.jit import njit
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

    @functools.cached_property
    def constants(self) -> np.ndarray:
        """This body packed by body_constants, made once (the readable functions' copy)."""
        return body_constants(self)


class Slot(enum.IntEnum):
    """Where body_constants puts each RigidBody field in its float64 array; the tuples r_g,
    I_o and M_inv take 3, 9 and 36 slots from theirs on, row-major."""

    m = 0
    g = 1
    l = 2  # noqa: E741 - the paper's arm length
    c = 3
    d = 4
    J_R = 5
    tau_motor_s = 6
    omega_max = 7
    drag_lin = 8
    drag_quad = 9
    r_g = 10
    I_o = 13
    M_inv = 22


N_CONSTANTS = Slot.M_inv + 36


def body_constants(body: RigidBody) -> np.ndarray:
    """The RigidBody as the compiled functions take it: one float64 array laid out by Slot."""
    k = np.zeros(N_CONSTANTS)
    k[Slot.m], k[Slot.g], k[Slot.l], k[Slot.c], k[Slot.d] = body.m, body.g, body.l, body.c, body.d
    k[Slot.J_R], k[Slot.tau_motor_s], k[Slot.omega_max] = body.J_R, body.tau_motor_s, body.omega_max
    k[Slot.drag_lin], k[Slot.drag_quad] = body.drag_lin, body.drag_quad
    k[Slot.r_g:Slot.r_g + 3] = body.r_g
    k[Slot.I_o:Slot.I_o + 9] = body.I_o
    k[Slot.M_inv:Slot.M_inv + 36] = body.M_inv
    return k


# --- the formulas, one small function each --------------------------------------------
@njit(cache=True)
def rotation(qw, qx, qy, qz):
    """R of eq 2, body → world, row-major 9-tuple, from the unit quaternion (w, x, y, z)."""
    return (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy),
            2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx),
            2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy))


@njit(cache=True)
def to_world(R, a, b, c):
    """R (a, b, c): a body-frame vector in the world."""
    return (R[0] * a + R[1] * b + R[2] * c,
            R[3] * a + R[4] * b + R[5] * c,
            R[6] * a + R[7] * b + R[8] * c)


@njit(cache=True)
def to_body(R, a, b, c):
    """Rᵀ (a, b, c): a world-frame vector in the body."""
    return (R[0] * a + R[3] * b + R[6] * c,
            R[1] * a + R[4] * b + R[7] * c,
            R[2] * a + R[5] * b + R[8] * c)


@njit(cache=True)
def cross(ax, ay, az, bx, by, bz):
    """a × b."""
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True)
def rotor_wrench(c, d, l, J_R, O1, O2, O3, O4, p, q):  # noqa: E741
    """What the rotors put on the body, about O_B: (Σ f_j along z_B, K, M, N) with the
    thrusts f_j = c Ω_j² (eq 11–12), their moments l_j × f_j (eq 13–14), the drag
    reactions d Ω_j² (eq 15–16) and the gyroscopic moment −ω × J_R (Ω1 + Ω3 − Ω2 − Ω4) z_B
    (eq 17)."""
    T1 = c * O1 * O1; T2 = c * O2 * O2; T3 = c * O3 * O3; T4 = c * O4 * O4
    h = J_R * (O1 + O3 - O2 - O4)
    K = l * (T4 - T2) - h * q
    M = l * (T3 - T1) + h * p
    N = d * (O2 * O2 + O4 * O4 - O1 * O1 - O3 * O3)
    return T1 + T2 + T3 + T4, K, M, N


@njit(cache=True)
def gravity(mg, R):
    """F_g = Rᵀ (0, 0, −m g) of eq 10, body frame, N."""
    return -mg * R[6], -mg * R[7], -mg * R[8]


@njit(cache=True)
def air_drag(drag_lin, drag_quad, R, vel_world, wind_world):
    """Air drag on the velocity relative to the air, body frame, N: the magnitude is
    (drag_lin + drag_quad |a|) |a| with a = ξ̇ − wind, against a (no term of the paper)."""
    ax = vel_world[0] - wind_world[0]
    ay = vel_world[1] - wind_world[1]
    az = vel_world[2] - wind_world[2]
    k = drag_lin + drag_quad * math.sqrt(ax * ax + ay * ay + az * az)
    Dx, Dy, Dz = to_body(R, ax, ay, az)
    return k * Dx, k * Dy, k * Dz


@njit(cache=True)
def force(consts, R, vel_world, p, q, O1, O2, O3, O4, wind_world):
    """τ = (Fx, Fy, Fz, K, M, N) of eq 18c in the body frame, about O_B: the rotors
    (rotor_wrench), gravity (eq 10) and its moment r_g × F_g when the CoG is offset, air drag.
    ``consts`` is a body_constants array, ``vel_world`` = R ν_v (eq 18a)."""
    m = consts[Slot.m]
    mg = m * consts[Slot.g]
    thrust, K, M, N = rotor_wrench(consts[Slot.c], consts[Slot.d], consts[Slot.l], consts[Slot.J_R],
                                   O1, O2, O3, O4, p, q)
    gx, gy, gz = gravity(mg, R)
    fx = gx
    fy = gy
    fz = thrust + gz
    rgx = consts[Slot.r_g]; rgy = consts[Slot.r_g + 1]; rgz = consts[Slot.r_g + 2]
    if rgx != 0.0 or rgy != 0.0 or rgz != 0.0:
        mx, my, mz = cross(rgx, rgy, rgz, gx, gy, gz)
        K += mx
        M += my
        N += mz
    drag_lin = consts[Slot.drag_lin]; drag_quad = consts[Slot.drag_quad]
    if drag_lin != 0.0 or drag_quad != 0.0:
        Dx, Dy, Dz = air_drag(drag_lin, drag_quad, R, vel_world, wind_world)
        fx -= Dx
        fy -= Dy
        fz -= Dz
    return fx, fy, fz, K, M, N


@njit(cache=True)
def force_minus_coriolis(consts, tau, u, v, w, p, q, r):
    """τ − C(ν) ν of eq 6, with C(ν) ν of eq 8–9 in vector form:
    [m (ω × v + ω × (ω × r_g)); ω × (I_o ω) + m r_g × (ω × v)]."""
    m = consts[Slot.m]
    rgx = consts[Slot.r_g]; rgy = consts[Slot.r_g + 1]; rgz = consts[Slot.r_g + 2]
    wvx, wvy, wvz = cross(p, q, r, u, v, w)
    wrx, wry, wrz = cross(p, q, r, rgx, rgy, rgz)
    I = Slot.I_o  # noqa: E741
    hx = consts[I] * p + consts[I + 1] * q + consts[I + 2] * r
    hy = consts[I + 3] * p + consts[I + 4] * q + consts[I + 5] * r
    hz = consts[I + 6] * p + consts[I + 7] * q + consts[I + 8] * r
    fx, fy, fz, K, M, N = tau
    # ω × (ω × r_g) and ω × (I_o ω) spelled out, not by cross(): the committed results' bits
    # depend on this order of the sums
    return (fx - m * (wvx + q * wrz - r * wry),
            fy - m * (wvy + r * wrx - p * wrz),
            fz - m * (wvz + p * wry - q * wrx),
            K - (q * hz - r * hy) - m * (rgy * wvz - rgz * wvy),
            M - (r * hx - p * hz) - m * (rgz * wvx - rgx * wvz),
            N - (p * hy - q * hx) - m * (rgx * wvy - rgy * wvx))


@njit(cache=True)
def solve_row(consts, i, b):
    """Row i of ν̇ = M⁻¹ (τ − C(ν) ν), eq 6."""
    j = Slot.M_inv + 6 * i
    return (consts[j] * b[0] + consts[j + 1] * b[1] + consts[j + 2] * b[2]
            + consts[j + 3] * b[3] + consts[j + 4] * b[4] + consts[j + 5] * b[5])


@njit(cache=True)
def quaternion_rate(qw, qx, qy, qz, p, q, r):
    """q̇ = ½ q ⊗ (0, ω), eq 18b in quaternion form."""
    return (0.5 * (-qx * p - qy * q - qz * r),
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q + qz * p - qx * r),
            0.5 * (qw * r + qx * q - qy * p))


@njit(cache=True)
def rotor_lag(tau_motor_s, command, speed):
    """Ω̇_j of the first-order rotor lag, rad/s²."""
    return 1.0 / tau_motor_s * (command - speed)


# --- the model on the state array -------------------------------------------------------
@njit(cache=True)
def derivative_into(x, omega_cmd, consts, wind_world, out):
    """out = ẋ of the full model at the 17-state array x: M ν̇ + C(ν) ν = τ (eq 6),
    ξ̇ = R v (18a), q̇ = ½ q ⊗ ω (18b), rotor lag. Rotor speeds are the states with a motor
    time constant, else ``omega_cmd`` (rad/s, rotors 1..4) itself."""
    u = x[3]; v = x[4]; w = x[5]
    qw = x[6]; qx = x[7]; qy = x[8]; qz = x[9]
    p = x[10]; q = x[11]; r = x[12]
    tau_motor_s = consts[Slot.tau_motor_s]
    if tau_motor_s > 0.0:
        O1 = x[13]; O2 = x[14]; O3 = x[15]; O4 = x[16]
        for j in range(4):
            out[13 + j] = rotor_lag(tau_motor_s, omega_cmd[j], x[13 + j])
    else:
        O1 = omega_cmd[0]; O2 = omega_cmd[1]; O3 = omega_cmd[2]; O4 = omega_cmd[3]
        for j in range(4):
            out[13 + j] = 0.0
    R = rotation(qw, qx, qy, qz)
    vel_world = to_world(R, u, v, w)
    wind = (wind_world[0], wind_world[1], wind_world[2])
    tau = force(consts, R, vel_world, p, q, O1, O2, O3, O4, wind)
    b = force_minus_coriolis(consts, tau, u, v, w, p, q, r)
    out[0] = vel_world[0]; out[1] = vel_world[1]; out[2] = vel_world[2]
    out[3] = solve_row(consts, 0, b); out[4] = solve_row(consts, 1, b); out[5] = solve_row(consts, 2, b)
    out[6], out[7], out[8], out[9] = quaternion_rate(qw, qx, qy, qz, p, q, r)
    out[10] = solve_row(consts, 3, b); out[11] = solve_row(consts, 4, b); out[12] = solve_row(consts, 5, b)


@njit(cache=True)
def rk4_step_in_place(x, omega_cmd, h, consts, wind_world):
    """One classical Runge–Kutta step of length h (s) of the 17-state array x, in place,
    ``omega_cmd`` held; the quaternion renormalised after."""
    n = x.shape[0]
    scratch = np.empty((5, n))      # one allocation for the four slopes and the stage
    k1 = scratch[0]; k2 = scratch[1]; k3 = scratch[2]; k4 = scratch[3]; y = scratch[4]
    derivative_into(x, omega_cmd, consts, wind_world, k1)
    for i in range(n):
        y[i] = x[i] + 0.5 * h * k1[i]
    derivative_into(y, omega_cmd, consts, wind_world, k2)
    for i in range(n):
        y[i] = x[i] + 0.5 * h * k2[i]
    derivative_into(y, omega_cmd, consts, wind_world, k3)
    for i in range(n):
        y[i] = x[i] + h * k3[i]
    derivative_into(y, omega_cmd, consts, wind_world, k4)
    h6 = h / 6.0
    for i in range(n):
        x[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    nrm = 1.0 / math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    x[6] *= nrm; x[7] *= nrm; x[8] *= nrm; x[9] *= nrm


# --- the readable functions: a RigidBody and sequences in, floats out -------------------
def _array(values, n: int, what: str) -> np.ndarray:
    a = np.array(values, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{what} must hold {n} numbers, got shape {a.shape}")
    return a


def generalized_force(body: RigidBody, x, omega_rotor, wind_world=(0.0, 0.0, 0.0)):
    """τ = (f, m) of eq 18c in the body frame, about O_B: thrust (eq 12), its moments
    (eq 13–14), rotor drag (eq 16), gyroscopic moment (eq 17), gravity (eq 10) and air drag."""
    x = _array(x, N_STATE, "the state")
    O1, O2, O3, O4 = _array(omega_rotor, 4, "the rotor speeds").tolist()
    wind = tuple(_array(wind_world, 3, "the wind").tolist())
    R = rotation(float(x[6]), float(x[7]), float(x[8]), float(x[9]))
    vel_world = to_world(R, float(x[3]), float(x[4]), float(x[5]))
    return tuple(float(f) for f in force(body.constants, R, vel_world, float(x[10]), float(x[11]),
                                         O1, O2, O3, O4, wind))


def derivative(body: RigidBody, x, omega_cmd, wind_world=(0.0, 0.0, 0.0)):
    """ẋ of the full model: M ν̇ + C(ν) ν = τ (eq 6), ξ̇ = R v (18a), q̇ = ½ q ⊗ ω (18b)."""
    out = np.empty(N_STATE)
    derivative_into(_array(x, N_STATE, "the state"), _array(omega_cmd, 4, "the rotor command"),
                    body.constants, _array(wind_world, 3, "the wind"), out)
    return tuple(out.tolist())


def rk4_step(body: RigidBody, x, omega_cmd, h: float, wind_world=(0.0, 0.0, 0.0)):
    """One classical Runge–Kutta step of length h (s), quaternion renormalised after."""
    y = _array(x, N_STATE, "the state")
    rk4_step_in_place(y, _array(omega_cmd, 4, "the rotor command"), float(h), body.constants,
                      _array(wind_world, 3, "the wind"))
    return y.tolist()


def initial_state(position_m=(0.0, 0.0, 0.0), yaw_rad: float = 0.0, omega_rotor=(0.0,) * 4):
    """A vehicle at rest, level, facing ``yaw_rad`` (0 = body x along world x, East)."""
    return [float(position_m[0]), float(position_m[1]), float(position_m[2]), 0.0, 0.0, 0.0,
            math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2), 0.0, 0.0, 0.0,
            *map(float, omega_rotor)]
