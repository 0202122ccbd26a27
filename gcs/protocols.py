"""What the Results' campaigns share (gcs.reproduce, gcs.optimizer_study): the paper's PSO
budget, the fair-comparison study's parameter sets and where each protocol's campaigns live."""
from __future__ import annotations

import sys
from pathlib import Path

from quadlib.params import LAW_OUTER_LOOP

MISSION = "missions/figure8.yaml"
PAPER_PSO = dict(particles=10, iterations=50)   # Table 1 / section 4; λ, r1, r2 are PSOConfig's defaults
OUTER_PARAMS = LAW_OUTER_LOOP                    # tuned with the law by (b), (c)
LAW_GLOBS = {"smc": "SMC_*", "backstepping": "BS_*", "pid": "PID_*_?"}   # PID_N is not tuned (Table 1)


def say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def campaign_dir(out: Path, controller: str, seed: int, protocol: str = "a") -> Path:
    return out / ("campaigns" if protocol == "a" else f"campaigns-{protocol}") / f"{controller}-seed{seed}"


def fmt(v: float) -> str:
    """A number in the Results' tables: 4 decimals, or 3 significant digits below 1e-3."""
    return f"{v:.4f}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"


def joint_params(controller: str) -> tuple:
    """Protocol (b)'s and (c)'s tuned parameters: the law's own gains, its outer loop and its command filter."""
    return (LAW_GLOBS[controller], *OUTER_PARAMS)
