"""The controller's model of the vehicle: the coefficients of the control model, eq 20–23.

Frames: the paper's z-up world and body x forward, y left, z up (no NED in fc.control).
Built from a vehicle file (the same format as the simulator's), so what the controller
believes can differ from the true vehicle.
"""
from __future__ import annotations

from dataclasses import dataclass

from quadlib.vehicle import VehicleParams


@dataclass(frozen=True)
class ControlModel:
    """Nominal parameters and the eq 20 coefficients a1..a5, b1..b3."""

    m: float
    g: float
    l: float
    Ix: float
    Iy: float
    Iz: float
    J_R: float
    c: float
    d: float
    omega_max: float

    @classmethod
    def from_params(cls, p: VehicleParams) -> "ControlModel":
        """Nominal values only: the disturbance section is the simulator's business."""
        return cls(m=p.mass_kg, g=p.gravity_m_s2, l=p.arm_length_m, Ix=p.Ix_kg_m2, Iy=p.Iy_kg_m2,
                   Iz=p.Iz_kg_m2, J_R=p.rotor_inertia_kg_m2, c=p.thrust_coeff_n_s2,
                   d=p.drag_coeff_n_m_s2, omega_max=p.max_rotor_speed_rad_s)

    # eq 20: the paper's signs. a2/a4 carry the sign the paper gives them; see README
    # "Gyroscopic sign" for how that compares with the rigid body the simulator integrates.
    @property
    def a1(self) -> float: return (self.Iy - self.Iz) / self.Ix
    @property
    def a2(self) -> float: return -self.J_R / self.Ix
    @property
    def a3(self) -> float: return (self.Iz - self.Ix) / self.Iy
    @property
    def a4(self) -> float: return self.J_R / self.Iy
    @property
    def a5(self) -> float: return (self.Ix - self.Iy) / self.Iz
    @property
    def b1(self) -> float: return self.l / self.Ix
    @property
    def b2(self) -> float: return self.l / self.Iy
    @property
    def b3(self) -> float:
        """1/Iz (reading: the extracted text shows "l Iz"; U4 is already a torque)."""
        return 1.0 / self.Iz

    @property
    def U1_max_n(self) -> float:
        return 4.0 * self.c * self.omega_max ** 2
