"""GIVEN the FC's gate for ground-station writes (fc.authority), fed messages packed and
parsed by pymavlink's own codecs — signed with the right key, a wrong one, replayed, or not
at all — WHEN writes and reads arrive from two ground stations, armed and disarmed, THEN
only what the README promises passes, and each refusal is the protocol's own answer."""
from __future__ import annotations

import hashlib
from types import SimpleNamespace

import pytest
from pymavlink.dialects.v20 import common as mav

from fc.authority import CONTROL_SILENCE_S, Authority, is_write
from quadlib import signing

KEY = signing.key_from_passphrase("correct-horse-battery")
A, B = ("127.0.0.1", 40001), ("127.0.0.1", 40002)


class Recorder:
    def __init__(self):
        self.acks, self.echoes, self.mission_acks, self.texts = [], [], [], []

    def kwargs(self):
        return dict(ack=lambda cmd, result, src: self.acks.append((cmd, result, src.get_srcSystem())),
                    param_echo=self.echoes.append,
                    mission_ack=lambda peer, result, mtype: self.mission_acks.append((peer, result, mtype)),
                    text=lambda message, severity=0: self.texts.append(message))


def gate(key=None, armed=False):
    rec = Recorder()
    vehicle = SimpleNamespace(armed=armed)
    fc_codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    return Authority(fc_codec, vehicle, key=key, **rec.kwargs()), vehicle, rec, fc_codec


def sender(system=255, key=None, link_id=0):
    tx = mav.MAVLink(None, srcSystem=system, srcComponent=190)
    if key is not None:
        signing.enable(tx, key, link_id=link_id)
    return tx


def arrive(fc_codec, tx, msg):
    """``msg`` packed by ``tx`` and parsed by the FC's codec, as a datagram would be."""
    data = bytes(msg.pack(tx))
    fc_codec.buf, fc_codec.buf_index = bytearray(), 0
    out = fc_codec.parse_buffer(data)
    assert out and len(out) == 1 and out[0].get_type() == msg.get_type(), out
    return out[0]


def arm_cmd(tx, p1=1.0, p2=0.0):
    return tx.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, p1, p2, 0, 0, 0, 0, 0)


def test_reads_and_writes_are_told_apart_as_the_readme_lists_them():
    tx = sender()
    assert is_write(tx.param_set_encode(1, 1, b"SMC_K1", 1.0, 9))
    assert is_write(tx.mission_count_encode(1, 1, 3, 0)) and is_write(tx.mission_clear_all_encode(1, 1, 0))
    assert is_write(tx.set_mode_encode(1, 1, 0)) and is_write(arm_cmd(tx))
    assert not is_write(tx.command_long_encode(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 0, 0, 0, 0, 0, 0, 0))
    assert not is_write(tx.param_request_list_encode(1, 1)) and not is_write(tx.mission_request_list_encode(1, 1, 0))
    assert not is_write(tx.heartbeat_encode(6, 8, 0, 0, 0))
    assert is_write(tx.set_position_target_local_ned_encode(0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert is_write(tx.command_int_encode(1, 1, 0, mav.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert is_write(tx.mission_item_int_encode(1, 1, 0, 3, 16, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0))
    assert is_write(tx.mission_item_encode(1, 1, 0, 3, 16, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0))
    assert is_write(tx.mission_set_current_encode(1, 1, 0))
    assert is_write(tx.command_long_encode(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 30, 1e5, 0, 0, 0, 0, 0))
    assert not is_write(tx.file_transfer_protocol_encode(0, 1, 1, [0] * 251))


# -- without a key: the ground station that armed is in control --------------------------
def test_disarmed_every_ground_station_may_write():
    auth, _, rec, fc = gate()
    for addr, system in ((A, 255), (B, 200)):
        m = arrive(fc, sender(system), sender(system).param_set_encode(1, 1, b"SMC_K1", 2.0, 9))
        assert auth.admit(m, addr, 0.0)
    assert rec.texts == [] and auth.refused == 0


def test_the_one_that_armed_is_in_control_and_the_others_are_refused_their_way():
    auth, vehicle, rec, fc = gate()
    a, b = sender(255), sender(200)
    m = arrive(fc, a, arm_cmd(a))
    assert auth.admit(m, A, 10.0)
    vehicle.armed = True                        # the command table armed it
    auth.after(m, A, 10.0, was_armed=False)
    forced_disarm = arrive(fc, b, arm_cmd(b, 0.0, 21196.0))
    land = arrive(fc, b, b.command_long_encode(1, 1, mav.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0))
    assert not auth.admit(forced_disarm, B, 11.0) and not auth.admit(land, B, 11.2)
    assert rec.acks == [(mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_DENIED, 200),
                        (mav.MAV_CMD_NAV_LAND, mav.MAV_RESULT_DENIED, 200)]
    assert not auth.admit(arrive(fc, b, b.param_set_encode(1, 1, b"SMC_K1", 9.0, 9)), B, 11.3)
    assert rec.echoes == ["SMC_K1"]             # PARAM_VALUE with the value held
    assert not auth.admit(arrive(fc, b, b.mission_clear_all_encode(1, 1, 0)), B, 11.4)
    assert rec.mission_acks == [((200, 190), mav.MAV_MISSION_DENIED, 0)]
    assert not auth.admit(arrive(fc, b, b.set_mode_encode(1, 1, 0)), B, 11.5)
    # one STATUSTEXT per ground station and second, though every write got its refusal
    assert len(rec.texts) == 1 and "255/190 at 127.0.0.1:40001 is in control" in rec.texts[0]
    assert auth.refused == 5
    # reads still pass, and the one in control still commands
    assert auth.admit(arrive(fc, b, b.param_request_list_encode(1, 1)), B, 11.6)
    assert auth.admit(arrive(fc, a, a.command_long_encode(1, 1, mav.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)),
                      A, 11.7)


def test_a_silent_ground_station_in_control_can_be_taken_over_and_disarming_frees_everyone():
    auth, vehicle, rec, fc = gate()
    a, b = sender(255), sender(200)
    m = arrive(fc, a, arm_cmd(a))
    auth.admit(m, A, 0.0)
    vehicle.armed = True
    auth.after(m, A, 0.0, was_armed=False)
    hb = arrive(fc, a, a.heartbeat_encode(6, 8, 0, 0, 0))
    assert auth.admit(hb, A, 3.0)                # heard: the silence counts from here
    land = arrive(fc, b, b.command_long_encode(1, 1, mav.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0))
    assert not auth.admit(land, B, 3.0 + CONTROL_SILENCE_S)
    assert auth.admit(land, B, 3.0 + CONTROL_SILENCE_S + 0.01)
    assert "200/190 at 127.0.0.1:40002 takes control" in rec.texts[-1]
    assert not auth.admit(arrive(fc, a, arm_cmd(a, 0.0)), A, 9.0)   # now A is the other one
    vehicle.armed = False
    assert auth.admit(arrive(fc, a, arm_cmd(a, 1.0)), A, 9.5)


# -- with a key ----------------------------------------------------------------------------
def test_with_a_key_only_writes_signed_with_it_pass():
    auth, _, rec, fc = gate(KEY)
    good, unsigned, wrong = sender(255, KEY), sender(200), sender(201, hashlib.sha256(b"guess").digest())
    assert auth.admit(arrive(fc, good, good.param_set_encode(1, 1, b"SMC_K1", 2.0, 9)), A, 0.0)
    assert not auth.admit(arrive(fc, unsigned, arm_cmd(unsigned)), B, 0.0)
    assert not auth.admit(arrive(fc, wrong, arm_cmd(wrong)), B, 2.0)
    assert [r for _, r, _ in rec.acks] == [mav.MAV_RESULT_DENIED] * 2
    assert "it is not signed" in rec.texts[0] and "signature is wrong" in rec.texts[1]
    # reads pass unsigned: telemetry, parameters and missions still reach every ground station
    assert auth.admit(arrive(fc, unsigned, unsigned.param_request_list_encode(1, 1)), B, 3.0)
    assert auth.admit(arrive(fc, unsigned, unsigned.mission_request_list_encode(1, 1, 0)), B, 3.0)


def test_a_replayed_signed_write_is_refused():
    auth, _, rec, fc = gate(KEY)
    good = sender(255, KEY)
    data = bytes(arm_cmd(good).pack(good))
    first = fc.parse_buffer(data)[0]
    assert auth.admit(first, A, 0.0)
    fc.buf, fc.buf_index = bytearray(), 0
    again = fc.parse_buffer(data)[0]            # the same bytes, caught on the wire and sent again
    assert not again.get_signed() and not auth.admit(again, B, 0.5)
    assert "replayed" in rec.texts[-1]


def test_the_fc_signs_what_it_sends_once_it_has_a_key():
    auth, _, _, fc = gate(KEY)
    out = bytes(fc.heartbeat_encode(2, 12, 0, 0, 0).pack(fc))
    plain = bytes(mav.MAVLink(None, srcSystem=1, srcComponent=1).heartbeat_encode(2, 12, 0, 0, 0).pack(
        mav.MAVLink(None, srcSystem=1, srcComponent=1)))
    assert len(out) == len(plain) + 13 and out[2] & 0x01        # the signature block and its flag
    for key, ok in ((KEY, True), (hashlib.sha256(b"other").digest(), False)):
        rx = mav.MAVLink(None)
        signing.enable(rx, key)
        assert rx.parse_buffer(out)[0].get_signed() is ok


# -- SETUP_SIGNING --------------------------------------------------------------------------
def setup(tx, key: bytes, ts: int):
    return tx.setup_signing_encode(1, 1, list(key), ts)


def test_setup_signing_sets_a_key_while_disarmed_then_only_its_signed_writes_pass():
    auth, vehicle, rec, fc = gate()
    a = sender(255)
    assert not auth.admit(arrive(fc, a, setup(a, KEY, signing.timestamp_now())), A, 0.0)   # served here
    assert auth.signed and "signing key set" in rec.texts[-1]
    assert not auth.admit(arrive(fc, a, arm_cmd(a)), A, 1.0)        # the sender too must now sign
    a_signed = sender(255, KEY, link_id=1)
    assert auth.admit(arrive(fc, a_signed, arm_cmd(a_signed)), A, 2.0)


def test_setup_signing_is_refused_while_armed_or_unsigned_and_removed_only_signed():
    auth, vehicle, rec, fc = gate(armed=True)
    a = sender(255)
    assert not auth.admit(arrive(fc, a, setup(a, KEY, 1)), A, 0.0)
    assert not auth.signed and "while armed" in rec.texts[-1]
    auth, vehicle, rec, fc = gate(KEY)
    assert not auth.admit(arrive(fc, a, setup(a, bytes(32), 0)), A, 0.0)     # unsigned removal
    assert auth.signed and "signed with the current one" in rec.texts[-1]
    s = sender(255, KEY)
    auth.admit(arrive(fc, s, setup(s, bytes(32), 0)), A, 5.0)
    assert not auth.signed and "signing removed" in rec.texts[-1]


@pytest.mark.parametrize("hours", [2, 10 ** 6])
def test_a_setup_timestamp_far_ahead_of_the_clock_is_refused(hours):
    auth, _, rec, fc = gate()
    a = sender(255)
    auth.admit(arrive(fc, a, setup(a, KEY, min(signing.timestamp_now() + hours * 3600 * 10 ** 5, 2 ** 64 - 1))),
               A, 0.0)
    assert not auth.signed and "an hour ahead" in rec.texts[-1]


def test_a_setup_timestamp_of_zero_still_starts_the_fcs_clock_at_now():
    auth, _, _, fc = gate()
    a = sender(255)
    before = signing.timestamp_now()
    auth.admit(arrive(fc, a, setup(a, KEY, 0)), A, 0.0)
    assert auth.signed and fc.signing.timestamp >= before


# -- attacks by a peer without the key (review findings) ------------------------------------
def forged(tx_system: int, stamp: int, key=hashlib.sha256(b"not the key").digest(), link_id: int = 0):
    tx = sender(tx_system, key, link_id)
    tx.signing.timestamp = stamp
    return tx


def test_a_forged_frame_on_the_victims_stream_with_a_huge_timestamp_does_not_lock_it_out():
    auth, _, _, fc = gate(KEY)
    bad = forged(255, 2 ** 48 - 2)          # the signed ground station's stream: link 0, 255/190
    assert not auth.admit(arrive(fc, bad, arm_cmd(bad)), B, 0.0)
    good = sender(255, KEY)
    assert auth.admit(arrive(fc, good, arm_cmd(good)), A, 0.1)
    assert auth.heard_from_trusted([arrive(fc, good, good.heartbeat_encode(6, 8, 0, 0, 0))], A)


def test_forged_streams_are_not_remembered_and_a_far_future_signature_is_refused():
    auth, _, _, fc = gate(KEY)
    for system in range(1, 250):
        bad = forged(system, signing.timestamp_now())
        auth.admit(arrive(fc, bad, bad.heartbeat_encode(6, 8, 0, 0, 0)), B, 0.0)
    assert fc.signing.stream_timestamps == {}
    ahead = sender(200, KEY)
    ahead.signing.timestamp = signing.timestamp_now() + 2 * 3600 * 10 ** 5   # a key holder with a bad clock
    clock = fc.signing.timestamp
    assert not auth.admit(arrive(fc, ahead, arm_cmd(ahead)), B, 1.0)
    assert fc.signing.timestamp == clock


def test_refusals_from_rotating_ids_are_each_acked_but_told_once_a_second_in_all():
    auth, _, rec, fc = gate(KEY)
    for component in range(256):
        tx = mav.MAVLink(None, srcSystem=200, srcComponent=component)
        assert not auth.admit(arrive(fc, tx, arm_cmd(tx)), B, 5.0 + component * 1e-4)
    assert len(rec.acks) == 256 and len(rec.texts) == 1
    tx = mav.MAVLink(None, srcSystem=200, srcComponent=7)
    auth.admit(arrive(fc, tx, arm_cmd(tx)), B, 6.5)
    assert len(rec.texts) == 2 and "(255 more refused since the last)" in rec.texts[-1]


def test_without_a_key_only_the_one_in_control_counts_as_the_ground_station_heard_in_flight():
    auth, vehicle, _, fc = gate()
    a, viewer = sender(255), sender(200)
    m = arrive(fc, a, arm_cmd(a))
    auth.admit(m, A, 0.0)
    vehicle.armed = True
    auth.after(m, A, 0.0, was_armed=False)
    assert auth.heard_from_trusted([arrive(fc, a, a.heartbeat_encode(6, 8, 0, 0, 0))], A)
    assert not auth.heard_from_trusted([arrive(fc, viewer, viewer.heartbeat_encode(6, 8, 0, 0, 0))], B)
