"""GIVEN a passphrase file WHEN the ground station's commands take ``--signing-key`` — ``gcs
fly`` on its own pair, ``gcs launch`` with MAVProxy 1.8 (its ``signing`` module, driven
through its prompt) and ``gcs upload`` beside it — THEN the signed ones command the FC, the
unsigned ones are refused with the protocol's answer, and the signed flight's indices are
those of the in-process loop flying the same mission."""
from __future__ import annotations

import json
import signal
import subprocess
import sys

import numpy as np

from fc.param_store import ParamStore
from gcs import missionfile
from harness.closed_loop import fly_mission
from quadlib import flightlog
from quadlib.simlink import fc_port, gcs_port
from quadlib.vehicle import load_vehicle
from tests import mavproxy
from tests.paths import FIGURE8, ROOT

PASSPHRASE = "correct-horse-battery"


def keyfile(tmp_path):
    path = tmp_path / "signing.key"
    path.write_text(PASSPHRASE + "\n")
    return path


def gcs(*args, cwd=ROOT, timeout=180):
    return subprocess.run([sys.executable, "-m", "gcs", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def test_gcs_fly_with_a_signing_key_flies_a_signed_pair(tmp_path):
    r = gcs("fly", FIGURE8, "--signing-key", keyfile(tmp_path), "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    m = missionfile.load(FIGURE8)
    v = load_vehicle()
    rows = np.asarray(fly_mission(v, v, ParamStore("smc"), m.items, m.home, start_position_m=(*m.start_m, 0.0)).rows)
    assert summary["iae"] == flightlog.log_indices(rows)["total"]["iae"] and summary["outcome"] == "COMPLETED"


def test_mavproxy_commands_a_signed_launch_only_with_signing_key_and_gcs_upload_only_signed(tmp_path, instance):
    key = keyfile(tmp_path)
    launch = subprocess.Popen([sys.executable, "-m", "gcs", "launch", "--instance", str(instance), "--speedup", "0",
                               "--signing-key", str(key), "--log-dir", str(tmp_path / "logs")],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        banner = [launch.stdout.readline() for _ in range(7)]
        assert any("signing key <the passphrase in" in ln for ln in banner), banner
        # gcs upload beside it, to the FC's own port: refused unsigned, accepted signed
        url = f"udpout:127.0.0.1:{fc_port(instance)}"
        unsigned = gcs("upload", FIGURE8, "--connect", url)
        assert unsigned.returncode == 1 and "MISSION_ACK: MAV_MISSION_DENIED" in unsigned.stdout, unsigned
        signed = gcs("upload", FIGURE8, "--connect", url, "--signing-key", key)
        assert signed.returncode == 0 and "MISSION_ACK: MAV_MISSION_ACCEPTED (67 items)" in signed.stdout, signed
        out = mavproxy.session(gcs_port(instance), [(1.0, "arm throttle"), (3.0, f"signing key {PASSPHRASE}"),
                                            (1.0, "arm throttle"), (3.0, "disarm"), (3.0, "")], tmp_path)
    finally:
        launch.send_signal(signal.SIGINT)
        launch.communicate(timeout=30)
    acks = [ln.split("COMPONENT_ARM_DISARM: ")[1].strip() for ln in out.splitlines() if "COMPONENT_ARM_DISARM: " in ln]
    assert acks == ["DENIED", "ACCEPTED", "ACCEPTED"], out
    assert "it is not signed" in out and "Setup signing key" in out, out
