"""The simulated vehicle in its world: rotor saturation, flat ground, crash, wind gusts.

``SimVehicle.advance`` is the simulator's one step of work: hold the rotor command over
one control period and integrate the full model (sitl.dynamics) with fixed RK4 steps.
Everything here is deterministic: gusts come from a generator seeded by the vehicle file,
and ``reset`` restores the initial state and the generators bit for bit.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from quadlib import frames
from quadlib.simlink import PHYSICS_HZ
from quadlib.vehicle import VehicleParams
from sitl import dynamics, kernel
from sitl.dynamics import RigidBody


class Contact(enum.Enum):
    """Where the vehicle stands with respect to the ground."""

    AIRBORNE = "airborne"
    LANDED = "resting on the ground"
    CRASHED = "crashed: hit the ground too hard or upside down; frozen"


@dataclass
class SimVehicle:
    """The true vehicle. ``x`` is the 17-state vector of sitl.dynamics, a float64 array,
    advanced by the compiled RK4 step of sitl.dynamics (through sitl.kernel)."""

    params: VehicleParams
    start_position_m: tuple = (0.0, 0.0, 0.0)
    start_yaw_rad: float = 0.0
    physics_hz: float = PHYSICS_HZ
    body: RigidBody = field(init=False)
    x: list = field(init=False)
    contact: Contact = field(init=False)
    gust_world_m_s: tuple = field(init=False)
    touchdowns: int = field(init=False)

    def __post_init__(self):
        if not (self.physics_hz > 0 and math.isfinite(self.physics_hz)):
            raise ValueError(f"physics rate must be a positive number of Hz, got {self.physics_hz!r}")
        self.body = RigidBody.from_params(self.params)
        self._consts = kernel.body_constants(self.body)
        dist = self.params.disturbances
        self._wind_world = frames.pos_ned_to_enu(*dist.wind_ned_m_s)
        self._still_air = np.array(self._wind_world, dtype=float)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state, bit for bit: at rest, level, rotors stopped."""
        self.x = np.array(dynamics.initial_state(self.start_position_m, self.start_yaw_rad))
        self.contact = Contact.LANDED if self.x[2] <= 0.0 else Contact.AIRBORNE
        if self.x[2] < 0.0:
            self.x[2] = 0.0
        self.gust_world_m_s = (0.0, 0.0, 0.0)
        self.touchdowns = 0
        self._gust_rng = np.random.Generator(np.random.PCG64(int(self.params.disturbances.seed)))

    @property
    def omega_rotor(self) -> tuple:
        return tuple(self.x[13:17])

    def saturate(self, omega_cmd) -> tuple:
        """Rotor commands clamped to [0, Ω_max]; NaN counts as 0 (motor off)."""
        top = self.body.omega_max
        return tuple(0.0 if not (o > 0.0) else (top if o > top else float(o)) for o in omega_cmd)

    def steps(self, duration_s: float) -> tuple[int, float]:
        """(number, length) of the RK4 steps that make up ``duration_s``."""
        n = max(1, round(duration_s * self.physics_hz))
        return n, duration_s / n

    @property
    def kernel_constants(self) -> tuple[np.ndarray, np.ndarray]:
        """(body constants, still-air wind) as sitl.kernel takes them."""
        return self._consts, self._still_air

    @property
    def in_still_air_flight(self) -> bool:
        """Airborne with no gusts: a period is only rk4_steps (sitl.kernel.lockstep_step)."""
        return self.contact is Contact.AIRBORNE and self.params.disturbances.gust_std_m_s <= 0.0

    def advance(self, omega_cmd, duration_s: float) -> None:
        """Hold ``omega_cmd`` (rad/s, rotors 1..4) for ``duration_s`` of simulated time."""
        n, h = self.steps(duration_s)
        cmd = np.array(self.saturate(omega_cmd))
        if self.body.tau_motor_s <= 0.0:
            self.x[13:17] = cmd
        while n > 0:
            if self.contact is Contact.CRASHED:
                self.x[13:17] = (0.0, 0.0, 0.0, 0.0)
                return
            if self.in_still_air_flight:
                # still air, in flight: the steps run in one compiled loop (the same rk4_step calls)
                n -= kernel.rk4_steps(self.x, cmd, h, self._consts, self._still_air, n)
                if self.x[2] < 0.0:
                    self._touch_ground()
                continue
            self._physics_step(cmd, h)
            n -= 1

    def _physics_step(self, cmd, h: float) -> None:
        wind = self._wind(h)
        if self.contact is Contact.LANDED:
            if self._lift_exceeds_weight():
                self.contact = Contact.AIRBORNE
            else:
                if self.body.tau_motor_s > 0.0:  # rotors spin up on the ground
                    a = math.exp(-h / self.body.tau_motor_s)
                    self.x[13:17] = cmd + (self.x[13:17] - cmd) * a
                return
        kernel.rk4_step(self.x, cmd, h, self._consts, wind)
        if self.x[2] < 0.0:
            self._touch_ground()

    def _lift_exceeds_weight(self) -> bool:
        R22 = 1 - 2 * (self.x[7] ** 2 + self.x[8] ** 2)
        thrust = self.body.c * sum(o * o for o in self.x[13:17])
        return thrust * R22 > self.body.m * self.body.g

    def _touch_ground(self) -> None:
        x = self.x
        R = frames.rotation_from_quat(*x[6:10])
        vz_world = R[6] * x[3] + R[7] * x[4] + R[8] * x[5]
        upside_down = R[8] < 0.0
        x[2] = 0.0
        if -vz_world > self.params.crash_speed_m_s or upside_down:
            self.contact = Contact.CRASHED
            self.impact_speed_m_s = -vz_world
            x[3:6] = (0.0, 0.0, 0.0)
            x[10:13] = (0.0, 0.0, 0.0)
            return
        # A gentle touchdown: the legs level the vehicle and friction stops it.
        _, _, yaw = frames.euler_zyx_from_quat(*x[6:10])
        x[3:13] = [0.0, 0.0, 0.0, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2), 0.0, 0.0, 0.0]
        self.contact = Contact.LANDED
        self.touchdowns += 1

    def _wind(self, h: float) -> np.ndarray:
        """Constant wind plus first-order Gauss–Markov gusts, world frame (z up), m/s."""
        dist = self.params.disturbances
        if dist.gust_std_m_s <= 0.0:
            return self._still_air
        a = math.exp(-h / dist.gust_time_constant_s)
        kick = dist.gust_std_m_s * math.sqrt(1.0 - a * a)
        n = self._gust_rng.standard_normal(3)
        self.gust_world_m_s = tuple(a * g + kick * float(k) for g, k in zip(self.gust_world_m_s, n))
        w = self._wind_world
        g = self.gust_world_m_s
        return np.array((w[0] + g[0], w[1] + g[1], w[2] + g[2]))
