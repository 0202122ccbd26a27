"""GIVEN a small real campaign (``gcs tune``, one worker) WHEN its flight controller hangs —
stopped with SIGSTOP, alive but silent, the case a dead-process check cannot see — THEN the
campaign notices, replaces the hung pair, flies the trial again and ends with the
reference campaign's result and trial log bit for bit.

The FC is stopped between flights, where the worker's next parameter echo times out in
seconds (a hang in flight waits out the 120 s trial timeout): the test freezes the
``gcs tune`` process for a moment, asks the FC itself over MAVLink whether it is armed,
and stops it only when it is not, before letting the campaign go on."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from quadlib.simlink import fc_port
from tests.gcs.campaigns import alive, children, result, trials, tune, wait_for_trials


def instance_of(pid: int) -> int:
    args = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    return int(args[args.index(b"--instance") + 1])


def armed(instance: int) -> bool:
    """The FC's own answer (a HEARTBEAT on request), from a ground station of our own."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{fc_port(instance)}", source_system=254,
                                      source_component=190, dialect="common")
    try:
        for _ in range(20):
            conn.mav.command_long_send(0, 0, mav.MAV_CMD_REQUEST_MESSAGE, 0, mav.MAVLINK_MSG_ID_HEARTBEAT,
                                       0, 0, 0, 0, 0, 0)
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
                if hb is not None and hb.get_srcComponent() == mav.MAV_COMP_ID_AUTOPILOT1:
                    return bool(hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
    finally:
        conn.close()
    raise AssertionError("the flight controller never answered")


def stop_between_flights(campaign_pid: int, fc_pid: int) -> None:
    """SIGSTOP the FC while the campaign is frozen and the FC is not armed (not flying)."""
    instance = instance_of(fc_pid)
    os.kill(campaign_pid, signal.SIGSTOP)
    try:
        for _ in range(200):
            if not armed(instance):
                os.kill(fc_pid, signal.SIGSTOP)
                return
            # armed: in flight (it ends on its own) or waiting for a start the campaign has yet to send
            os.kill(campaign_pid, signal.SIGCONT)
            time.sleep(0.02)
            os.kill(campaign_pid, signal.SIGSTOP)
        raise AssertionError("the flight controller stayed armed")
    finally:
        os.kill(campaign_pid, signal.SIGCONT)


def test_a_hung_flight_controller_is_replaced_and_its_trial_reflown_with_the_same_result(mission, reference,
                                                                                         tmp_path):
    out = tmp_path / "hung"
    proc = tune(mission, out, "--workers", "1", wait=False, own_pairs=True)
    hung = None
    try:
        wait_for_trials(out, 2)
        fcs = children(proc.pid, "fc")
        assert fcs and proc.poll() is None, "the campaign ended before its third trial"
        hung = fcs[0]
        stop_between_flights(proc.pid, hung)
        stdout, stderr = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if hung is not None and alive(hung):
            os.kill(hung, signal.SIGKILL)
    assert proc.returncode == 0, stderr
    assert not alive(hung), "the hung flight controller was left behind"
    assert result(out) == result(reference) and trials(out) == trials(reference)
    assert "(9 missions flown now)" in stdout
