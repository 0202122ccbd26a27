"""Tuned parameters of each controller (the paper's Table 1) and of the shared outer loop,
as frozen dataclasses whose fields are the rows of quadlib.params: each gain's key (the
paper's symbol), unit, range and meaning are written there once, and its MAVLink name
with them. Loaded from ``fc/gains/*.yaml`` or from parameter values."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from quadlib.config import ConfigError, load_yaml_mapping
from quadlib.params import CONTROLLERS, OUTER_LOOP, gains_file_to_params, section_params

GAINS_DIR = Path(__file__).resolve().parent.parent / "gains"


def _gains_type(name: str, section: str, doc: str, extra=()):
    """A frozen dataclass with one float field per row of ``section``, then ``extra``."""
    rows = section_params(section)
    # a row without a default (NaN: the gains come from a file) makes a required field
    fields = [(p.key, float, dataclasses.field(metadata={"param": p}) if math.isnan(p.default)
               else dataclasses.field(default=p.default, metadata={"param": p})) for p in rows]
    cls = dataclasses.make_dataclass(name, fields + list(extra), frozen=True)
    cls.__module__ = __name__
    cls.__doc__ = doc + "\n\n" + "\n".join(f"{p.key}: {p.doc}, {p.unit} (MAVLink {p.name}, [{p.min:g}, {p.max:g}])"
                                          for p in rows)
    return cls


OuterLoopGains = _gains_type(
    "OuterLoopGains", OUTER_LOOP, "Position loop of eq 39–42, its tilt clamp, and how φ̇d, φ̈d, θ̇d, θ̈d are made.")
_OUTER = [("outer_loop", OuterLoopGains, dataclasses.field(default_factory=OuterLoopGains))]
SMCGains = _gains_type("SMCGains", "smc", "Sliding mode, §3.1: surfaces S = K e + ė, boundary layers ε, margins σ.",
                       _OUTER)
BacksteppingGains = _gains_type("BacksteppingGains", "backstepping", "Backstepping, §3.2 eq 42: α1..α8 > 0.", _OUTER)
PIDGains = _gains_type("PIDGains", "pid", "PID, §3.3: U = (P + I/s + D N/(1 + N/s)) e for roll, pitch, yaw, "
                       "altitude.", _OUTER)
GAINS_TYPES = {"smc": SMCGains, "backstepping": BacksteppingGains, "pid": PIDGains}


def gains_from_params(controller: str, values: dict):
    """The gains of ``controller`` from parameter values {MAVLink name: value} (the outer
    loop's kp, kd default to the rows' defaults when absent)."""
    outer = {p.key: values[p.name] for p in section_params(OUTER_LOOP) if p.name in values}
    return GAINS_TYPES[controller](**{p.key: values[p.name] for p in section_params(controller)},
                                   outer_loop=OuterLoopGains(**outer))


def load_gains(controller: str, path: str | Path | None = None):
    """Load ``fc/gains/<controller>.yaml`` (or ``path``) into that controller's gains type."""
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller: unknown {controller!r} (choose from {', '.join(GAINS_TYPES)})")
    path = Path(path) if path is not None else GAINS_DIR / f"{controller}.yaml"
    return gains_from_params(controller, gains_file_to_params(controller, load_yaml_mapping(path), str(path)))


def gains_to_mapping(gains) -> dict:
    """The inverse of load_gains: what ``best.yaml`` files hold."""
    return dataclasses.asdict(gains)
