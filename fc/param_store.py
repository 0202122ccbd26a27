"""The FC's parameter values, validated against quadlib.params, the controller they
describe, and the parameter protocol that serves them (``ParamServer``). Values are kept as
MAVLink carries them (float32; an INT32 parameter's a whole number), so what a GCS reads
back is exactly what flies; INT32 values travel bytewise, as PX4 sends them."""
from __future__ import annotations

from pathlib import Path

from pymavlink.dialects.v20 import common as mav

from fc.control import Controller, ControlModel
from fc.control.gains import GAINS_DIR, gains_from_params
from fc.executor import Speeds
from fc.flight import Limits
from quadlib.config import load_yaml_mapping
from quadlib.params import (BY_NAME, CONTROLLERS, LAW_OUTER_LOOP, OUTER_LOOP, PARAMS, from_wire, gains_file_to_params,
                            section_params, to_wire)
from quadlib.simlink import f32

INDEX: dict[str, int] = {p.name: i for i, p in enumerate(PARAMS)}   # param_id → param_index
OUTER_PARAMS = section_params(OUTER_LOOP)
TYPE_NAMES = {t: e.name.removeprefix("MAV_PARAM_TYPE_") for t, e in mav.enums["MAV_PARAM_TYPE"].items()}


class ParamStore:
    def __init__(self, controller: str, gains_path: str | Path | None = None):
        self.values: dict[str, float] = {p.name: f32(p.default) for p in PARAMS if p.section is None}
        # every law's gains, and each law's own outer loop (LAW_OUTER_LOOP from its file, tuned with it)
        files = {}
        for name in CONTROLLERS:
            path = gains_path if (name == controller and gains_path) else GAINS_DIR / f"{name}.yaml"
            files[name] = {k: f32(v) for k, v in gains_file_to_params(name, load_yaml_mapping(path), str(path)).items()}
            self.values.update({p.name: files[name][p.name] for p in section_params(name)})
        self.own_outer = {name: {n: read[n] for n in LAW_OUTER_LOOP} for name, read in files.items()}
        self.values.update({p.name: files[controller][p.name] for p in OUTER_PARAMS})   # POS_*: one set, as in PX4
        self.values["CTRL_TYPE"] = float(CONTROLLERS.index(controller))

    @property
    def names(self) -> list[str]:
        return [p.name for p in PARAMS]

    def set(self, name: str, value: float) -> str | None:
        """Store ``value`` (as float32) or return why it is refused. The outer-loop gains tuned
        with each law (LAW_OUTER_LOOP: POS_KP, POS_KD, POS_FILT_W) follow the law: a CTRL_TYPE
        that changes it brings the new law's own (from its gains file, or as last set while it
        was the law), so a switch never flies one law with another's outer loop; the tilt
        clamp and the reference mode stay as they are. ``changed_with`` names what a switch
        changed, for the protocol to announce."""
        spec = BY_NAME.get(name)
        if spec is None:
            return f"unknown parameter {name!r}"
        reason = spec.check(value)
        if reason is None:
            reason = spec.check(f32(value))
        if reason:
            return reason
        before = self.controller_name
        self.values[name] = f32(value)
        if name in LAW_OUTER_LOOP:
            self.own_outer[before][name] = f32(value)
        elif name == "CTRL_TYPE" and self.controller_name != before:
            self.values.update(self.own_outer[self.controller_name])
        return None

    def changed_with(self, name: str, old: dict[str, float]) -> list[str]:
        """The parameters other than ``name`` whose values differ from ``old`` (a copy of
        ``values`` taken before a set)."""
        return [n for n, v in self.values.items() if n != name and old.get(n) != v]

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


class ParamServer:
    """The parameter microservice on the FC side (mavlink.io parameter protocol):
    PARAM_REQUEST_LIST → every PARAM_VALUE; PARAM_REQUEST_READ by index or, with index −1,
    by name → its PARAM_VALUE; PARAM_SET → the PARAM_VALUE now held (the old value when
    refused, with a STATUSTEXT saying why; nothing for an unknown name). An INT32 value is
    carried bytewise (quadlib.params.to_wire), as PX4 does and AUTOPILOT_VERSION says
    (PARAM_ENCODE_BYTEWISE); a PARAM_SET whose param_type is not the parameter's is refused,
    since its float could be either encoding. No sockets: built with ``send(msg)`` and
    ``text(message, severity)``, as fc.mission_server.MissionServer."""

    def __init__(self, store: ParamStore, mav_codec, send, text):
        self.store, self.mav, self.send, self.text = store, mav_codec, send, text

    def handle(self, msg, now: float | None = None) -> bool:
        """Serve a parameter-protocol message; False if it is not one (``now``: unused, the
        protocol has no timeouts on this side)."""
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            for index in range(len(PARAMS)):
                self._value(index)
        elif kind == "PARAM_REQUEST_READ":
            index = msg.param_index if msg.param_index >= 0 else INDEX.get(msg.param_id)
            if index is not None and 0 <= index < len(PARAMS):
                self._value(index)
        elif kind == "PARAM_SET":
            self._set(msg.param_id, msg.param_value, msg.param_type)
        else:
            return False
        return True

    def echo(self, name: str) -> None:
        """The PARAM_VALUE of ``name`` as held now (a refused write's answer); nothing for an
        unknown name."""
        index = INDEX.get(name)
        if index is not None:
            self._value(index)

    def _value(self, index: int) -> None:
        spec = PARAMS[index]
        self.send(self.mav.param_value_encode(spec.name.encode(), to_wire(spec.type, self.store.values[spec.name]),
                                              spec.type, len(PARAMS), index))

    def _set(self, name: str, carried: float, param_type: int) -> None:
        index = INDEX.get(name)
        if index is None:
            self.text(f"PARAM_SET refused: unknown parameter {name}", mav.MAV_SEVERITY_WARNING)
            return
        spec = PARAMS[index]
        if param_type != spec.type:
            reason = f"{name} is {TYPE_NAMES[spec.type]}, sent as {TYPE_NAMES.get(param_type, param_type)}"
        else:
            old = dict(self.store.values)
            reason = self.store.set(name, from_wire(spec.type, carried))
        if reason:
            self.text(f"PARAM_SET refused: {reason}", mav.MAV_SEVERITY_WARNING)
        else:   # what the set changed besides: each PARAM_VALUE before the echo, so a client that
            # waits for the echo has them behind it (the protocol: PARAM_VALUE whenever one changes)
            followed = self.store.changed_with(name, old)
            for other in followed:
                self._value(INDEX[other])
            if followed:
                self.text(f"{name} {self.store.controller_name}: its own outer loop, {' '.join(followed)} changed",
                          mav.MAV_SEVERITY_INFO)
        self._value(index)
