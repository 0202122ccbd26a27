"""GIVEN the FC's mission service on its own (no sockets: a fake clock, messages made and
parsed by pymavlink as a ground station's would be) THEN a missing item is re-requested
every 0.5 s, five times, then the upload is cancelled with MISSION_ACK
OPERATION_CANCELLED and the old mission is kept — the README's numbers, to the tick."""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from fc.mission_server import MissionServer
from quadlib import mission as M
from tests.missions import hop_items

GCS = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
FC = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def wire(msg):
    """A ground station's message as the FC receives it: packed by one MAVLink, parsed by another."""
    return mavlink.MAVLink(None).decode(bytearray(msg.pack(GCS)))


def item(seq, it):
    return wire(GCS.mission_item_int_encode(1, 1, seq, it.frame, it.command, int(seq == 0), 1, it.param1, it.param2,
                                            it.param3, it.param4, *it.wire_int(), it.z, 0))


def server_with(items):
    sent = []
    s = MissionServer(FC, sent.append, M.Home())
    s.handle(wire(GCS.mission_count_encode(1, 1, len(items), 0)), 0.0)
    for seq, it in enumerate(items):
        s.handle(item(seq, it), 0.0)
    assert s.items == items and sent[-1].get_type() == "MISSION_ACK" and sent[-1].type == M.ACCEPTED
    return s, sent


def test_a_missing_item_is_asked_for_five_more_times_half_a_second_apart_then_the_upload_is_cancelled():
    old = hop_items()
    s, sent = server_with(old)
    sent.clear()
    new = hop_items()[:2]
    s.handle(wire(GCS.mission_count_encode(1, 1, 3, 0)), 10.0)
    s.handle(item(0, new[0]), 10.0)
    s.handle(item(1, new[1]), 10.0)                  # item 2 never comes
    assert [(m.get_type(), m.seq) for m in sent] == [("MISSION_REQUEST_INT", 0), ("MISSION_REQUEST_INT", 1),
                                                     ("MISSION_REQUEST_INT", 2)]
    sent.clear()
    t = 10.0
    times = []
    while t < 20.0:
        t = round(t + 0.01, 2)
        before = len(sent)
        s.poll(t)
        if len(sent) > before:
            times.append(t)
    requests = [m for m in sent if m.get_type() == "MISSION_REQUEST_INT"]
    acks = [m for m in sent if m.get_type() == "MISSION_ACK"]
    assert [m.seq for m in requests] == [2] * 5
    assert times == [10.5, 11.0, 11.5, 12.0, 12.5, 13.0]     # five re-requests, then the cancel
    assert len(acks) == 1 and acks[0].type == M.OPERATION_CANCELLED and (acks[0].target_system, acks[0].target_component) == (255, 190)
    assert s.items == old and s.upload is None


def test_an_item_that_arrives_resets_the_retries():
    s, sent = server_with(hop_items())
    new = hop_items()
    s.handle(wire(GCS.mission_count_encode(1, 1, 3, 0)), 0.0)
    for k in range(4):                                # four silences of 0.5 s on item 0
        s.poll(0.5 * (k + 1))
    s.handle(item(0, new[0]), 2.2)
    for k in range(4):                                # and four more on item 1: still no cancel
        s.poll(2.2 + 0.5 * (k + 1))
    assert s.upload is not None and s.upload.retries == 4
    s.handle(item(1, new[1]), 4.5)
    s.handle(item(2, new[2]), 4.6)
    assert s.items == new and sent[-1].type == M.ACCEPTED


def test_an_item_of_another_mission_type_inside_an_upload_is_refused_and_the_old_mission_kept():
    old = hop_items()
    s, sent = server_with(old)
    new = hop_items()
    s.handle(wire(GCS.mission_count_encode(1, 1, 3, 0)), 0.0)
    s.handle(item(0, new[0]), 0.0)
    it = new[1]
    fence = wire(GCS.mission_item_int_encode(1, 1, 1, it.frame, it.command, 0, 1, it.param1, it.param2, it.param3,
                                             it.param4, *it.wire_int(), it.z, 1))   # mission_type 1: fence
    sent.clear()
    s.handle(fence, 0.0)
    assert [(m.get_type(), m.type) for m in sent] == [("MISSION_ACK", M.INVALID)]
    assert s.items == old and s.upload is None


def test_only_the_uploading_ground_station_can_cancel_its_upload():
    s, sent = server_with(hop_items())
    new = hop_items()
    s.handle(wire(GCS.mission_count_encode(1, 1, 3, 0)), 0.0)
    other = mavlink.MAVLink(None, srcSystem=200, srcComponent=190)
    cancel = mavlink.MAVLink(None).decode(bytearray(other.mission_ack_encode(1, 1, M.OPERATION_CANCELLED, 0).pack(other)))
    s.handle(cancel, 0.1)                            # a stranger's cancel: the upload goes on
    for seq, it in enumerate(new):
        s.handle(item(seq, it), 0.2)
    assert s.upload is None and sent[-1].type == M.ACCEPTED
    s.handle(wire(GCS.mission_count_encode(1, 1, 3, 0)), 1.0)
    s.handle(wire(GCS.mission_ack_encode(1, 1, M.OPERATION_CANCELLED, 0)), 1.1)   # its own: cancelled
    assert s.upload is None
