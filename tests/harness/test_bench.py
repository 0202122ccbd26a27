"""``python -m harness.bench`` at a tiny size: it runs end to end, prints its table, writes its JSON,
and holds the two flights bit-identical. No wall-clock assertion: speed is for reading."""
from __future__ import annotations

import json
import subprocess
import sys

from tests.gcs.campaigns import MISSION


def test_bench_runs_at_a_tiny_size(tmp_path):
    mission = tmp_path / "small8.yaml"
    mission.write_text(MISSION)
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, "-m", "harness.bench", "--mission", str(mission), "--repeat", "1",
                        "--campaign-missions", "1", "--workers", "2", "--json", str(out), "--out", str(tmp_path / "b")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    b = json.loads(out.read_text())
    assert b["bit_identical"] is True and b["control_steps"] > 100
    for key in ("in_process", "full_system"):
        assert b[key]["wall_s"]["median"] > 0 and b[key]["rtf"]["median"] > 0
    assert b["full_system"]["startup_s"]["n"] == 1 and b["full_system"]["startup_s"]["median"] > 0
    assert b["campaign"]["workers"] == 2 and b["campaign"]["missions_per_min_n"]["median"] > 0
    assert set(b["step_breakdown_us"]) >= {"physics_us", "control_us", "mavlink_codec_us", "socket_and_scheduling_us"}
    assert 0 < b["campaign"]["machine_efficiency"] < 2
    assert "real-time factor" in r.stdout and "parallel efficiency" in r.stdout
