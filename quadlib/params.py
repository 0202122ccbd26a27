"""Flight-controller parameters as data: name, default, bounds, unit, meaning.

The one place this metadata lives: the FC serves it over the MAVLink parameter protocol,
the GCS maps gains files onto it. Names are at most 16 characters (MAVLink's param_id).
Each controller gain also names the key it has in a gains file (``fc/gains/*.yaml``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

REAL32, INT32 = 9, 6  # MAV_PARAM_TYPE_REAL32, MAV_PARAM_TYPE_INT32

CONTROLLERS = ("pid", "backstepping", "smc")  # CTRL_TYPE 0, 1, 2


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: float
    min: float
    max: float
    unit: str
    doc: str
    type: int = REAL32
    controller: str | None = None   # the gains file this belongs to
    gains_key: str | None = None    # its key there (outer_loop.* for the shared loop)

    def check(self, value: float) -> str | None:
        """None if ``value`` is acceptable, else the reason it is refused."""
        if not math.isfinite(value):
            return f"{self.name} must be finite"
        if value < self.min or value > self.max:
            return f"{self.name} = {value:g} is outside [{self.min:g}, {self.max:g}] {self.unit}"
        if self.type == INT32 and value != int(value):
            return f"{self.name} must be an integer"
        return None


def _table() -> list[ParamSpec]:
    """Gains have no default here: the FC takes them from fc/gains/<controller>.yaml."""
    nan = math.nan
    t = [ParamSpec("CTRL_TYPE", 2, 0, 2, "", "controller: 0 PID, 1 backstepping, 2 SMC", type=INT32)]
    for short, key, unit, hi in (("K", "K", "1/s", 100.0), ("EPS", "eps", "rad/s (m/s for 4)", 50.0),
                                 ("SIG", "sigma", "N (N·m for 3)", 50.0)):
        t += [ParamSpec(f"SMC_{short}{i}", nan, 1e-6, hi, unit, f"sliding mode {key}{i}",
                        controller="smc", gains_key=f"{key}{i}") for i in range(1, 5)]
    t += [ParamSpec(f"BS_A{i}", nan, 1e-6, 100.0, "1/s", f"backstepping alpha{i}",
                    controller="backstepping", gains_key=f"alpha{i}") for i in range(1, 9)]
    # U2, U3 are forces (N), U4 a torque (N·m), U1 a force: the units of each term follow
    for axis, sym, u, e in (("ROLL", "phi", "N", "rad"), ("PITCH", "theta", "N", "rad"),
                            ("YAW", "psi", "N·m", "rad"), ("Z", "z", "N", "m")):
        units = {"P": f"{u}/{e}", "I": f"{u}/({e}·s)", "D": f"{u}·s/{e}"}
        t += [ParamSpec(f"PID_{axis}_{term}", nan, 0.0, 100.0, units[term], f"PID {term} gain on {sym}",
                        controller="pid", gains_key=f"{term}_{sym}") for term in "PID"]
    t.append(ParamSpec("PID_N", nan, 1e-3, 1000.0, "rad/s", "PID derivative filter N", controller="pid",
                       gains_key="N"))
    t += [ParamSpec("POS_KP", 2.0, 0.0, 50.0, "1/s²", "outer loop position gain (eq 42)", gains_key="outer_loop.kp"),
          ParamSpec("POS_KD", 1.0, 0.0, 50.0, "1/s", "outer loop velocity gain (eq 42)", gains_key="outer_loop.kd"),
          ParamSpec("MIS_TAKEOFF_SPD", 0.5, 0.05, 5.0, "m/s", "mean climb speed of a takeoff"),
          ParamSpec("MIS_CRUISE_SPD", 1.0, 0.05, 10.0, "m/s", "path speed until DO_CHANGE_SPEED"),
          ParamSpec("MIS_ACCEL", 1.0, 0.05, 10.0, "m/s²", "peak path acceleration when speeding up or slowing"),
          ParamSpec("MIS_LAND_SPD", 0.4, 0.05, 1.5, "m/s", "descent speed of a landing"),
          ParamSpec("FS_SIM_TIMEOUT", 1.0, 0.05, 60.0, "s", "simulator silence that cuts the motors"),
          ParamSpec("FS_GCS_ACTION", 0, 0, 1, "", "GCS link lost in a mission: 0 continue, 1 land", type=INT32),
          ParamSpec("FS_GCS_TIMEOUT", 5.0, 0.5, 600.0, "s", "GCS silence that counts as link lost"),
          ParamSpec("FS_TILT_MAX", 1.2, 0.1, 3.2, "rad", "tilt that aborts the flight as diverged"),
          ParamSpec("FS_POS_ERR_MAX", 5.0, 0.1, 1000.0, "m", "position error that aborts as diverged"),
          ParamSpec("FS_TIME_MAX", 300.0, 1.0, 36000.0, "s", "simulated flight time that aborts as diverged")]
    return t


PARAMS: tuple[ParamSpec, ...] = tuple(_table())
BY_NAME: dict[str, ParamSpec] = {p.name: p for p in PARAMS}
assert all(len(p.name) <= 16 for p in PARAMS)


def controller_params(controller: str) -> list[ParamSpec]:
    """The gains of one controller plus the shared outer loop."""
    return [p for p in PARAMS if p.controller == controller or (p.gains_key or "").startswith("outer_loop.")]


def gains_file_to_params(controller: str, mapping: dict, source: str) -> dict[str, float]:
    """{param name: value} from a gains-file mapping; ConfigError naming a bad entry."""
    from quadlib.config import ConfigError, number

    specs = controller_params(controller)
    flat = {}
    for key, value in mapping.items():
        if key == "controller":
            if value != controller:
                raise ConfigError(f"{source}: controller: file is for {value!r}, not {controller!r}")
            continue
        if key == "outer_loop" and isinstance(value, dict):
            flat.update({f"outer_loop.{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    by_key = {p.gains_key: p for p in specs}
    for key in flat:
        if key not in by_key and not key.startswith("outer_loop."):
            raise ConfigError(f"{source}: {key}: unknown key for {controller}")
    out = {}
    for spec in specs:
        if spec.gains_key not in flat:
            if spec.gains_key.startswith("outer_loop."):
                continue
            raise ConfigError(f"{source}: {spec.gains_key}: missing")
        v = number(source, spec.gains_key, flat[spec.gains_key])
        reason = spec.check(v)
        if reason:
            raise ConfigError(f"{source}: {spec.gains_key}: {reason}")
        out[spec.name] = v
    return out
