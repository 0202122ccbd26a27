"""The checkout's own files, found from this file, so tests read the same ones from any
working directory (a relative path would quietly find nothing elsewhere)."""
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
FIGURE8 = ROOT / "missions" / "figure8.yaml"
README = ROOT / "README.md"


def paper_best_gains(controller: str) -> Path:
    """best.yaml of the paper's protocol's best campaign for ``controller`` (results.json's best_seed)."""
    import json

    best = json.loads((RESULTS / "results.json").read_text())["best_seed"][controller]
    return RESULTS / "campaigns" / f"{controller}-seed{best}" / "best.yaml"
