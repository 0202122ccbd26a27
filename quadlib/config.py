"""Load YAML parameter files into plain dicts with one-line, actionable errors.

Every loader in quadtune goes through here, so a bad file always reads the same way:
``<file>: <key>: <reason>``.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml


class ConfigError(ValueError):
    """A parameter file is unreadable or holds a bad value; the message names file and key."""


def read_text(path: str | Path) -> str:
    """A text file's contents; ConfigError if it cannot be read or is not UTF-8 text."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read file ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text file (byte {exc.start} is not UTF-8)") from None


def load_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """Read a YAML file whose top level must be a mapping."""
    path = Path(path)
    text = read_text(path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or "not valid YAML"
        raise ConfigError(f"{path}: {where}{problem}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of key: value")
    return data


def number(source: str, key: str, value: Any, *, signed: bool = False, positive: bool = False) -> float:
    """Check one numeric entry: finite, and non-negative unless ``signed``, > 0 if ``positive``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{source}: {key}: expected a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:   # an integer beyond any float
        raise ConfigError(f"{source}: {key}: must be finite, got an integer of {len(str(value))} digits") from None
    if not math.isfinite(value):
        raise ConfigError(f"{source}: {key}: must be finite, got {value!r}")
    if not signed and value < 0:
        raise ConfigError(f"{source}: {key}: must not be negative, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{source}: {key}: must be greater than zero, got {value!r}")
    return value


def integer(source: str, key: str, value: Any, lo: int, hi: int) -> int:
    """Check one integer entry in [lo, hi] (a float with an integral value is accepted)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (
            isinstance(value, float) and not (math.isfinite(value) and value == int(value))):
        raise ConfigError(f"{source}: {key}: expected an integer, got {value!r}")
    if not lo <= value <= hi:
        raise ConfigError(f"{source}: {key}: {int(value)} is outside [{lo}, {hi}]")
    return int(value)


def vector3(source: str, key: str, value: Any) -> tuple[float, float, float]:
    """Check a list of exactly three finite numbers (signed)."""
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ConfigError(f"{source}: {key}: expected a list of 3 numbers, got {value!r}")
    return tuple(number(source, f"{key}[{i}]", v, signed=True) for i, v in enumerate(value))  # type: ignore[return-value]


def reject_unknown(source: str, data: Mapping[str, Any], known: Iterable[str]) -> None:
    """Refuse keys the loader does not know: a typo must not silently become a default."""
    unknown = sorted(set(data) - set(known), key=str)
    if unknown:
        raise ConfigError(f"{source}: {unknown[0]}: unknown key (known keys: {', '.join(sorted(known))})")


def require(source: str, data: Mapping[str, Any], key: str) -> Any:
    if key not in data:
        raise ConfigError(f"{source}: {key}: missing")
    return data[key]


def param(default: Any = None, *, unit: str, doc: str, signed: bool = False, positive: bool = False):
    """A dataclass field that is a parameter: unit and meaning as data, checked by ``from_mapping``.

    ``default=None`` means the key is required in the file.
    """
    import dataclasses

    meta = {"unit": unit, "doc": doc, "signed": signed, "positive": positive}
    if default is None:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def from_mapping(cls, data: Mapping[str, Any], source: str):
    """Build the frozen dataclass ``cls`` from ``data``, validating every field by its metadata.

    Fields whose type is itself a dataclass are read from a nested mapping (a section);
    fields with a tuple default are 3-vectors. Unknown keys are refused.
    """
    import dataclasses

    fields = {f.name: f for f in dataclasses.fields(cls)}
    reject_unknown(source, data, fields)
    values: dict[str, Any] = {}
    for name, f in fields.items():
        if dataclasses.is_dataclass(f.default_factory if f.default_factory is not dataclasses.MISSING else None):
            section = data.get(name, {})
            if section is None:
                section = {}
            if not isinstance(section, dict):
                raise ConfigError(f"{source}: {name}: expected a section of key: value")
            values[name] = from_mapping(f.default_factory, section, f"{source}: {name}")
            continue
        required = f.default is dataclasses.MISSING
        if name not in data:
            if required:
                raise ConfigError(f"{source}: {name}: missing")
            continue
        meta = f.metadata
        if isinstance(f.default, tuple):
            values[name] = vector3(source, name, data[name])
        else:
            values[name] = number(source, name, data[name], signed=meta.get("signed", False),
                                  positive=meta.get("positive", False))
    return cls(**values)
