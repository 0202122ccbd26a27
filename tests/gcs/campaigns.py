"""Small real campaigns shared by the campaign and cluster tests: a short figure-8 and the
``gcs tune`` command line, its results, and the processes it starts."""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from tests.pairs import OWN_CHILDREN_ENV

MISSION = """home: {latitude_deg: 43.5867, longitude_deg: 13.5150, altitude_amsl_m: 100.0}
start_m: [1.0, 0.0]
takeoff_altitude_m: 1.0
path: {shape: figure8, x_amplitude_m: 0.5, y_amplitude_m: 0.25, altitude_m: 1.0, waypoints: 8, speed_m_s: 1.0}
land: start
"""
ARGS = ("--controller", "pid", "--particles", "3", "--iterations", "3", "--seed", "7")


def tune(mission, out, *extra, wait=True, own_pairs=False):
    """``gcs tune`` with the ARGS above; its pairs forked from this worker's fork server, or
    with ``own_pairs`` new interpreters that are its children (for a test that finds them
    with ``children``)."""
    cmd = [sys.executable, "-m", "gcs", "tune", *ARGS, "--mission", str(mission), "--out", str(out), *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=OWN_CHILDREN_ENV if own_pairs else None)
    if not wait:
        return proc
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    return stdout, stderr


# a robust campaign (tests/gcs/test_robust_campaign.py, test_cluster.py): gains with the outer
# loop and filter, a parameter held, a tilt limit, the nominal and a heavier true vehicle
TUNED = ("--params", "PID_ROLL_P", "PID_PITCH_P", "POS_KP", "POS_KD", "POS_FILT_W")
TILT_LIMIT = 0.02   # rad: below what the small figure-8 needs, so the limit's penalty shows


def robust_args(heavy):
    from quadlib.vehicle import DEFAULT_VEHICLE

    return (*TUNED, "--set", "POS_TILT_MAX=0.4", "--limit", f"tilt={TILT_LIMIT}",
            "--scenarios", str(DEFAULT_VEHICLE), str(heavy))


def records(out: Path) -> dict:
    """{(iteration, particle, scenario): record} of a robust campaign's trial log."""
    recs = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    return {(r["iteration"], r["particle"], r["scenario"]): r for r in recs}


def result(out: Path) -> dict:
    r = json.loads((out / "result.json").read_text())
    r.pop("trials_flown_now")
    return r


def trials(out: Path) -> dict:
    recs = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    return {(r["iteration"], r["particle"]): (r["params"], r["fitness"]) for r in recs}


def children(pid: int, module: str) -> list[int]:
    """The ``python -m module`` processes whose parent is ``pid`` (a campaign run with
    ``own_pairs``, or a Dask worker started with OWN_CHILDREN_ENV)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().split(b"\0")
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid and b"-m" in cmd and module.encode() in cmd:
            found.append(int(entry.name))
    return found


def wait_for_trials(out: Path, n: int, seconds: float = 120) -> Path:
    """The campaign's trial log, once it holds ``n`` finished trials (or the time is up)."""
    log = out / "trials.jsonl"
    end = time.monotonic() + seconds
    while time.monotonic() < end and (not log.exists() or len(log.read_text().splitlines()) < n):
        time.sleep(0.02)
    return log


def free_port() -> int:
    """A loopback TCP port free a moment ago (for a third-party server the test starts)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"
