"""``python -m harness.bench`` at a tiny size: it runs end to end, prints its table, writes its JSON
and bench.png, and holds the two flights bit-identical at every rate. No wall-clock assertion:
speed is for reading; what is asserted is what the run must be made of (steps per rate and
length, phases that add up to the command, every worker count and the Dask cluster)."""
from __future__ import annotations

import json
import subprocess
import sys

import matplotlib.image
import pytest

from tests.gcs.campaigns import MISSION


def test_bench_runs_at_a_tiny_size(tmp_path):
    mission = tmp_path / "small8.yaml"
    mission.write_text(MISSION)
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, "-m", "harness.bench", "--mission", str(mission), "--repeat", "1",
                        "--campaign-missions", "1", "--workers", "2", "--json", str(out), "--out", str(tmp_path / "b"),
                        "--figure", str(tmp_path / "bench.png")],
                       capture_output=True, text=True, timeout=1800)   # ~110 s idle; 600 s ran out beside a campaign
    assert r.returncode == 0, r.stderr
    b = json.loads(out.read_text())
    assert b["bit_identical"] is True and b["control_steps"] > 100
    for key in ("in_process", "full_system"):
        assert b[key]["wall_s"]["median"] > 0 and b[key]["rtf"]["median"] > 0
    assert b["full_system"]["startup_s"]["n"] == 1 and b["full_system"]["startup_s"]["median"] > 0
    assert b["pairs_forked"] is True and "(pairs forked" in r.stdout   # from the suite's server (conftest)
    assert b["campaign"]["workers"] == 2 and b["campaign"]["missions_per_min_n"]["median"] > 0
    assert set(b["step_breakdown_us"]) >= {"physics_us", "control_us", "mavlink_codec_us", "socket_and_scheduling_us"}
    assert 0 < b["campaign"]["machine_efficiency"] < 2
    assert "real-time factor" in r.stdout and "parallel efficiency" in r.stdout

    # the link against its floor, measured in the same run
    lk = b["link"]
    assert lk["handover_us"]["n"] == 5 and lk["handover_us"]["min"] > 0 and lk["unpinned_step_us"]["n"] == 1
    assert lk["overhead_step_us"]["median"] == pytest.approx(
        lk["full_system_step_us"]["median"] - lk["in_process_step_us"]["median"])
    assert lk["overhead_to_handover"] == pytest.approx(lk["overhead_step_us"]["median"] / lk["handover_us"]["median"])
    # the two processes share one CPU: their CPU time per step is about the step (within the clock tick)
    cpu = lk["process_cpu_step_us"]
    assert set(cpu) == {"sitl_user", "sitl_system", "fc_user", "fc_system"}
    assert sum(v["median"] for v in cpu.values()) > 0.3 * lk["full_system_step_us"]["median"]
    # gcs fly end to end: the phases it records plus the interpreter's start add up to the command
    fly = b["fly"]
    assert fly["command_s"]["n"] == 1
    assert all(v["min"] >= 0 for v in fly["phases_s"].values()), fly["phases_s"]
    assert fly["phases_s"]["flight_s"] == fly["summary_wall_time_s"]     # the flight phase is the flight's own
    assert fly["phases_s"]["summary_csv_figures_s"]["median"] > 0
    assert fly["phases_s"]["mission_and_pair_start_s"]["median"] > fly["phases_s"]["connect_params_upload_s"]["median"]
    # and with a fork server (gcs forkserver): the same phases, the pair's start a fork, not two interpreters
    forked = b["fly_forked"]
    assert forked["command_s"]["n"] == 1 and set(forked["phases_s"]) == set(fly["phases_s"])
    assert forked["phases_s"]["mission_and_pair_start_s"]["median"] < 0.5 * fly["phases_s"]["mission_and_pair_start_s"]["median"]
    assert "the pair forked" in r.stdout
    # rates: the same flight, so control steps = flight time x control rate (one more at most, the landing's)
    rates = {(r["control_hz"], r["physics_hz"]): r for r in b["scaling"]["rates"]}
    assert set(rates) == {(250, 1000), (500, 1000), (1000, 1000), (250, 2000), (250, 4000)}
    base = rates[250, 1000]["control_steps"]
    assert base == b["control_steps"]
    for (c, _), r in rates.items():
        assert abs(r["control_steps"] - base * c / 250) <= 2 * c / 250, (c, r["control_steps"])
    # lengths: the path at half and a quarter of its speed: longer flights (the take-off and landing as they were)
    lengths = b["scaling"]["lengths"]
    assert [r["duration_factor"] for r in lengths] == [1, 2, 4]
    assert lengths[0]["control_steps"] == b["control_steps"]
    t = [r["flight_time_s"] for r in lengths]
    assert t[0] < t[1] < t[2]
    # workers: every count up to the CPUs, and the Dask cluster (in the test extra) of that size
    w = b["scaling"]["workers"]
    assert [r["workers"] for r in w["local"]] == sorted({*range(1, w["cores"] + 1), 2})   # and --workers 2
    assert w["dask"]["workers"] == w["cores"] and w["dask"]["missions_per_min"]["median"] > 0
    img = matplotlib.image.imread(tmp_path / "bench.png")
    assert img.shape[:2] == (round(7.5 * 110), 10 * 110)
