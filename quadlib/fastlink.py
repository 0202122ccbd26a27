"""A MAVLink 2 codec for the three messages of the lockstep hot path: ODOMETRY,
EXTENDED_SYS_STATE and HIL_ACTUATOR_CONTROLS.

pymavlink's generic codec spends tens of microseconds per message in Python; here each
message is one precompiled struct plus a CRC-16/MCRF4XX (X.25) computed in C. Field
layouts, ids and CRC extras are read from pymavlink's own dialect classes, and the
frames are byte-for-byte what pymavlink writes (tests compare them), including its
truncation of trailing zero bytes. Anything else on the link goes through pymavlink.
"""
from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as _m

try:
    from fastcrc.crc16 import mcrf4xx as _crc
except ImportError:  # pragma: no cover - fastcrc comes with pymavlink
    from pymavlink.generator.mavcrc import x25crc

    def _crc(data: bytes) -> int:
        return x25crc(data).crc

MAGIC = 0xFD
HEADER = struct.Struct("<BBBBBBBHB")   # magic, len, incompat, compat, seq, sys, comp, msgid lo16, msgid hi8
CRC = struct.Struct("<H")


class _Msg:
    def __init__(self, cls):
        self.id, self.crc_extra, self.struct = cls.id, cls.crc_extra, struct.Struct(cls.unpacker.format)
        self.extra = bytes((cls.crc_extra,))
        self.size = self.struct.size


ODOMETRY = _Msg(_m.MAVLink_odometry_message)
EXT_STATE = _Msg(_m.MAVLink_extended_sys_state_message)
HIL_CONTROLS = _Msg(_m.MAVLink_hil_actuator_controls_message)
FAST = {ODOMETRY.id: ODOMETRY, EXT_STATE.id: EXT_STATE, HIL_CONTROLS.id: HIL_CONTROLS}


def frame(mav, msg: _Msg, *fields) -> bytes:
    """One MAVLink 2 frame, sequence and ids from the pymavlink object ``mav``."""
    payload = msg.struct.pack(*fields).rstrip(b"\0") or b"\0"   # MAVLink 2 drops trailing zeros, keeps one byte
    n = len(payload)
    head = HEADER.pack(MAGIC, n, 0, 0, mav.seq, mav.srcSystem, mav.srcComponent, msg.id & 0xFFFF, msg.id >> 16)
    mav.seq = (mav.seq + 1) % 256
    body = head[1:] + payload
    return head[:1] + body + CRC.pack(_crc(body + msg.extra))


def split(data: bytes):
    """Frames of a datagram as (msgid, fields) for the fast messages; None if any frame is
    not a clean, unsigned fast message (the caller then hands the datagram to pymavlink)."""
    out = []
    i, end = 0, len(data)
    while i < end:
        if end - i < 12 or data[i] != MAGIC or data[i + 2] != 0:
            return None
        n = data[i + 1]
        msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
        msg = FAST.get(msgid)
        stop = i + 10 + n
        if msg is None or stop + 2 > end or n > msg.size:
            return None
        if _crc(data[i + 1:stop] + msg.extra) != CRC.unpack_from(data, stop)[0]:
            return None
        payload = data[i + 10:stop]
        out.append((msgid, msg.struct.unpack(payload + bytes(msg.size - n))))
        i = stop + 2
    return out
