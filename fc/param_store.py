"""The FC's parameter values, validated against quadlib.params, and the controller they
describe. Values are kept as MAVLink carries them (float32), so what a GCS reads back is
exactly what flies."""
from __future__ import annotations

from pathlib import Path

from fc.control import Controller, ControlModel
from fc.control.gains import GAINS_DIR, gains_from_params
from fc.executor import Speeds
from fc.flight import Limits
from quadlib.config import load_yaml_mapping
from quadlib.params import BY_NAME, CONTROLLERS, OUTER_LOOP, PARAMS, gains_file_to_params
from quadlib.simlink import f32


class ParamStore:
    def __init__(self, controller: str, gains_path: str | Path | None = None):
        self.values: dict[str, float] = {p.name: f32(p.default) for p in PARAMS if p.section in (None, OUTER_LOOP)}
        for name in CONTROLLERS:
            path = gains_path if (name == controller and gains_path) else GAINS_DIR / f"{name}.yaml"
            self.values.update({k: f32(v) for k, v in
                                gains_file_to_params(name, load_yaml_mapping(path), str(path)).items()})
        self.values["CTRL_TYPE"] = float(CONTROLLERS.index(controller))

    @property
    def names(self) -> list[str]:
        return [p.name for p in PARAMS]

    def set(self, name: str, value: float) -> str | None:
        """Store ``value`` (as float32) or return why it is refused."""
        spec = BY_NAME.get(name)
        if spec is None:
            return f"unknown parameter {name!r}"
        reason = spec.check(value)
        if reason is None:
            reason = spec.check(f32(value))
        if reason:
            return reason
        self.values[name] = f32(value)
        return None

    @property
    def controller_name(self) -> str:
        return CONTROLLERS[int(self.values["CTRL_TYPE"])]

    def gains(self, controller: str | None = None):
        """The gains dataclass of ``controller`` (default: CTRL_TYPE) from current values."""
        return gains_from_params(controller or self.controller_name, self.values)

    def make_controller(self, model: ControlModel, dt_s: float) -> Controller:
        return Controller(self.controller_name, self.gains(), model, dt_s)

    def speeds(self) -> Speeds:
        v = self.values
        return Speeds(v["MIS_TAKEOFF_SPD"], v["MIS_CRUISE_SPD"], v["MIS_LAND_SPD"], v["MIS_ACCEL"])

    def limits(self) -> Limits:
        v = self.values
        return Limits(v["FS_TILT_MAX"], v["FS_POS_ERR_MAX"], v["FS_TIME_MAX"])
