"""The checkout's own files, found from this file, so tests read the same ones from any
working directory (a relative path would quietly find nothing elsewhere)."""
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
FIGURE8 = ROOT / "missions" / "figure8.yaml"
README = ROOT / "README.md"
