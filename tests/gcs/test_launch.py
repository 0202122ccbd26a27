"""``gcs launch`` starts a pair a ground station can reach and stops both on Ctrl-C,
leaving no process behind and every port free."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

from gcs.link import Link
from gcs.processes import _free, ports


def test_launch_serves_a_ground_station_and_ctrl_c_stops_everything(instance):
    proc = subprocess.Popen([sys.executable, "-m", "gcs", "launch", "--instance", str(instance), "--speedup", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stdout.readline()
    assert f"instance {instance}" in first
    link = Link(f"udpin:127.0.0.1:{ports(instance)[1]}", timeout_s=20)
    assert link.heartbeat.autopilot == 12  # MAV_AUTOPILOT_PX4
    link.close()
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=20)
    assert proc.returncode == 0
    time.sleep(0.2)
    assert all(_free(p) for p in ports(instance))
    rows = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout.splitlines()
    left = [r for r in rows if f" --instance {instance} " in f" {r} " and (" sitl " in f" {r} " or " fc " in f" {r} ")]
    assert left == []
