"""What a campaign minimises: the fitness of one flight and of a set of scenarios.

The paper's fitness (the default) is the total IAE (x + y + z) of the mission. A user may
score any of IAE, ISE, ITAE, ITSE, per axis with weights, add a weighted control-effort or
rotor-saturation term (quadlib.flightlog.flight_metrics), and set physical limits (largest
tilt, tilt rate, saturated fraction): a flight past a limit is penalised in proportion to
how far past it is. A flight that does not complete (crash, divergence, early touchdown)
scores PENALTY plus what it flew. With several scenarios (vehicle files the simulator flies:
mass or inertia off, wind, noise) the gains' fitness is the mean or the worst of theirs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadlib.config import ConfigError
from quadlib.indices import INDEX_NAMES

PENALTY = 1000.0          # added to the index flown so far when a flight does not complete
LIMIT_PENALTY = 100.0     # a limit exceeded adds LIMIT_PENALTY · (1 + excess / limit)
LIMITS = {"tilt": ("tilt_max_rad", "rad"), "tilt_rate": ("tilt_rate_max_rad_s", "rad/s"),
          "saturation": ("saturated", "fraction of control periods")}
AGGREGATES = ("mean", "worst")


@dataclass(frozen=True)
class Objective:
    index: str = "iae"
    weights: tuple = (1.0, 1.0, 1.0)      # x, y, z
    effort: float = 0.0                   # weight of flight_metrics' effort (1/s²)
    saturation: float = 0.0               # weight of the saturated fraction
    limits: tuple = ()                    # ((name, value), ...), names of LIMITS
    robust: str = "mean"                  # how scenarios combine: AGGREGATES

    def __post_init__(self):
        if self.index not in INDEX_NAMES:
            raise ConfigError(f"--index: {self.index!r} is not one of {', '.join(INDEX_NAMES)}")
        if len(self.weights) != 3 or not all(math.isfinite(w) and w >= 0 for w in self.weights) \
                or not any(self.weights):
            raise ConfigError(f"--weights: expected three finite weights x,y,z ≥ 0, not all 0; got {self.weights!r}")
        for name, w in (("--effort", self.effort), ("--saturation", self.saturation)):
            if not (math.isfinite(w) and w >= 0):
                raise ConfigError(f"{name}: the weight must be finite and ≥ 0, got {w!r}")
        for name, value in self.limits:
            if name not in LIMITS:
                raise ConfigError(f"--limit: {name!r} is not one of {', '.join(LIMITS)}")
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"--limit: {name} must be finite and ≥ 0, got {value!r}")
        if self.robust not in AGGREGATES:
            raise ConfigError(f"--robust: {self.robust!r} is not one of {', '.join(AGGREGATES)}")

    @property
    def is_papers(self) -> bool:
        """The paper's fitness: total IAE, nothing else."""
        return self == Objective(robust=self.robust)

    def describe(self) -> str:
        """One line for people: what is minimised."""
        name = self.index.upper()
        text = (f"total {name}" if self.weights == (1.0, 1.0, 1.0) else
                " + ".join(f"{w:g}·{name}_{a}" for w, a in zip(self.weights, "xyz") if w))
        if self.effort:
            text += f" + {self.effort:g}·effort"
        if self.saturation:
            text += f" + {self.saturation:g}·saturated"
        if self.limits:
            text += " with " + ", ".join(f"{n} ≤ {v:g}" for n, v in self.limits)
        return text

    def score(self, summary: dict) -> float:
        """One flight's fitness from its summary (indices per axis, outcome, metrics)."""
        if self.weights == (1.0, 1.0, 1.0):
            value = summary[self.index]   # the total, summed x + y + z as the FC sums it
        else:
            per = summary["per_axis"]
            value = sum(w * per[a][self.index] for w, a in zip(self.weights, "xyz") if w)
        value = value if math.isfinite(value) else 0.0
        m = summary.get("metrics")
        if self.effort or self.saturation or self.limits:
            value += self.effort * m["effort"] + self.saturation * m["saturated"]
            for name, limit in self.limits:
                got = m[LIMITS[name][0]]
                if got > limit:
                    value += LIMIT_PENALTY * (1.0 + (got - limit) / (limit if limit > 0 else 1.0))
        return float(value if summary["completed"] else PENALTY + value)

    def combine(self, scores) -> float:
        """The gains' fitness from their scenarios' (one scenario: its own)."""
        scores = [float(s) for s in scores]
        if len(scores) == 1:
            return scores[0]
        return max(scores) if self.robust == "worst" else float(sum(scores) / len(scores))


def parse_limits(texts) -> tuple:
    """``NAME=VALUE`` strings (tilt=0.5) into Objective.limits; ConfigError naming a bad one."""
    out = []
    for text in texts or ():
        name, sep, value = text.partition("=")
        if not sep:
            raise ConfigError(f"--limit: expected NAME=VALUE (one of {', '.join(LIMITS)}), got {text!r}")
        try:
            v = float(value)
        except ValueError:
            raise ConfigError(f"--limit: {name}: {value!r} is not a number") from None
        out.append((name.strip(), v))
    return tuple(out)


def parse_weights(text: str | None) -> tuple:
    if text is None:
        return (1.0, 1.0, 1.0)
    try:
        w = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--weights: expected x,y,z numbers, got {text!r}") from None
    if len(w) != 3:
        raise ConfigError(f"--weights: expected three numbers x,y,z, got {text!r}")
    return w
