"""GIVEN a real sitl + fc pair WHEN a second ground station (raw pymavlink, another system
id, its own socket) tries to command it — with ``--signing-key`` unsigned, wrongly signed or
signed with the key; without a key, in the middle of another ground station's flight —
THEN each write is refused with the protocol's own answer (COMMAND_ACK DENIED, PARAM_VALUE
with the value held, MISSION_ACK DENIED) and a STATUSTEXT saying why, telemetry still
reaches it, the key's holder commands, and the flight flies the bits of a clean one."""
from __future__ import annotations

import hashlib
import subprocess
import sys
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fc.authority import TEXT_EVERY_S
from fc.param_store import ParamStore
from harness.closed_loop import fly_mission
from quadlib import flightlog
from quadlib import mission as M
from quadlib.vehicle import load_vehicle
from tests.pairs import claimed, flying_beside, hop_items, pair
from tests.rawgcs import FORCE, PX4_AUTO, SUB_LOITER, Item, RawGCS

PASSPHRASE = "quadtune-test-passphrase"
KEY = hashlib.sha256(PASSPHRASE.encode("ascii")).digest()   # MAVProxy's `signing key` derivation, by hand
ARM, LAND, SET_MODE, RESET = (mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_DO_SET_MODE,
                              mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)
DENIED = mav.MAV_RESULT_DENIED
HOP = [Item(it.command, it.frame, x=it.x, y=it.y, z=it.z) for it in hop_items()]


def clean_hop():
    v = load_vehicle()
    return np.array(fly_mission(v, v, ParamStore("smc"), hop_items(), M.Home()).rows)


def flown(link, rep):
    return flightlog.read(rep.log_path)[0]


def retried(g: RawGCS, cmd: int, *params: float, tries: int = 3):
    """A command sent again when no COMMAND_ACK came, as ground stations do (UDP)."""
    for _ in range(tries):
        result = g.command_long(cmd, *params)
        if result is not None:
            return result
    return None


def attempt_every_write(g: RawGCS) -> dict:
    """What the FC answers each write of ``g``."""
    g.send("param_request_read", *g.target, b"SMC_K1", -1)
    held = g.expect("PARAM_VALUE", lambda m: m.param_id == "SMC_K1", 3.0, "SMC_K1").param_value
    out = {
        "disarm (forced)": g.command_long(ARM, 0, FORCE),
        "arm": g.command_long(ARM, 1),
        "land": g.command_long(LAND),
        "mode AUTO.LOITER": g.command_long(SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_AUTO, SUB_LOITER),
        "vehicle reset": g.command_long(RESET, 1),
        "PARAM_SET echo unchanged": g.set_param("SMC_K1", held * 2 + 1) == held,
        "mission upload": g.upload(HOP)[0],
    }
    g.send("mission_clear_all", *g.target, mav.MAV_MISSION_TYPE_MISSION)
    out["mission clear"] = g.expect("MISSION_ACK", g._for_me, 3.0, "after MISSION_CLEAR_ALL").type
    return out


REFUSED = {"disarm (forced)": DENIED, "arm": DENIED, "land": DENIED, "mode AUTO.LOITER": DENIED,
           "vehicle reset": DENIED, "PARAM_SET echo unchanged": True, "mission upload": mav.MAV_MISSION_DENIED,
           "mission clear": mav.MAV_MISSION_DENIED}


# -- with --signing-key ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def signed(tmp_path_factory):
    d = tmp_path_factory.mktemp("signed")
    keyfile = d / "signing.key"
    keyfile.write_text(PASSPHRASE + "\n")
    with claimed() as instance, pair(instance, d, fc_args=("--signing-key", str(keyfile)),
                                     signing_key=KEY) as (link, sim, fc):
        yield link, fc, instance


def test_the_signed_ground_station_flies_the_bits_of_a_clean_flight(signed):
    link, _, _ = signed
    link.reset_vehicle()
    assert link.upload(hop_items()) == M.ACCEPTED
    assert np.array_equal(flown(link, link.fly_mission(timeout_s=60)), clean_hop())


@pytest.mark.parametrize("key, why", [(None, "it is not signed"),
                                      (hashlib.sha256(b"a guess").digest(), "its signature is wrong")],
                         ids=["unsigned", "wrong-key"])
def test_without_the_key_every_write_is_refused_and_telemetry_still_flows(signed, key, why):
    link, fc, instance = signed
    # the FC tells refusals in one STATUSTEXT a second in all: the case before this one (same FC)
    # may have been told less than a second ago (on a fast machine it was, and this one saw none)
    time.sleep(TEXT_EVERY_S + 0.1)
    g = RawGCS(instance, system_id=200, signing_key=key, second=True)
    try:
        assert g.expect("ATTITUDE", None, 3.0, "telemetry").get_type() == "ATTITUDE"
        assert attempt_every_write(g) == REFUSED
        assert any(why in t and "refused" in t for t in g.texts), g.texts
        assert len(g.download()) == 3            # reads pass: the mission the signed station uploaded
    finally:
        g.close()
    assert fc.poll() is None and link.wait(lambda m: m.get_type() == "HEARTBEAT", 2) is not None


def test_a_message_claiming_to_come_from_the_fc_itself_is_not_served(signed):
    """Else a peer could ask, as system 1, for the mission (a read) and send the FC's own
    signed MISSION_COUNT to system 1 back to it: a signed write it never made."""
    _, _, instance = signed
    me, other = RawGCS(instance, system_id=1, second=True), RawGCS(instance, system_id=202, second=True)
    try:
        for g in (me, other):
            g.send("mission_request_list", *g.target, mav.MAV_MISSION_TYPE_MISSION)
        assert other.expect("MISSION_COUNT", other._for_me, 3.0, "the FC's answer").count == 3
        assert me.wait("MISSION_COUNT", lambda m: m.target_system == 1, 1.5) is None
    finally:
        me.close()
        other.close()


def test_pymavlinks_own_signing_with_the_key_commands(signed):
    _, _, instance = signed
    g = RawGCS(instance, system_id=201, signing_key=KEY, second=True)
    try:
        g.wait_ready()
        assert g.command_long(ARM, 1) == mav.MAV_RESULT_ACCEPTED
        assert g.command_long(ARM, 0) == mav.MAV_RESULT_ACCEPTED
        assert g.fresh_heartbeat().get_signed()   # and what the FC sends is signed with the key
    finally:
        g.close()


@pytest.mark.parametrize("content, says", [(None, "cannot read file"), ("short\n", "8 to 64 characters"),
                                           ("two words\n", "without spaces"), ("a-b-c-d-e-f\nsecond-line\n", "one line"),
                                           (b"\xff\xfe\x00binary", "not a text file")])
def test_a_bad_key_file_is_refused_in_one_line(tmp_path, content, says):
    path = tmp_path / "key"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    r = subprocess.run([sys.executable, "-m", "fc", "--signing-key", str(path), "--log-dir", str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and str(path) in r.stderr and says in r.stderr, r.stderr


# -- without a key: the ground station that armed is in control ----------------------------
def test_in_flight_another_ground_station_cannot_disarm_land_or_rewrite(tmp_path, instance):
    with flying_beside(instance, tmp_path) as (g, fc, result):
        answers = attempt_every_write(g)
        still_flying = g.armed()
        result["wait_end"]()
        # disarmed again, the other ground station may write
        g.expect("HEARTBEAT", lambda m: m.get_srcComponent() == 1
                 and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, 5.0, "disarmed after the flight")
        after = [retried(g, ARM, 1), retried(g, ARM, 0)]
        texts = list(g.texts)
    assert answers == REFUSED and still_flying
    assert any("255/190" in t and "is in control of this flight" in t for t in texts), texts
    assert np.array_equal(result["log"], clean_hop())
    assert after == [mav.MAV_RESULT_ACCEPTED] * 2
