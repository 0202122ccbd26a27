"""One interface for the three control laws: ``Controller.update(state, ref, memory)``.

A controller is bound to its gains, its model of the vehicle and the control period; all
that changes between steps is the explicit ``memory`` it returns, so a flight is a pure
function of its inputs. Each step: altitude law → U1; outer loop (eq 41–42) → raw φd, θd;
command filter → (φd, φ̇d, φ̈d), (θd, θ̇d, θ̈d) (or, with POS_REF_MODE 1, eq 41 and its
derivatives analytically: fc.control.outer.tilt_analytic); attitude law → U2, U3, U4.
Frame: the paper's z-up world.
"""
from __future__ import annotations

from types import ModuleType
from typing import Any, NamedTuple

from fc.control import backstepping, outer, pid, smc
from fc.control.gains import BacksteppingGains, PIDGains, SMCGains
from fc.control.model import ControlModel
from fc.control.types import AttitudeRef, ControlOutput, Reference, State
from quadlib.params import REF_ANALYTIC

LAWS: dict[str, tuple[type, ModuleType]] = {
    "pid": (PIDGains, pid),
    "backstepping": (BacksteppingGains, backstepping),
    "smc": (SMCGains, smc),
}


class Memory(NamedTuple):
    """Controller memory: command-filter states (φ, φ̇, θ, θ̇) and the law's own (PID).

    With POS_REF_MODE 1 ``filt`` carries the analytic (φd, φ̇d, θd, θ̇d) of the step, unused
    by the next step but where a filter would start from, should the mode change."""

    filt: tuple | None = None
    law: Any = None           # None before the first step: the law's INITIAL_MEMORY


class Controller:
    """A control law of the paper with the shared outer loop."""

    def __init__(self, name: str, gains, model: ControlModel, dt_s: float):
        if name not in LAWS:
            raise ValueError(f"unknown controller {name!r} (choose from {', '.join(LAWS)})")
        gains_type, law = LAWS[name]
        if not isinstance(gains, gains_type):
            raise TypeError(f"{name} needs {gains_type.__name__}, got {type(gains).__name__}")
        if not dt_s > 0:
            raise ValueError(f"control period must be positive, got {dt_s!r}")
        self.name, self.gains, self.model, self.dt_s = name, gains, model, dt_s
        self._law = law
        self._filter = outer.CommandFilter(gains.outer_loop.omega_f, dt_s)
        self.compiled = None   # the compiled step's constants and buffers (fc.step), made on first use

    def initial_memory(self) -> Memory:
        return Memory()

    def safe_output(self, memory, fault: str) -> ControlOutput:
        """On a non-finite input: hold hover thrust, no torques, memory untouched."""
        return ControlOutput(U=(self.model.m * self.model.g, 0.0, 0.0, 0.0), memory=memory, fault=fault)

    def update(self, state: State, ref: Reference, memory: Memory) -> ControlOutput:
        if not state.finite():
            return self.safe_output(memory, "state is not finite")
        if not ref.finite():
            return self.safe_output(memory, "reference is not finite")
        z_ref = (ref.pos_m[2], ref.vel_m_s[2], ref.acc_m_s2[2])
        psi_ref = (ref.yaw_rad, ref.yaw_rate_rad_s, ref.yaw_acc_rad_s2)
        law, dt = self._law, self.dt_s
        law_mem = law.INITIAL_MEMORY if memory.law is None else memory.law
        level = AttitudeRef(phi=(0.0,) * 3, theta=(0.0,) * 3, psi=psi_ref, z=z_ref)
        U1, law_mem = law.altitude(state, level, self.gains, self.model, law_mem, dt)
        if self.gains.outer_loop.ref_mode == REF_ANALYTIC:
            phi, theta = outer.analytic_attitude(state, ref, U1, self.gains.outer_loop, self.model)
        else:
            phi_raw, theta_raw = outer.desired_tilt(state, ref, U1, self.gains.outer_loop, self.model)
            filt = memory.filt if memory.filt is not None else (phi_raw, 0.0, theta_raw, 0.0)
            phi = self._filter.step(filt[0], filt[1], phi_raw)
            theta = self._filter.step(filt[2], filt[3], theta_raw)
        att = AttitudeRef(phi=phi, theta=theta, psi=psi_ref, z=z_ref)
        (U2, U3, U4), law_mem = law.attitude(state, att, self.gains, self.model, law_mem, dt)
        return ControlOutput(U=(U1, U2, U3, U4), memory=Memory((phi[0], phi[1], theta[0], theta[1]), law_mem),
                             attitude_ref=att)
