"""Fly a controller against the full-model simulator in one process.

The loop is the lockstep loop of the real system without the sockets: the simulator
samples its state (float32, NED), the FC's ``control_step`` answers with float32
normalised rotor commands, the simulator holds them for one control period.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Callable

import numpy as np

from fc.control import Controller, Reference
from fc.step import control_step
from quadlib import frames
from quadlib.indices import axis_indices
from quadlib.simlink import CONTROL_HZ, PHYSICS_HZ
from quadlib.vehicle import VehicleParams
from sitl import telemetry
from sitl.world import Contact, SimVehicle


class ExitStatus(enum.Enum):
    COMPLETE = "the flight ran for the requested time"
    CRASHED = "the vehicle hit the ground too hard"
    FAULT = "the controller reported a fault"


@dataclass(frozen=True)
class Flight:
    """A flown trajectory, one row per control period.

    t_s (N,), s; pos_m (N, 3) true position, world z-up; ref_m (N, 3) reference position;
    euler_rad (N, 3) true (φ, θ, ψ); U (N, 4) U1..U4; controls (N, 4) Ω_j/Ω_max;
    status: why the flight ended.
    """

    t_s: np.ndarray
    pos_m: np.ndarray
    ref_m: np.ndarray
    euler_rad: np.ndarray
    U: np.ndarray
    controls: np.ndarray
    status: ExitStatus

    @property
    def error_m(self) -> np.ndarray:
        return self.pos_m - self.ref_m

    def indices(self) -> dict:
        return axis_indices(self.t_s, self.error_m)


def fly(vehicle: VehicleParams, controller: Controller, reference: Callable[[float], Reference],
        duration_s: float, start_position_m=(0.0, 0.0, 0.0), start_euler_rad=(0.0, 0.0, 0.0),
        physics_hz: float = PHYSICS_HZ) -> Flight:
    """Fly ``reference`` for ``duration_s``; the control period is the controller's."""
    sim = SimVehicle(vehicle, start_position_m=tuple(start_position_m), start_yaw_rad=start_euler_rad[2],
                     physics_hz=physics_hz)
    if start_euler_rad[0] or start_euler_rad[1]:
        sim.x[6:10] = frames.quat_from_euler_zyx(*start_euler_rad)
    rng = telemetry.noise_generator(sim)
    period_us = round(controller.dt_s * 1e6)
    n = int(round(duration_s / controller.dt_s))
    rows_t, rows_pos, rows_ref, rows_eul, rows_U, rows_c = [], [], [], [], [], []
    memory = controller.initial_memory()
    controls = (0.0, 0.0, 0.0, 0.0)
    status = ExitStatus.COMPLETE
    for k in range(n + 1):
        t_us = k * period_us
        t = t_us * 1e-6
        ref = reference(t)
        result = control_step(controller, telemetry.sample(sim, t_us, rng), ref, memory, controls)
        memory, controls = result.output.memory, result.controls
        rows_t.append(t)
        rows_pos.append(tuple(sim.x[0:3]))
        rows_ref.append(ref.pos_m)
        rows_eul.append(frames.euler_zyx_from_quat(*sim.x[6:10]))
        rows_U.append(result.output.U)
        rows_c.append(controls)
        if sim.contact is Contact.CRASHED:
            status = ExitStatus.CRASHED
            break
        if result.output.fault:
            status = ExitStatus.FAULT
            break
        if k < n:
            sim.advance(telemetry.rotor_command(sim, controls), controller.dt_s)
    arr = lambda rows: np.array(rows, dtype=float)  # noqa: E731
    return Flight(arr(rows_t), arr(rows_pos), arr(rows_ref), arr(rows_eul), arr(rows_U), arr(rows_c), status)


def fly_mission(vehicle: VehicleParams, model_vehicle: VehicleParams, store, items, home,
                start_position_m=(3.0, 0.0, 0.0), control_hz: float = CONTROL_HZ, physics_hz: float = PHYSICS_HZ):
    """A mission flown exactly as the FC process flies it, without processes or sockets.

    ``store`` is an fc.param_store.ParamStore: the same float32 gains, speeds and limits the
    FC would hold. Returns the fc.flight.Flight (its rows are the FC's log rows).
    """
    from fc.control import ControlModel
    from fc.executor import mission_plan
    from fc.flight import Flight

    sim = SimVehicle(vehicle, start_position_m=tuple(start_position_m), physics_hz=physics_hz)
    rng = telemetry.noise_generator(sim)
    period_us = round(1e6 / control_hz)
    controller = store.make_controller(ControlModel.from_params(model_vehicle), 1.0 / control_hz)
    s = telemetry.sample(sim, 0, rng)
    start = frames.pos_ned_to_enu(*s.pos_ned_m)
    flight = Flight(controller, mission_plan(items, home, start, store.speeds()), store.limits(), s.time_usec)
    t_us = 0
    while True:
        controls = flight.step(s)
        if flight.outcome is not None:
            return flight
        sim.advance(telemetry.rotor_command(sim, controls), period_us * 1e-6)
        t_us += period_us
        s = telemetry.sample(sim, t_us, rng)
