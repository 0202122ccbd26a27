"""A scripted lockstep peer for the simulator: the test's own stand-in for a flight
controller, written against pymavlink only (no fc/ code)."""
from __future__ import annotations

import os
import random
import socket
import subprocess
import sys
import time

from pymavlink.dialects.v20 import common as mavlink

from quadlib import simlink


def start_sim(instance: int, *extra: str, wait: bool = True) -> subprocess.Popen:
    """Start ``python -m sitl``; with ``wait``, return once it has bound its port."""
    proc = subprocess.Popen([sys.executable, "-m", "sitl", "--instance", str(instance), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    if wait:
        line = proc.stderr.readline()
        assert "udp 127.0.0.1" in line, line + proc.stderr.read()
    return proc


def stop(proc: subprocess.Popen) -> str:
    """Terminate and return stderr."""
    if proc.poll() is None:
        proc.terminate()
    try:
        _, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return err


class Peer:
    """Answers each new state with ``script(k, sample)``; drops its own sends at ``loss``."""

    def __init__(self, instance: int, loss: float = 0.0, seed: int = 1):
        self.addr = ("127.0.0.1", simlink.sim_port(instance))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.mav = simlink.new_mavlink(255, 190)
        self.loss, self.rng = loss, random.Random(seed)
        self.other: list = []

    def send(self, data: bytes, lossy: bool = True) -> None:
        if lossy and self.loss and self.rng.random() < self.loss:
            return
        self.sock.sendto(data, self.addr)

    def recv(self, deadline_s: float = 5.0):
        """Next sample (ODOMETRY + landed state), other messages kept in ``other``."""
        end = time.monotonic() + deadline_s
        while time.monotonic() < end:
            try:
                data, _ = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            msgs, _ = simlink.parse_datagram(self.mav, data)
            odo = [m for m in msgs if m.get_type() == "ODOMETRY"]
            ext = [m for m in msgs if m.get_type() == "EXTENDED_SYS_STATE"]
            self.other += [m for m in msgs if m.get_type() not in ("ODOMETRY", "EXTENDED_SYS_STATE")]
            if odo:
                return simlink.decode_sample(odo[0], ext[0].landed_state if ext else 0)
        raise TimeoutError("no state from the simulator")

    def connect(self, deadline_s: float = 10.0):
        """Heartbeat until the simulator answers with its state (it learns our address)."""
        hb = bytes(self.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, 0).pack(self.mav))
        end = time.monotonic() + deadline_s
        while time.monotonic() < end:
            self.send(hb, lossy=False)
            try:
                return self.recv(deadline_s=0.1)
            except TimeoutError:
                continue
        raise TimeoutError("the simulator never answered a heartbeat")

    def fly(self, script, steps: int, first=None):
        """Lockstep for ``steps`` periods; returns the distinct samples in time order."""
        sample = first if first is not None else self.connect()
        samples = [sample]
        answer = None
        deadline = time.monotonic() + 60
        while len(samples) <= steps:
            if time.monotonic() > deadline:
                raise TimeoutError(f"lockstep stalled after {len(samples)} states")
            if answer is None or sample.time_usec > answer[0]:
                k = len(samples) - 1
                answer = (sample.time_usec, simlink.encode_controls(self.mav, sample.time_usec, script(k, sample)))
            self.send(answer[1])
            while True:
                try:
                    nxt = self.recv(deadline_s=0.2)
                except TimeoutError:
                    break
                if nxt.time_usec > samples[-1].time_usec:
                    samples.append(nxt)
                    sample = nxt
                    break
                if nxt.time_usec == answer[0]:
                    break  # the state again: our answer was lost, send it again
        return samples

    def reset_sim(self, deadline_s: float = 5.0):
        """Reset and return the t = 0 state; the command is repeated every 0.25 s until it
        comes (a simulator still held by the peer that flew it last refuses for a moment)."""
        cmd = bytes(self.mav.command_long_encode(simlink.SIM_SYSTEM_ID, simlink.SIM_COMPONENT_ID,
                                                 mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0,
                                                 1, 0, 0, 0, 0, 0, 0).pack(self.mav))
        end = time.monotonic() + deadline_s
        while time.monotonic() < end:
            self.send(cmd, lossy=False)
            try:
                s = self.recv(deadline_s=0.25)
            except TimeoutError:
                continue
            while s.time_usec != 0:
                try:
                    s = self.recv(deadline_s=0.25)
                except TimeoutError:
                    break
            if s.time_usec == 0:
                return s
        raise TimeoutError("the simulator never sent its t = 0 state after a reset")

    def close(self):
        self.sock.close()
