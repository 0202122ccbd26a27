"""Compare finished flights and campaigns: the paper's table of indices per controller and
overlaid figures in the style of Figs. 4–8."""
from __future__ import annotations

import json
from pathlib import Path

from quadlib import flightlog
from quadlib.config import ConfigError
from quadlib.indices import INDEX_NAMES


def find_flight(path: Path) -> Path:
    """A folder with summary.json (a flight) or best/summary.json (a campaign)."""
    for candidate in (path / "summary.json", path / "best" / "summary.json"):
        if candidate.exists():
            return candidate.parent
    raise ConfigError(f"{path}: neither a flight (summary.json) nor a campaign (best/summary.json)")


def markdown(rows: list[tuple[str, dict]]) -> str:
    head = "| run | controller | outcome | axis | IAE | ISE | ITAE | ITSE |\n|---|---|---|---|---:|---:|---:|---:|"
    lines = [head]
    for label, s in rows:
        for axis in ("x", "y", "z", "total"):
            i = s["per_axis"][axis]
            first = axis == "x"
            lines.append(f"| {label if first else ''} | {s['controller'] if first else ''} | "
                         f"{s['outcome'].lower() if first else ''} | {axis} | "
                         + " | ".join(f"{i[k]:.4f}" for k in INDEX_NAMES) + " |")
    return "\n".join(lines)


def report(paths: list[Path], out: Path) -> str:
    rows, logs = [], {}
    for p in paths:
        d = find_flight(Path(p))
        s = json.loads((d / "summary.json").read_text())
        label = Path(p).name
        rows.append((label, s))
        logs[f"{label} ({s['controller']})"], _ = flightlog.read(d / "flight.csv")
    out.mkdir(parents=True, exist_ok=True)
    from gcs import plots
    plots.flight_figures(logs, out)
    conv = {}
    for p in paths:
        r = Path(p) / "result.json"
        if r.exists():
            data = json.loads(r.read_text())
            conv[f"{Path(p).name} ({data['controller']})"] = data["convergence"]
    if conv:
        plots.convergence(conv, out / "convergence.png")
    text = markdown(rows)
    (out / "report.md").write_text(text + "\n")
    return text
