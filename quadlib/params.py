"""Flight-controller parameters as data: name, default, bounds, unit, meaning.

The one place this metadata lives: the FC serves it over the MAVLink parameter protocol,
the GCS maps gains files onto it. Names are at most 16 characters (MAVLink's param_id).
Each controller gain also names the key it has in a gains file (``fc/gains/*.yaml``).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

REAL32, INT32 = 9, 6  # MAV_PARAM_TYPE_REAL32, MAV_PARAM_TYPE_INT32

CONTROLLERS = ("pid", "backstepping", "smc")  # CTRL_TYPE 0, 1, 2
REF_FILTER, REF_ANALYTIC = 0, 1   # POS_REF_MODE: φ̇d, φ̈d, θ̇d, θ̈d from the command filter, or analytic


OUTER_LOOP = "outer_loop"   # the section of the gains shared by the three laws
LAW_OUTER_LOOP = ("POS_KP", "POS_KD", "POS_FILT_W")   # the outer loop tuned with each law: it follows CTRL_TYPE


@dataclass(frozen=True)
class ParamSpec:
    """One parameter, written once: its MAVLink name, default, range, unit and meaning, and
    for a gain where it lives (``section``: a controller, or OUTER_LOOP; ``key``: its name
    in a gains file and in the law's gains dataclass, the paper's symbol)."""

    name: str
    default: float
    min: float
    max: float
    unit: str
    doc: str
    type: int = REAL32
    section: str | None = None
    key: str | None = None

    def check(self, value: float) -> str | None:
        """None if ``value`` is acceptable, else the reason it is refused."""
        if not math.isfinite(value):
            return f"{self.name} must be finite"
        if value < self.min or value > self.max:
            return f"{self.name} = {value:g} is outside [{self.min:g}, {self.max:g}] {self.unit}"
        if self.type == INT32 and value != int(value):
            return f"{self.name} must be an integer"
        return None


def _gain(name, key, section, unit, doc, lo=1e-6, hi=100.0, default=math.nan) -> ParamSpec:
    return ParamSpec(name, default, lo, hi, unit, doc, section=section, key=key)


def _table() -> list[ParamSpec]:
    """The laws' gains have no default here: the FC takes them from fc/gains/<controller>.yaml.
    The outer loop's defaults are eq 42's reading (kp 2, kd 1) and the paper's protocol's
    filter (30 rad/s): what a gains file that leaves them out means; the FC flies each shipped
    file's own."""
    t = [ParamSpec("CTRL_TYPE", 2, 0, 2, "", "controller: 0 PID, 1 backstepping, 2 SMC", type=INT32)]
    axes = ("roll", "pitch", "yaw", "altitude")
    t += [_gain(f"SMC_K{i}", f"K{i}", "smc", "1/s", f"{axes[i - 1]} surface slope") for i in range(1, 5)]
    t += [_gain(f"SMC_EPS{i}", f"eps{i}", "smc", "m/s" if i == 4 else "rad/s", f"{axes[i - 1]} boundary layer", hi=50.0)
          for i in range(1, 5)]
    t += [_gain(f"SMC_SIG{i}", f"sigma{i}", "smc", "N·m" if i == 3 else "N",
                f"{axes[i - 1]} switching margin (on U{i + 1 if i < 4 else 1})", hi=50.0) for i in range(1, 5)]
    t += [_gain(f"BS_A{i}", f"alpha{i}", "backstepping", "1/s", f"backstepping alpha{i}: {axes[(i - 1) // 2]}"
                + (" rate" if i % 2 == 0 else "")) for i in range(1, 9)]
    # U2, U3 are forces (N), U4 a torque (N·m), U1 a force: the units of each term follow
    for axis, sym, u, e in (("ROLL", "phi", "N", "rad"), ("PITCH", "theta", "N", "rad"),
                            ("YAW", "psi", "N·m", "rad"), ("Z", "z", "N", "m")):
        units = {"P": f"{u}/{e}", "I": f"{u}/({e}·s)", "D": f"{u}·s/{e}"}
        t += [_gain(f"PID_{axis}_{term}", f"{term}_{sym}", "pid", units[term], f"PID {term} gain on {sym}", lo=0.0)
              for term in "PID"]
    t.append(_gain("PID_N", "N", "pid", "rad/s", "PID derivative filter coefficient N", lo=1e-3, hi=1000.0))
    t += [_gain("POS_KP", "kp", OUTER_LOOP, "1/s²", "outer loop position gain (eq 42 reading: 2)", 0.0, 50.0, 2.0),
          _gain("POS_KD", "kd", OUTER_LOOP, "1/s", "outer loop velocity gain (eq 42 reading: 1)", 0.0, 50.0, 1.0),
          _gain("POS_FILT_W", "omega_f", OUTER_LOOP, "rad/s",
                "natural frequency of the φd/θd command filter (lag 2/ω)", 1.0, 1000.0, 30.0),
          _gain("POS_TILT_MAX", "tilt_max", OUTER_LOOP, "rad", "clamp on the commanded |φd| and |θd|", 0.05, 1.2, 0.5),
          ParamSpec("POS_REF_MODE", 0, 0, 1, "enum", "φ̇d, φ̈d, θ̇d, θ̈d: 0 command filter, 1 analytic (eq 41 differentiated)",
                    type=INT32, section=OUTER_LOOP, key="ref_mode"),
          ParamSpec("MIS_TAKEOFF_SPD", 0.5, 0.05, 5.0, "m/s", "mean climb speed of a takeoff"),
          ParamSpec("MIS_CRUISE_SPD", 1.0, 0.05, 10.0, "m/s", "path speed until DO_CHANGE_SPEED"),
          ParamSpec("MIS_ACCEL", 1.0, 0.05, 10.0, "m/s²", "peak path acceleration when speeding up or slowing"),
          ParamSpec("MIS_LAND_SPD", 0.4, 0.05, 1.5, "m/s", "descent speed of a landing"),
          ParamSpec("FS_SIM_TIMEOUT", 1.0, 0.05, 60.0, "s", "simulator silence that cuts the motors"),
          ParamSpec("FS_GCS_ACTION", 0, 0, 1, "", "GCS link lost in a mission: 0 continue, 1 land", type=INT32),
          ParamSpec("FS_GCS_TIMEOUT", 5.0, 0.5, 600.0, "s", "GCS silence that counts as link lost"),
          ParamSpec("FS_TILT_MAX", 1.2, 0.1, 3.2, "rad", "tilt that aborts the flight as diverged"),
          ParamSpec("FS_POS_ERR_MAX", 5.0, 0.1, 1000.0, "m", "position error that aborts as diverged"),
          ParamSpec("FS_TIME_MAX", 300.0, 1.0, 36000.0, "s", "simulated flight time that aborts as diverged"),
          ParamSpec("MIS_TAKEOFF_ALT", 2.5, 0.2, 100.0, "m", "takeoff height above home when NAV_TAKEOFF gives none"),
          ParamSpec("RTL_RETURN_ALT", 5.0, 0.5, 100.0, "m",
                    "RTL: height above home it climbs to, if lower, before flying home (PX4: 60 m)"),
          ParamSpec("COM_DISARM_PRFLT", 10.0, -1.0, 3600.0, "s",
                    "armed on the ground without taking off this long: disarm (0 or less: never)")]
    return t


PARAMS: tuple[ParamSpec, ...] = tuple(_table())
BY_NAME: dict[str, ParamSpec] = {p.name: p for p in PARAMS}
assert all(len(p.name) <= 16 for p in PARAMS)


def to_wire(param_type: int, value: float) -> float:
    """The float PARAM_VALUE/PARAM_SET carry for ``value`` of ``param_type``, as PX4 encodes
    it (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE): a REAL32 is itself, an INT32's four
    bytes are read as the float field's four bytes (2 → 2.8e-45, not 2.0)."""
    if param_type == INT32:
        if not (math.isfinite(value) and value == int(value) and -2**31 <= value < 2**31):
            raise ValueError(f"{value!r} is not an int32")
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return value


def from_wire(param_type: int, carried: float) -> float:
    """The value a PARAM_VALUE/PARAM_SET field ``carried`` holds for ``param_type``
    (to_wire's inverse): an INT32 is the int32 in the float field's four bytes, as a float."""
    if param_type == INT32:
        return float(struct.unpack("<i", struct.pack("<f", carried))[0])
    return carried


def section_params(section: str) -> list[ParamSpec]:
    """The gains of one section (a controller or OUTER_LOOP), in their order."""
    return [p for p in PARAMS if p.section == section]


def controller_params(controller: str) -> list[ParamSpec]:
    """The gains of one controller plus the shared outer loop."""
    return section_params(controller) + section_params(OUTER_LOOP)


def gains_file_to_params(controller: str, mapping: dict, source: str) -> dict[str, float]:
    """{param name: value} from a gains-file mapping (the law's keys, and an optional
    ``outer_loop:`` section of kp, kd, …: a key it leaves out is its parameter's default, eq
    42's reading, not what the FC's own files hold, so a campaign's best.yaml flies as it was
    tuned); ConfigError naming a bad entry."""
    from quadlib.config import ConfigError, number

    mapping = dict(mapping)
    named = mapping.pop("controller", controller)
    if named != controller:
        raise ConfigError(f"{source}: controller: file is for {named!r}, not {controller!r}")
    outer = mapping.pop(OUTER_LOOP, {})
    if not isinstance(outer, dict):
        raise ConfigError(f"{source}: {OUTER_LOOP}: expected a section of kp, kd, got {outer!r}")
    out = {}
    for prefix, section, entries, required in (("", controller, mapping, True), (f"{OUTER_LOOP}.", OUTER_LOOP, outer, False)):
        specs = {p.key: p for p in section_params(section)}
        for key in entries:
            if key not in specs:
                raise ConfigError(f"{source}: {prefix}{key}: unknown key for {controller if prefix == '' else prefix[:-1]}")
        for key, spec in specs.items():
            if key not in entries:
                if required:
                    raise ConfigError(f"{source}: {prefix}{key}: missing")
                out[spec.name] = spec.default   # a file flies the same whatever fc/gains ships
                continue
            v = number(source, prefix + key, entries[key], positive=spec.min > 0)
            reason = spec.check(v)
            if reason:
                raise ConfigError(f"{source}: {prefix}{key}: {reason}")
            out[spec.name] = v
    return out
