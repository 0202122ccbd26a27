"""GIVEN the FC's I/O shell (fc.autopilot) WHEN sending or receiving fails THEN, as the
simulator does, the error is counted by kind, the first of each kind is told on stderr and
the loop goes on, and the counts are printed when the process stops."""
from __future__ import annotations

import errno
import io
import signal
import subprocess
import sys
import time

from fc.autopilot import Autopilot, Options
from fc.param_store import ParamStore
from quadlib.vehicle import load_vehicle
from tests.pairs import ENV


class FailingSocket:
    def __init__(self, exc: OSError):
        self.exc = exc

    def sendto(self, data, addr):
        raise self.exc

    def recvfrom(self, size, flags=0):
        raise self.exc


def shell(instance, tmp_path):
    log = io.StringIO()
    ap = Autopilot(load_vehicle(), ParamStore("smc"), Options(instance=instance, log_dir=tmp_path,
                                                               outs=[("127.0.0.1", 9)]), log=log)
    for sock in (ap.sim_sock, ap.gcs_sock):
        sock.close()
    return ap, log


def warnings(log) -> list[str]:
    return [line for line in log.getvalue().splitlines() if line.startswith("fc: warning:")]


def test_send_errors_are_counted_and_the_first_of_each_kind_told(instance, tmp_path):
    ap, log = shell(instance, tmp_path)
    ap.sim_sock = FailingSocket(OSError(errno.ENOBUFS, "No buffer space available"))
    ap.gcs_sock = FailingSocket(PermissionError(errno.EACCES, "Permission denied"))
    for _ in range(3):
        ap.tele.send_now(0)                       # a HEARTBEAT to both ground-station endpoints
        ap._send_sim(b"\xfd")
    assert ap.counts == {"send_gcs": 6, "send_sim": 3}
    told = warnings(log)
    assert len(told) == 2
    assert "cannot send to ground station 127.0.0.1:" in told[0] and "Permission denied" in told[0]
    assert "cannot send to the simulator" in told[1] and "No buffer space available" in told[1]


def test_receive_errors_are_counted_and_the_first_of_each_kind_told(instance, tmp_path):
    ap, log = shell(instance, tmp_path)
    handled = []
    for _ in range(2):
        ap._drain(FailingSocket(ConnectionRefusedError(errno.ECONNREFUSED, "Connection refused")),
                  lambda *a: handled.append(a), "sim")
        ap._drain(FailingSocket(OSError(errno.EIO, "Input/output error")), lambda *a: handled.append(a), "gcs")
    assert handled == []
    assert ap.counts == {"refused_sim": 2, "recv_gcs": 2}
    assert len(warnings(log)) == 2


def test_the_process_prints_its_error_counts_when_it_stops(instance, tmp_path):
    # 255.255.255.255 without SO_BROADCAST: every send to that --out endpoint is refused by the kernel
    fc = subprocess.Popen([sys.executable, "-m", "fc", "--instance", str(instance), "--log-dir", str(tmp_path),
                           "--out", "udp:255.255.255.255:9"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True, env=ENV)
    early = []
    try:
        assert fc.stderr.readline().startswith("fc: instance")     # listening, signals handled
        end = time.monotonic() + 30                                # until the first refused send is told
        while time.monotonic() < end and not any("cannot send" in line for line in early):
            early.append(fc.stderr.readline())
        time.sleep(1.2)                                            # and another HEARTBEAT or two, counted
    finally:
        fc.send_signal(signal.SIGTERM)
        err = fc.communicate(timeout=20)[1]
    assert fc.returncode == 0
    lines = "".join(early).splitlines() + err.splitlines()
    assert len([line for line in lines if "cannot send to ground station 255.255.255.255:9" in line]) == 1
    last = lines[-1]
    assert last.startswith("fc: stopped after 0 flights (") and "send_gcs " in last
