"""GIVEN the FC's read-only MAVLink FTP server (fc/ftp.py) over its flight-log folder
WHEN a client lists, opens, reads, burst-reads, checksums, or asks for what it must not have
(writes, paths out of the folder, virtual files, bad sizes, huge offsets, unknown sessions
and opcodes) THEN it gets the file's own bytes, or the NAK code the mavlink.io FTP spec
gives for that case, and never an exception.

Sans-I/O here (the server fed FILE_TRANSFER_PROTOCOL messages, its replies decoded by the
header layout of the spec), then on a real pair: raw pymavlink (tests.rawgcs) sends the
hostile requests, and MAVProxy 1.8 with its ftp module loaded gets its parameters in ≤ 3 s
(its ``@PARAM/param.pck`` is refused at once, so it falls back to the parameter protocol),
lists the folder and fetches a real flight log byte for byte."""
from __future__ import annotations

import os
import random
import re
import struct

import pytest
from pymavlink.dialects.v20 import common as mav

from fc import ftp
from fc.ftp import FtpServer
from tests import mavproxy
from tests.fc.fc_parts import wire
from tests.pairs import hop_items, pair

HDR = struct.Struct("<HBBBBBBI")
ACK, NAK = 128, 129
LIST, OPEN, READ, BURST, TERMINATE, RESET, CRC = 3, 4, 5, 15, 1, 2, 14
WRITES = {6: "CreateFile", 7: "WriteFile", 8: "RemoveFile", 9: "CreateDirectory", 10: "RemoveDirectory",
          11: "OpenFileWO", 12: "TruncateFile", 13: "Rename"}
FAIL_ERRNO, BAD_SIZE, BAD_SESSION, NO_SESSIONS, EOF, UNKNOWN, PROTECTED, NOT_FOUND = 2, 3, 4, 5, 6, 7, 9, 10


def request(opcode: int, data: bytes = b"", session: int = 7, offset: int = 0, size: int | None = None,
            seq: int = 41, system: int = 245, component: int = 190):
    """A FILE_TRANSFER_PROTOCOL request as a ground station sends it (the spec's header)."""
    raw = HDR.pack(seq, session, opcode, len(data) if size is None else size, 0, 0, 0, offset) + data
    raw = raw[:251]
    return wire(mav.MAVLink(None).file_transfer_protocol_encode(0, 1, 1, list(raw + bytes(251 - len(raw)))),
                system, component)


class Client:
    """The server and what it answered, each reply decoded: (opcode, req_opcode, seq,
    session, offset, burst_complete, data)."""

    def __init__(self, root):
        self.sent = []
        self.server = FtpServer(mav.MAVLink(None, srcSystem=1, srcComponent=1), self.sent.append, root)
        self.now = 0.0

    def ask(self, *args, **kw) -> list[tuple]:
        before = len(self.sent)
        assert self.server.handle(request(*args, **kw), self.now)
        out = []
        for m in self.sent[before:]:
            assert m.get_type() == "FILE_TRANSFER_PROTOCOL"
            raw = bytes(m.payload)
            seq, session, opcode, size, req_opcode, burst_complete, _, offset = HDR.unpack_from(raw)
            out.append((opcode, req_opcode, seq, session, offset, burst_complete, raw[12:12 + size]))
        return out

    def one(self, *args, **kw) -> tuple:
        replies = self.ask(*args, **kw)
        assert len(replies) == 1, replies
        return replies[0]

    def nak(self, *args, **kw) -> int:
        opcode, *_, data = self.one(*args, **kw)
        assert opcode == NAK, data
        return data[0]


@pytest.fixture
def logs(tmp_path):
    folder = tmp_path / "instance0"
    folder.mkdir()
    rng = random.Random(5)
    (folder / "flight-0001.npy").write_bytes(bytes(rng.randrange(256) for _ in range(10_000)))
    (folder / "flight-0001.json").write_text('{"controller": "smc"}\n')
    (folder / "empty.npy").write_bytes(b"")
    (folder / "sub").mkdir()
    (tmp_path / "secret.txt").write_text("outside the folder\n")
    return folder


def crc32_by_hand(data: bytes) -> int:
    """Bit by bit: the reflected polynomial 0xEDB88320 from a zero seed, no final inversion."""
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc


# -- sans-I/O ------------------------------------------------------------------------------
def test_list_gives_files_with_sizes_and_folders_then_eof(logs):
    c = Client(logs)
    opcode, req_opcode, seq, session, offset, _, data = c.one(LIST, b"/")
    assert (opcode, req_opcode, seq, session, offset) == (ACK, LIST, 42, 7, 0)
    assert data.split(b"\0")[:-1] == [b"Fempty.npy\t0", b"Fflight-0001.json\t22", b"Fflight-0001.npy\t10000",
                                      b"Dsub"]
    assert c.nak(LIST, b"/", offset=4) == EOF
    assert c.one(LIST, b"", offset=3)[6] == b"Dsub\0"        # "" is the folder too; offset counts entries
    assert c.nak(LIST, b"/sub") == EOF                       # an empty folder


def test_list_of_a_folder_not_yet_made_is_empty_not_an_error(tmp_path):
    assert Client(tmp_path / "instance9").nak(LIST, b"/") == EOF


def test_open_read_and_burst_read_give_the_file_byte_for_byte(logs):
    c = Client(logs)
    want = (logs / "flight-0001.npy").read_bytes()
    opcode, *_, data = c.one(OPEN, b"/flight-0001.npy")
    assert opcode == ACK and struct.unpack("<I", data) == (10_000,)
    got, offset = b"", 0
    while True:
        replies = c.ask(BURST, offset=offset, size=239)
        if replies[0][0] == NAK:
            assert replies[0][6][0] == EOF and len(replies) == 1
            break
        assert [r[5] for r in replies] == [0] * (len(replies) - 1) + [1]   # burst_complete on the last
        for r in replies:
            assert r[0] == ACK and r[4] == len(got)
            got += r[6]
        offset = len(got)
    assert got == want
    _, *_, part = c.one(READ, offset=9_990, size=100)
    assert part == want[9_990:]
    assert c.nak(READ, offset=10_000, size=10) == EOF
    assert c.one(TERMINATE)[0] == ACK
    assert c.nak(READ, offset=0, size=10) == BAD_SESSION                 # closed


def test_crc32_is_the_one_px4_and_ardupilot_send(logs):
    c = Client(logs)
    opcode, *_, data = c.one(CRC, b"flight-0001.npy")
    assert opcode == ACK
    assert struct.unpack("<I", data)[0] == crc32_by_hand((logs / "flight-0001.npy").read_bytes())


@pytest.mark.parametrize("opcode", sorted(WRITES))
def test_every_write_is_refused_as_write_protected_and_changes_nothing(logs, opcode):
    before = sorted((p.name, p.stat().st_size) for p in logs.iterdir())
    c = Client(logs)
    assert c.nak(opcode, b"flight-0001.npy\0new.npy", offset=0) == PROTECTED
    assert sorted((p.name, p.stat().st_size) for p in logs.iterdir()) == before


@pytest.mark.parametrize("opcode", [0, 16, 17, 99, 127, 130, 255])
def test_an_unknown_opcode_is_nakked_as_unknown(logs, opcode):
    assert Client(logs).nak(opcode, b"/") == UNKNOWN


def test_acks_and_naks_from_a_peer_are_never_answered(logs):
    c = Client(logs)
    assert c.ask(ACK, b"") == [] and c.ask(NAK, b"\x01") == []


@pytest.mark.parametrize("path", [b"../secret.txt", b"/../secret.txt", b"sub/../../secret.txt", b"/../../../etc/passwd",
                                  b"@PARAM/param.pck?withdefaults=1", b"@SYS/uorb_top", b"nope.npy",
                                  b"\xff\xfe", b"flight-0001.npy\\..\\..\\secret.txt"])
def test_a_path_out_of_the_folder_or_virtual_or_missing_is_not_found(logs, path):
    c = Client(logs)
    assert c.nak(OPEN, path) == NOT_FOUND
    assert c.nak(CRC, path) == NOT_FOUND


def test_a_symlink_out_of_the_folder_is_neither_listed_nor_opened(logs):
    os.symlink(logs.parent / "secret.txt", logs / "link.txt")
    os.symlink(logs.parent, logs / "up")
    c = Client(logs)
    names = c.one(LIST, b"/")[6]
    assert b"link.txt" not in names and b"up" not in names
    assert c.nak(OPEN, b"link.txt") == NOT_FOUND
    assert c.nak(LIST, b"up") == NOT_FOUND
    assert c.nak(OPEN, b"up/secret.txt") == NOT_FOUND


def test_opening_a_folder_fails_with_its_errno(logs):
    opcode, *_, data = Client(logs).one(OPEN, b"sub")
    assert opcode == NAK and data[0] == FAIL_ERRNO and data[1] == 21      # EISDIR


@pytest.mark.parametrize("size", [240, 241, 255])
def test_a_size_past_the_239_data_bytes_is_an_invalid_data_size(logs, size):
    c = Client(logs)
    assert c.nak(OPEN, b"flight-0001.npy", size=size) == BAD_SIZE
    assert c.nak(READ, size=size) == BAD_SIZE


def test_reads_need_an_open_session_of_the_same_ground_station(logs):
    c = Client(logs)
    assert c.nak(READ, size=10, session=3) == BAD_SESSION
    assert c.nak(BURST, size=10, session=3) == BAD_SESSION
    assert c.nak(TERMINATE, session=3) == BAD_SESSION
    assert c.one(OPEN, b"flight-0001.npy", session=3)[0] == ACK
    assert c.nak(READ, size=10, session=3, system=99) == BAD_SESSION       # someone else's session
    assert c.nak(READ, size=0, session=3) == BAD_SIZE
    assert c.nak(READ, size=10, session=3, offset=0xFFFFFFFF) == EOF
    assert c.nak(BURST, size=239, session=3, offset=2**31) == EOF
    assert c.one(OPEN, b"empty.npy", session=4)[0] == ACK
    assert c.nak(BURST, size=239, session=4) == EOF


def test_sessions_are_bounded_and_an_idle_one_gives_its_place(logs):
    c = Client(logs)
    for s in range(ftp.MAX_SESSIONS):
        assert c.one(OPEN, b"flight-0001.npy", session=s)[0] == ACK
    assert c.nak(OPEN, b"flight-0001.npy", session=50) == NO_SESSIONS
    c.now += ftp.SESSION_IDLE_S + 1
    assert c.one(OPEN, b"flight-0001.npy", session=50)[0] == ACK
    assert c.one(RESET)[0] == ACK and c.server.sessions == {}


def test_random_requests_get_a_reply_to_their_own_seq_and_never_raise(logs):
    rng = random.Random(110)
    c = Client(logs)
    for _ in range(3000):
        opcode = rng.choice([LIST, OPEN, READ, BURST, TERMINATE, RESET, CRC, 6, 13, 0, 200, rng.randrange(256)])
        data = rng.choice([b"", b"/", b"flight-0001.npy", b"../" * 50, bytes(rng.randrange(256) for _ in range(60))])
        seq = rng.randrange(65536)
        replies = c.ask(opcode, data, session=rng.randrange(4), offset=rng.choice([0, rng.randrange(2**32)]),
                        size=rng.randrange(256), seq=seq)
        if opcode in (ACK, NAK):
            assert replies == []
            continue
        assert replies and all(r[0] in (ACK, NAK) and r[2] == (seq + 1) % 65536 and r[1] == opcode for r in replies)


# -- a real pair --------------------------------------------------------------------------
def fly_hop(instance, tmp_path):
    """Fly the hop once with the project's own ground station; the FC's log file."""
    from gcs.link import Link
    link = Link(f"udpin:127.0.0.1:{14550 + 10 * instance}", timeout_s=20)
    try:
        link.wait_ready()
        assert link.upload(hop_items()) == mav.MAV_MISSION_ACCEPTED
        report = link.fly_mission(60)
        assert report.outcome_text == "landed at the end of the mission"
    finally:
        link.close()
    return tmp_path / f"instance{instance}" / "flight-0001.npy"


def test_mavproxy_gets_its_parameters_within_3_s_lists_and_fetches_a_flight_log_byte_identical(tmp_path, instance):
    with pair(instance, tmp_path, connect=False):
        log = fly_hop(instance, tmp_path)
        got = tmp_path / "fetched.npy"
        # each step waits for MAVProxy's own line that the one before it finished (its parameters, the
        # listing's "Total size", the download's "Wrote N bytes"), not for a fixed time: a loaded machine
        # once left the download half-written after a fixed 2 s
        lines = mavproxy.timed_session(14550 + 10 * instance,
                                       [(0.2, "ftp set debug 2"), (r"Received \d+ parameters", "ftp list /"),
                                        (r"Total size", f"ftp get flight-0001.npy {got}"),
                                        (r"Wrote \d+ bytes to ", "")],
                                       cwd=tmp_path, modules="signing,cmdlong,arm,mode,param,ftp", wait_s=60)
    text = "\n".join(line for _, line in lines)
    detected = next(t for t, line in lines if "Detected vehicle" in line)
    received = [(t, line) for t, line in lines if re.search(r"Received \d+ parameters", line)]
    assert received, text
    ready_s = received[0][0] - detected
    print(f"MAVProxy with ftp: {received[0][1]!r} {ready_s:.2f} s after it detected the vehicle")
    assert ready_s <= 3.0, text
    assert "(ftp)" not in received[0][1]                 # over the parameter protocol, not FTP
    # MAVProxy's debug 2 prints each request and reply: its OpenFileRO of @PARAM/param.pck got NAK FileNotFound (10)
    # at once, not after its retries time out. Timed from the request, not from the vehicle's detection: when
    # MAVProxy asks is its own scheduling (a clean-clone CI run under load asked 1.006 s after detection)
    refused = [(t, m.group(1)) for t, line in lines
               if (m := re.search(r"< OP seq:\d+ sess:(\d+) opcode:129 req_opcode:4 .* \[10\]", line))]
    assert refused, text
    asked = [t for t, line in lines if re.search(rf"> OP seq:\d+ sess:{refused[0][1]} opcode:4 req_opcode:0 ", line)]
    assert asked and 0 <= refused[0][0] - asked[0] < 1.0, text   # the NAK to that session's own open
    assert re.search(rf"\sflight-0001.npy\t{log.stat().st_size}$", text, re.MULTILINE), text
    assert re.search(rf"\sflight-0001.json\t{log.with_suffix('.json').stat().st_size}$", text, re.MULTILINE), text
    assert got.read_bytes() == log.read_bytes()


def test_raw_hostile_ftp_requests_get_naks_and_the_fc_flies_on(tmp_path, instance):
    from tests.rawgcs import RawGCS
    with pair(instance, tmp_path, connect=False):
        g = RawGCS(instance)
        try:
            def ask(opcode, data=b"", session=9, offset=0, size=None, seq=500):
                raw = HDR.pack(seq, session, opcode, len(data) if size is None else size, 0, 0, 0, offset) + data
                g.send("file_transfer_protocol", 0, *g.target, list(raw + bytes(251 - len(raw))))
                m = g.expect("FILE_TRANSFER_PROTOCOL", lambda m: HDR.unpack_from(bytes(m.payload))[0] == seq + 1, 3,
                             f"reply to opcode {opcode}")
                head = HDR.unpack_from(bytes(m.payload))
                return head[2], bytes(m.payload)[12:12 + head[3]]
            assert ask(OPEN, b"/../../../../etc/passwd") == (NAK, bytes([NOT_FOUND]))
            assert ask(OPEN, b"@PARAM/param.pck?withdefaults=1", seq=600) == (NAK, bytes([NOT_FOUND]))
            assert ask(READ, offset=2**32 - 1, size=200, seq=700) == (NAK, bytes([BAD_SESSION]))
            assert ask(READ, size=251, seq=800) == (NAK, bytes([BAD_SIZE]))
            assert ask(77, seq=900) == (NAK, bytes([UNKNOWN]))
            assert ask(8, b"flight-0001.npy", seq=1000) == (NAK, bytes([PROTECTED]))
            assert ask(LIST, b"/", seq=1100) == (NAK, bytes([EOF]))        # no flight flown yet: empty
            assert g.command_long(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION) == \
                mav.MAV_RESULT_ACCEPTED                                    # and the FC answers as before
        finally:
            g.close()
