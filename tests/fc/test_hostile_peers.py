"""GIVEN a real sitl + fc pair WHEN hostile or careless peers on this machine talk to it —
thousands of malformed datagrams (tests/fuzzing.py, seeded), NaN in every command, a second
flight controller on the same instance, a crowd of senders — THEN the FC never dies, answers
each bad command with its refusal, listens on loopback only, refuses to start twice on one
instance, sends telemetry to a bounded set of peers, and flies afterwards (and, for the
datagrams that do not command, during the fuzzing) the same bits as a clean flight."""
from __future__ import annotations

import hashlib
import math
import socket
import subprocess
import sys
import time
from collections import Counter

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fc.autopilot import MAX_PEERS
from fc.param_store import ParamStore
from harness.closed_loop import fly_mission
from quadlib import flightlog
from quadlib import mission as M
from quadlib.simlink import fc_port, sim_port
from quadlib.vehicle import load_vehicle
from tests.fuzzing import KINDS, datagrams
from tests.pairs import claimed, figure8_items, flying_beside, hop_items, pair

IDLE_DATAGRAMS, FLIGHT_DATAGRAMS, SIM_DATAGRAMS = 7000, 3000, 10000   # 10,000 at each port


@pytest.fixture(scope="module")
def fcpair(tmp_path_factory):
    with claimed() as instance, pair(instance, tmp_path_factory.mktemp("logs")) as (link, sim, fc):
        yield link, fc, instance


def clean_hop(items=None):
    v = load_vehicle()
    return np.array(fly_mission(v, v, ParamStore("smc"), items or hop_items(), M.Home()).rows)


def fly(link):
    link.reset_vehicle()
    assert link.upload(hop_items()) == M.ACCEPTED
    rep = link.fly_mission(timeout_s=60)
    return flightlog.read(rep.log_path)[0]


def test_the_ground_station_port_listens_on_loopback_only(fcpair):
    _, _, instance = fcpair
    port = f"{fc_port(instance):04X}"
    rows = [ln.split() for ln in open("/proc/net/udp").read().splitlines()[1:]]
    local = [r[1] for r in rows if r[1].endswith(":" + port)]
    assert local == ["0100007F:" + port]          # 127.0.0.1, not 0.0.0.0


def test_a_second_flight_controller_on_a_busy_instance_is_refused_in_one_line(fcpair, tmp_path):
    _, _, instance = fcpair
    r = subprocess.run([sys.executable, "-m", "fc", "--instance", str(instance), "--log-dir", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "another flight controller" in r.stderr, r.stderr


@pytest.mark.parametrize("cmd, field", [(mav.MAV_CMD_DO_SET_MODE, 0), (mav.MAV_CMD_DO_SET_STANDARD_MODE, 0),
                                        (mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0), (mav.MAV_CMD_REQUEST_MESSAGE, 0),
                                        (mav.MAV_CMD_DO_SET_MISSION_CURRENT, 0),
                                        (mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0)])
@pytest.mark.parametrize("bad", [math.nan, math.inf], ids=["nan", "inf"])
def test_a_non_finite_command_field_is_refused_and_the_fc_lives(fcpair, cmd, field, bad):
    link, fc, _ = fcpair
    params = [1.0] * 7
    params[field] = bad
    result = link.command(cmd, *params)
    assert result in (mav.MAV_RESULT_DENIED, mav.MAV_RESULT_UNSUPPORTED) and fc.poll() is None


def test_heartbeat_off_is_refused_and_it_keeps_beating(fcpair):
    link, _, _ = fcpair
    assert link.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_HEARTBEAT, -1) == mav.MAV_RESULT_DENIED
    t0 = time.monotonic()
    assert link.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 2.5) is not None
    assert time.monotonic() - t0 < 2.5


def test_telemetry_goes_to_the_most_recent_peers_only(fcpair):
    _, _, instance = fcpair
    socks = []
    for _ in range(MAX_PEERS + 4):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.settimeout(0.05)
        s.sendto(bytes(mav.MAVLink(None, srcSystem=200).heartbeat_encode(6, 8, 0, 0, 0).pack(mav.MAVLink(None, srcSystem=200))),
                 ("127.0.0.1", fc_port(instance)))
        socks.append(s)
        time.sleep(0.01)
    def drain(seconds):
        got = [0] * len(socks)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            for i, s in enumerate(socks):
                try:
                    while True:
                        s.recvfrom(65536)
                        got[i] += 1
                except (socket.timeout, BlockingIOError):
                    pass
        return got
    drain(0.3)              # what reached the first ones while they were still among the last heard
    heard = drain(1.5)
    for s in socks:
        s.close()
    assert all(h > 0 for h in heard[4:]), heard        # the MAX_PEERS heard last get telemetry
    assert all(h == 0 for h in heard[:4]), heard       # the first ones were dropped from the list


def send_all(port, items, stop=None):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    kinds = Counter()
    for kind, data in items:
        if stop is not None and stop.is_set():
            break
        s.sendto(data[:65000], ("127.0.0.1", port))
        kinds[kind] += 1
    s.close()
    return kinds


def test_thousands_of_malformed_datagrams_while_idle_change_no_bit(fcpair):
    link, fc, instance = fcpair
    before = link.params()
    kinds = send_all(fc_port(instance), datagrams(2026, IDLE_DATAGRAMS, commanding=False))
    kinds += send_all(sim_port(instance), datagrams(2027, SIM_DATAGRAMS))
    assert set(kinds) == set(KINDS) and sum(kinds.values()) == IDLE_DATAGRAMS + SIM_DATAGRAMS
    time.sleep(0.3)
    assert fc.poll() is None and link.params() == before     # nothing it obeyed changed a parameter
    assert np.array_equal(fly(link), clean_hop())


PASSPHRASE = "fuzzing-test-passphrase"


@pytest.mark.parametrize("signed", [False, True], ids=["open", "signed"])
def test_idle_commanding_datagrams_never_kill_the_fc_and_with_a_key_change_nothing(tmp_path, instance, signed):
    """Disarmed and without a key the FC obeys any ground station (README), so what these
    datagrams command may change the vehicle: then only the process's life is judged. With
    ``--signing-key`` none of it is obeyed: parameters, mission and the next flight's bits
    stay."""
    key_args, key = (), None
    if signed:
        (tmp_path / "key").write_text(PASSPHRASE)
        key_args, key = ("--signing-key", str(tmp_path / "key")), hashlib.sha256(PASSPHRASE.encode()).digest()
    with pair(instance, tmp_path, fc_args=key_args, signing_key=key) as (link, sim, fc):
        link.reset_vehicle()
        assert link.upload(hop_items()) == M.ACCEPTED
        before = link.params()
        kinds = send_all(fc_port(instance), datagrams(2028, IDLE_DATAGRAMS))
        assert set(kinds) == set(KINDS)
        time.sleep(0.3)
        assert fc.poll() is None and link.wait(lambda m: m.get_type() == "HEARTBEAT", 2.5) is not None
        if signed:
            assert link.params() == before and len(link.download()) == len(hop_items())
            link.reset_vehicle()
            assert np.array_equal(flightlog.read(link.fly_mission(timeout_s=60).log_path)[0], clean_hop())


def fuzz_a_flight(tmp_path, instance, n_datagrams: int, seed: int, items=None):
    """A hop (or ``items``) flown at real time by gcs.link while, from the moment it armed,
    another socket fires ``n_datagrams`` fuzz datagrams (commanding ones included) at the
    FC's port: (kinds sent, flight log)."""
    with flying_beside(instance, tmp_path, items) as (watcher, fc, result):
        kinds = send_all(fc_port(instance), datagrams(seed, n_datagrams))
        assert watcher.armed() and fc.poll() is None   # all of it landed during the flight
    return kinds, result["log"]


def test_thousands_of_datagrams_commanding_ones_too_during_a_flight_change_no_bit(tmp_path, instance):
    kinds, log = fuzz_a_flight(tmp_path, instance, FLIGHT_DATAGRAMS, 7)
    assert set(kinds) == set(KINDS) and sum(kinds.values()) == FLIGHT_DATAGRAMS
    assert np.array_equal(log, clean_hop())


@pytest.mark.long
def test_long_fuzz_ten_times_as_many_idle_and_in_flight(tmp_path, instance):
    """``python -m pytest -m long``: 100,000 datagrams at each port idle (70,000 of them
    not commanding at the FC, then 30,000 that may command), 30,000 at the FC in flight."""
    with pair(instance, tmp_path / "idle") as (link, sim, fc):
        before = link.params()
        kinds = send_all(fc_port(instance), datagrams(12026, 10 * IDLE_DATAGRAMS, commanding=False))
        kinds += send_all(sim_port(instance), datagrams(12027, 10 * SIM_DATAGRAMS))
        time.sleep(0.5)
        assert fc.poll() is None and link.params() == before
        assert np.array_equal(fly(link), clean_hop())
        kinds += send_all(fc_port(instance), datagrams(12028, 10 * FLIGHT_DATAGRAMS))
        time.sleep(0.5)
        assert fc.poll() is None and sum(kinds.values()) == 10 * (IDLE_DATAGRAMS + SIM_DATAGRAMS + FLIGHT_DATAGRAMS)
    kinds, log = fuzz_a_flight(tmp_path / "flight", instance, 10 * FLIGHT_DATAGRAMS, 17, figure8_items())
    assert np.array_equal(log, clean_hop(figure8_items()))
