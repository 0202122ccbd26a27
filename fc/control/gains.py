"""Tuned parameters of each controller (the paper's Table 1) and of the shared outer loop,
as frozen dataclasses loaded from ``fc/gains/*.yaml``. Keys are the paper's symbols."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from quadlib.config import ConfigError, from_mapping, load_yaml_mapping, param

GAINS_DIR = Path(__file__).resolve().parent.parent / "gains"


@dataclass(frozen=True)
class OuterLoopGains:
    """Position loop of eq 39–42 and the filter that differentiates φd, θd."""

    kp: float = param(2.0, unit="1/s²", doc="position gain (eq 42 reading: 2)")
    kd: float = param(1.0, unit="1/s", doc="velocity gain (eq 42 reading: 1)")
    filter_omega_rad_s: float = param(30.0, unit="rad/s", doc="natural frequency of the φd/θd command filter", positive=True)
    max_tilt_rad: float = param(0.5, unit="rad", doc="clamp on |φd| and |θd|", positive=True)


@dataclass(frozen=True)
class SMCGains:
    """Sliding mode, §3.1: surfaces S = K e + ė, boundary layers ε, margins σ."""

    K1: float = param(unit="1/s", doc="roll surface slope", positive=True)
    K2: float = param(unit="1/s", doc="pitch surface slope", positive=True)
    K3: float = param(unit="1/s", doc="yaw surface slope", positive=True)
    K4: float = param(unit="1/s", doc="altitude surface slope", positive=True)
    eps1: float = param(unit="rad/s", doc="roll boundary layer", positive=True)
    eps2: float = param(unit="rad/s", doc="pitch boundary layer", positive=True)
    eps3: float = param(unit="rad/s", doc="yaw boundary layer", positive=True)
    eps4: float = param(unit="m/s", doc="altitude boundary layer", positive=True)
    sigma1: float = param(unit="N", doc="roll switching margin (on U2)", positive=True)
    sigma2: float = param(unit="N", doc="pitch switching margin (on U3)", positive=True)
    sigma3: float = param(unit="N·m", doc="yaw switching margin (on U4)", positive=True)
    sigma4: float = param(unit="N", doc="altitude switching margin (on U1)", positive=True)
    outer_loop: OuterLoopGains = field(default_factory=OuterLoopGains)


@dataclass(frozen=True)
class BacksteppingGains:
    """Backstepping, §3.2 eq 42: α1..α8 > 0."""

    alpha1: float = param(unit="1/s", doc="roll", positive=True)
    alpha2: float = param(unit="1/s", doc="roll rate", positive=True)
    alpha3: float = param(unit="1/s", doc="pitch", positive=True)
    alpha4: float = param(unit="1/s", doc="pitch rate", positive=True)
    alpha5: float = param(unit="1/s", doc="yaw", positive=True)
    alpha6: float = param(unit="1/s", doc="yaw rate", positive=True)
    alpha7: float = param(unit="1/s", doc="altitude", positive=True)
    alpha8: float = param(unit="1/s", doc="vertical speed", positive=True)
    outer_loop: OuterLoopGains = field(default_factory=OuterLoopGains)


@dataclass(frozen=True)
class PIDGains:
    """PID, §3.3: U = (P + I/s + D N/(1 + N/s)) e for roll, pitch, yaw, altitude."""

    P_phi: float = param(unit="N/rad", doc="roll P (U2 is a force)")
    I_phi: float = param(unit="N/(rad·s)", doc="roll I")
    D_phi: float = param(unit="N·s/rad", doc="roll D")
    P_theta: float = param(unit="N/rad", doc="pitch P")
    I_theta: float = param(unit="N/(rad·s)", doc="pitch I")
    D_theta: float = param(unit="N·s/rad", doc="pitch D")
    P_psi: float = param(unit="N·m/rad", doc="yaw P (U4 is a torque)")
    I_psi: float = param(unit="N·m/(rad·s)", doc="yaw I")
    D_psi: float = param(unit="N·m·s/rad", doc="yaw D")
    P_z: float = param(unit="N/m", doc="altitude P")
    I_z: float = param(unit="N/(m·s)", doc="altitude I")
    D_z: float = param(unit="N·s/m", doc="altitude D")
    N: float = param(unit="rad/s", doc="derivative filter coefficient", positive=True)
    outer_loop: OuterLoopGains = field(default_factory=OuterLoopGains)


GAINS_TYPES = {"smc": SMCGains, "backstepping": BacksteppingGains, "pid": PIDGains}


def load_gains(controller: str, path: str | Path | None = None):
    """Load ``fc/gains/<controller>.yaml`` (or ``path``) into that controller's gains type."""
    if controller not in GAINS_TYPES:
        raise ConfigError(f"controller: unknown {controller!r} (choose from {', '.join(GAINS_TYPES)})")
    path = Path(path) if path is not None else GAINS_DIR / f"{controller}.yaml"
    data = load_yaml_mapping(path)
    named = data.pop("controller", controller)  # campaign best.yaml files name their controller
    if named != controller:
        raise ConfigError(f"{path}: controller: file is for {named!r}, not {controller!r}")
    return from_mapping(GAINS_TYPES[controller], data, str(path))


def gains_to_mapping(gains) -> dict:
    """The inverse of load_gains: what ``best.yaml`` files hold."""
    return dataclasses.asdict(gains)
