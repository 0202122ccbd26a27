"""One control period of the flight controller, pure: sample + reference → commands.

The FC process and the in-process harness both call ``control_step``, so the two fly
bit-identically given the same samples.
"""
from __future__ import annotations

from dataclasses import dataclass

from fc.control import Controller, ControlOutput, Reference, mix
from fc.control.mixer import residual_speed
from fc.vehicle_state import control_state
from quadlib.simlink import VehicleSample, f32s


@dataclass(frozen=True)
class StepResult:
    controls: tuple           # Ω_j/Ω_max, float32 values as sent
    output: ControlOutput     # U, new memory, fault
    state: object             # the control state the law saw


def control_step(controller: Controller, sample: VehicleSample, ref: Reference, memory,
                 last_controls=(0.0, 0.0, 0.0, 0.0)) -> StepResult:
    state = control_state(sample, residual_speed(last_controls, controller.model))
    out = controller.update(state, ref, memory)
    controls = f32s(mix(out.U, controller.model))
    return StepResult(controls=controls, output=out, state=state)
