"""One control period of the flight controller, pure: sample + reference → commands.

The FC process and the in-process harness both call ``control_step``, so the two fly
bit-identically given the same samples. It runs the compiled step (fc.compiled_step)
when numba is there and ``control_step_plain`` — the readable modules — otherwise, or
when an input is not finite (the plain path reports the fault); the two give the same bits.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from fc import compiled_step as kernel
from fc.control import Controller, ControlOutput, Reference, mix
from fc.control.controller import Memory
from fc.control.mixer import residual_speed
from fc.control.types import State
from fc.vehicle_state import control_state
from quadlib.simlink import VehicleSample, f32s

NONE_FILTER = (0.0, math.nan) * 4   # the PID's INITIAL_MEMORY, None as NaN (only a first step has None)
_ZEROS8 = (0.0,) * 8


class StepResult(NamedTuple):
    controls: tuple           # Ω_j/Ω_max, float32 values as sent
    output: ControlOutput     # U, new memory, fault
    state: object             # the control state the law saw


def control_step_plain(controller: Controller, sample: VehicleSample, ref: Reference, memory,
                       last_controls=(0.0, 0.0, 0.0, 0.0)) -> StepResult:
    state = control_state(sample, residual_speed(last_controls, controller.model))
    out = controller.update(state, ref, memory)
    controls = f32s(mix(out.U, controller.model))
    return StepResult(controls=controls, output=out, state=state)


def memory_values(memory: Memory, pid: bool) -> tuple:
    """``memory`` as the compiled step reads it (inp[FVALID:N_IN]): the filter's valid flag, the
    filter, the law's memory (the PID's; its first step's None as NaN; zeros for the others)."""
    law = memory.law
    return (memory.filt is not None, *(memory.filt or (0.0,) * 4),
            *((NONE_FILTER if law is None or None in law else law) if pid else _ZEROS8))


def memory_from(values: list, filt_at: int, law_at: int, pid: bool) -> Memory:
    """The Memory whose filter and (PID's) law memory sit at ``filt_at`` and ``law_at`` of ``values``."""
    return Memory(tuple(values[filt_at:filt_at + 4]), tuple(values[law_at:law_at + 8]) if pid else None)


class Compiled:
    """The kernel's constants and buffers for one controller."""

    def __init__(self, controller: Controller):
        self.k = kernel.consts(controller)
        self.inp = np.zeros(kernel.N_IN)
        self.out = np.zeros(kernel.N_OUT)
        self.pid = controller.name == "pid"


def control_step(controller: Controller, sample: VehicleSample, ref: Reference, memory,
                 last_controls=(0.0, 0.0, 0.0, 0.0)) -> StepResult:
    if not kernel.COMPILED:
        return control_step_plain(controller, sample, ref, memory, last_controls)
    c = controller.compiled
    if c is None:
        c = controller.compiled = Compiled(controller)
    c.inp[:kernel.N_IN] = (*sample.pos_ned_m, *sample.vel_ned_m_s, *sample.q_ned_frd, *sample.rates_frd_rad_s,
                           *last_controls, *ref.pos_m, *ref.vel_m_s, *ref.acc_m_s2, *ref.jerk_m_s3,
                           *ref.snap_m_s4, ref.yaw_rad, ref.yaw_rate_rad_s, ref.yaw_acc_rad_s2,
                           *memory_values(memory, c.pid))
    kernel.step(c.k, c.inp, c.out)
    o = c.out.tolist()
    if o[kernel.FAULT]:
        return control_step_plain(controller, sample, ref, memory, last_controls)
    state = State(x=tuple(o[kernel.X:kernel.X + 12]), Omega_rad_s=o[kernel.OMEGA])
    mem = memory_from(o, kernel.OFILT, kernel.OLMEM, c.pid)
    out = ControlOutput(U=tuple(o[:4]), memory=mem)
    return StepResult(controls=tuple(o[kernel.CMD:kernel.CMD + 4]), output=out, state=state)
