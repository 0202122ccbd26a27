"""Flight-controller tests. HAND_TUNED: the fixed gains the closed-loop bounds were measured with."""
from pathlib import Path

HAND_TUNED = Path(__file__).resolve().parent / "gains"
