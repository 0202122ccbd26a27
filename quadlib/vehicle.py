"""The airframe file shared by the simulator (the true vehicle) and the flight controller
(its model of the vehicle): one YAML format, loaded into frozen dataclasses.

Frames: the paper's z-up world frame; the body frame is x forward, y left, z up, with
rotors 1 front (+x), 2 right (−y), 3 back (−x), 4 left (+y).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from quadlib.config import ConfigError, from_mapping, load_yaml_mapping, param

DEFAULT_VEHICLE = Path(__file__).resolve().parent.parent / "sitl" / "vehicles" / "os4.yaml"


@dataclass(frozen=True)
class Disturbances:
    """What makes the simulated world differ from the ideal one; all off by default."""

    wind_ned_m_s: tuple = param((0.0, 0.0, 0.0), unit="m/s", doc="constant wind, NED")
    gust_std_m_s: float = param(0.0, unit="m/s", doc="standard deviation of each gust component")
    gust_time_constant_s: float = param(1.0, unit="s", doc="correlation time of the gusts", positive=True)
    drag_linear_n_s_m: float = param(0.0, unit="N·s/m", doc="linear air drag on the velocity relative to the air")
    drag_quadratic_n_s2_m2: float = param(0.0, unit="N·s²/m²", doc="quadratic air drag")
    noise_position_std_m: float = param(0.0, unit="m", doc="noise on the reported position")
    noise_velocity_std_m_s: float = param(0.0, unit="m/s", doc="noise on the reported velocity")
    noise_attitude_std_rad: float = param(0.0, unit="rad", doc="noise on the reported attitude (small rotation)")
    noise_rate_std_rad_s: float = param(0.0, unit="rad/s", doc="noise on the reported body rates")
    true_mass_scale: float = param(1.0, unit="1", doc="true mass / mass in this file", positive=True)
    true_inertia_scale: float = param(1.0, unit="1", doc="true inertia / inertia in this file", positive=True)
    seed: float = param(0.0, unit="1", doc="seed of the gust and noise generators")

    @property
    def active(self) -> bool:
        return self != Disturbances()


@dataclass(frozen=True)
class VehicleParams:
    """One quadrotor airframe, SI units in every name."""

    mass_kg: float = param(unit="kg", doc="total mass", positive=True)
    arm_length_m: float = param(unit="m", doc="distance from the centre to each rotor", positive=True)
    Ix_kg_m2: float = param(unit="kg·m²", doc="moment of inertia about body x (about the CoG)", positive=True)
    Iy_kg_m2: float = param(unit="kg·m²", doc="moment of inertia about body y", positive=True)
    Iz_kg_m2: float = param(unit="kg·m²", doc="moment of inertia about body z", positive=True)
    rotor_inertia_kg_m2: float = param(unit="kg·m²", doc="J_R, inertia of one rotor about its axis")
    thrust_coeff_n_s2: float = param(unit="N·s²", doc="c in f = c Ω² (eq 12)", positive=True)
    drag_coeff_n_m_s2: float = param(unit="N·m·s²", doc="d in q = d Ω|Ω| (eq 16)", positive=True)
    max_rotor_speed_rad_s: float = param(unit="rad/s", doc="Ω_max, rotor speed saturation", positive=True)
    Ixy_kg_m2: float = param(0.0, unit="kg·m²", doc="product of inertia (eq 5)", signed=True)
    Ixz_kg_m2: float = param(0.0, unit="kg·m²", doc="product of inertia (eq 5)", signed=True)
    Iyz_kg_m2: float = param(0.0, unit="kg·m²", doc="product of inertia (eq 5)", signed=True)
    cog_offset_m: tuple = param((0.0, 0.0, 0.0), unit="m", doc="r_g, CoG from the rotor-plane centre, body frame")
    motor_time_constant_s: float = param(0.0, unit="s", doc="first-order rotor lag; 0 = ideal (the paper)")
    gravity_m_s2: float = param(9.81, unit="m/s²", doc="g")
    crash_speed_m_s: float = param(2.0, unit="m/s", doc="ground impact faster than this is a crash", positive=True)
    disturbances: Disturbances = field(default_factory=Disturbances)

    @property
    def hover_rotor_speed_rad_s(self) -> float:
        """Ω that holds the weight with four equal rotors, √(m g / 4c)."""
        return (self.mass_kg * self.gravity_m_s2 / (4.0 * self.thrust_coeff_n_s2)) ** 0.5

    def replace(self, **changes) -> "VehicleParams":
        return dataclasses.replace(self, **changes)


def load_vehicle(path: str | Path = DEFAULT_VEHICLE) -> VehicleParams:
    """Load and validate a vehicle file; raises ConfigError naming the key on bad input."""
    data = load_yaml_mapping(path)
    params = from_mapping(VehicleParams, data, str(path))
    inertia = (params.Ix_kg_m2, params.Iy_kg_m2, params.Iz_kg_m2)
    if max(inertia) > sum(inertia) - max(inertia):
        raise ConfigError(f"{path}: Ix_kg_m2/Iy_kg_m2/Iz_kg_m2: violate the triangle inequality of a rigid body")
    return params
