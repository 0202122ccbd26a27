"""``gcs reproduce`` end to end on a tiny PSO for protocols a, b and c: each protocol's
campaigns tune what it says and the study reports what they and the re-flown best gains gave.
In a file of its own (the suite's longest test, minutes of real processes) so that the
pytest-xdist workers, which take a file each, share the suite's time evenly."""
from __future__ import annotations

import json
import subprocess
import sys

from gcs import reproduce


def test_the_study_runs_each_protocol_and_reports_what_its_campaigns_and_flights_gave(tmp_path):
    """GIVEN the same tiny PSO, PID, two seeds, protocols a, b, c WHEN reproduced THEN each
    protocol's campaigns tune what it says, the study's numbers are those of its campaigns
    and of its best gains re-flown on two real processes, and the shipped gains are (c)'s."""
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "gcs", "reproduce", "--out", str(out), "--controllers", "pid", "--seeds", "0,1",
           "--particles", "2", "--iterations", "1", "--workers", "2", "--protocols", "a,b,c"]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stderr
    r = json.loads((out / "results.json").read_text())["study"]
    assert set(r["protocols"]) == {"a", "b", "c"}
    for p, tuned in (("a", 12), ("b", 15), ("c", 15)):
        law = r["protocols"][p]["laws"]["pid"]
        d = out / ("campaigns" if p == "a" else f"campaigns-{p}")
        results = {s: json.loads((d / f"pid-seed{s}" / "result.json").read_text()) for s in (0, 1)}
        assert law["best_fitness"] == {str(s): results[s]["best_fitness"] for s in (0, 1)}
        assert len(results[0]["best_params"]) == tuned
        seed = min((0, 1), key=lambda s: (results[s]["best_fitness"], s))
        assert law["best_seed"] == seed
        best = json.loads((d / f"pid-seed{seed}" / "best" / "summary.json").read_text())
        assert law["best"]["iae"]["total"] == best["iae"]             # re-flown on a new pair: the same bits
        assert law["best"]["iae"]["xy"] == best["per_axis"]["x"]["iae"] + best["per_axis"]["y"]["iae"]
        assert law["best"]["rmse_3d_m"] == best["metrics"]["rmse_3d_m"]
        assert set(law["robustness"]) == {slug for slug, _, _ in reproduce.STUDY_SCENARIOS}
        analytic = json.loads((out / "study" / p / "pid-analytic" / "summary.json").read_text())
        assert analytic["gains"]["POS_REF_MODE"] == 1 and law["analytic"]["iae"] == analytic["iae"]
        assert {k: v for k, v in analytic["gains"].items() if k != "POS_REF_MODE"} == \
            {k: v for k, v in best["gains"].items() if k != "POS_REF_MODE"}          # the same gains otherwise
    c = json.loads((out / "campaigns-c" / "pid-seed0" / "result.json").read_text())
    assert set(c["scenarios"]) == {"os4-nominal", "os4-all-off"}
    assert "POS_FILT_W" in c["best_params"] and "tilt ≤ 0.5" in c["objective"]
    shipped = (out / "gains" / "pid.yaml").read_text()
    assert "protocol c" in shipped and "omega_f:" in shipped
    assert r["claims"]["c"]["iae"] == ["pid"]
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "[study" not in again.stderr and "[campaign" not in again.stderr
