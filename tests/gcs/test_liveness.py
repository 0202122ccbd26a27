"""GIVEN ``gcs fly`` flying a real-time mission WHEN its flight controller dies (kill -9)
or hangs (SIGSTOP) mid-flight THEN the ground station notices the silence (no HEARTBEAT)
and stops in seconds with one line and a non-zero status, instead of waiting minutes for
a report that will never come."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from gcs.link import FC_SILENCE_S
from quadlib.simlink import fc_port, gcs_port
from tests.pairs import pair
from tests.paths import FIGURE8, ROOT


def wait_armed(instance: int, seconds: float = 60.0) -> None:
    """Watch the FC as a second, raw pymavlink ground station until it reports armed."""
    watch = mavutil.mavlink_connection(f"udpout:127.0.0.1:{fc_port(instance)}", source_system=200, dialect="common")
    try:
        end = time.monotonic() + seconds
        beat = 0.0
        while time.monotonic() < end:
            if time.monotonic() - beat > 0.5:
                watch.mav.heartbeat_send(6, 8, 0, 0, 0)   # GCS, no autopilot: the FC learns our address
                beat = time.monotonic()
            hb = watch.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
            if hb is not None and hb.get_srcComponent() == 1 and hb.base_mode & 128:
                return
        raise AssertionError("the flight never armed")
    finally:
        watch.close()


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGSTOP], ids=["dead", "hung"])
def test_gcs_fly_reports_a_silent_flight_controller_in_seconds(tmp_path, instance, how):
    with pair(instance, tmp_path, sim_args=("--speedup", "1"), connect=False) as (_, _, fc):
        gcs = subprocess.Popen([sys.executable, "-m", "gcs", "fly", str(FIGURE8), "--connect",
                                f"udpin:127.0.0.1:{gcs_port(instance)}", "--out", str(tmp_path / "out")],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        try:
            wait_armed(instance)
            os.kill(fc.pid, how)
            t0 = time.monotonic()
            _, err = gcs.communicate(timeout=60)
            took = time.monotonic() - t0
        finally:
            if how == signal.SIGSTOP:
                os.kill(fc.pid, signal.SIGCONT)
            if gcs.poll() is None:
                gcs.kill()
    assert gcs.returncode != 0 and err.count("\n") == 1 and "went silent" in err, err
    assert FC_SILENCE_S - 1.0 < took < FC_SILENCE_S + 4.0     # seconds, not the 600 s report timeout
