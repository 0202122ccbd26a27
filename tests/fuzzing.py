"""Seeded hostile datagrams for the processes' ports: random bytes, cut and oversize
frames, frames with a valid CRC whose fields are random (every message of the common
dialect, NaN and ±inf in float fields), frames signed with a key nobody holds, and
concatenations of them. The same seed gives the same datagrams."""
from __future__ import annotations

import math
import random
import struct

from pymavlink.dialects.v20 import common as mavlink

_INT_RANGES = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-2 ** 15, 2 ** 15 - 1),
               "uint16_t": (0, 2 ** 16 - 1), "int32_t": (-2 ** 31, 2 ** 31 - 1), "uint32_t": (0, 2 ** 32 - 1),
               "int64_t": (-2 ** 63, 2 ** 63 - 1), "uint64_t": (0, 2 ** 64 - 1), "uint8_t_mavlink_version": (0, 255)}
SPECIAL_FLOATS = (math.nan, math.inf, -math.inf, 0.0, -0.0, 3.4e38, -3.4e38, 1e-45)
MESSAGES = sorted((c for c in mavlink.mavlink_map.values()), key=lambda c: c.id)
# what a ground station may use to change the vehicle's state: obeyed from anyone while the
# vehicle is disarmed and no signing key is set (fc.authority), so a fuzz run that must leave
# the next flight untouched leaves these out until that flight has armed
COMMANDING = {mavlink.MAVLINK_MSG_ID_COMMAND_LONG, mavlink.MAVLINK_MSG_ID_COMMAND_INT, mavlink.MAVLINK_MSG_ID_SET_MODE,
              mavlink.MAVLINK_MSG_ID_PARAM_SET, mavlink.MAVLINK_MSG_ID_MISSION_COUNT,
              mavlink.MAVLINK_MSG_ID_MISSION_CLEAR_ALL, mavlink.MAVLINK_MSG_ID_MISSION_SET_CURRENT,
              mavlink.MAVLINK_MSG_ID_MISSION_ITEM, mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT}
KINDS = ("random bytes", "cut frame", "oversize frame", "random fields", "non-finite floats", "signed frame",
         "concatenation")


def _value(rng: random.Random, ftype: str, length: int, special: bool):
    def one():
        if ftype in ("float", "double"):
            return rng.choice(SPECIAL_FLOATS) if special or rng.random() < 0.2 else rng.uniform(-1e6, 1e6)
        if ftype == "char":
            return bytes(rng.randrange(256) for _ in range(max(length, 1)))
        lo, hi = _INT_RANGES[ftype]
        return rng.choice((lo, hi, 0, rng.randint(lo, hi)))
    if ftype == "char":
        return one()
    return [one() for _ in range(length)] if length else one()


def random_message(rng: random.Random, mav, special: bool = False, commanding: bool = True) -> bytes:
    """One frame with a valid CRC and random field values, of a random common message
    (``commanding=False``: none of COMMANDING)."""
    pool = MESSAGES if commanding else [c for c in MESSAGES if c.id not in COMMANDING]
    for _ in range(20):
        cls = rng.choice(pool)
        try:
            values = [_value(rng, t, n, special) for t, n in zip(cls.fieldtypes, cls.array_lengths)]
            return bytes(cls(*values).pack(mav))
        except (struct.error, TypeError, ValueError, OverflowError):
            continue
    return b"\xfd\x00"


def datagrams(seed: int, n: int, mav=None, commanding: bool = True):
    """(kind, bytes) × n, the kinds in turn, all drawn from one seeded generator."""
    rng = random.Random(seed)
    mav = mav or mavlink.MAVLink(None, srcSystem=rng.randint(1, 254), srcComponent=190)
    for i in range(n):
        kind = KINDS[i % len(KINDS)]
        if kind == "random bytes":
            data = bytes(rng.randrange(256) for _ in range(rng.randint(0, 300)))
        elif kind == "cut frame":
            frame = random_message(rng, mav, commanding=commanding)
            data = frame[:rng.randint(0, max(len(frame) - 1, 0))]
        elif kind == "oversize frame":
            frame = bytearray(random_message(rng, mav, commanding=commanding))
            if len(frame) > 2:
                frame[1] = 255     # a length field that promises more than the frame holds
            data = bytes(frame) + bytes(rng.randrange(256) for _ in range(rng.randint(0, 600)))
        elif kind == "random fields":
            data = random_message(rng, mav, commanding=commanding)
        elif kind == "non-finite floats":
            data = random_message(rng, mav, special=True, commanding=commanding)
        elif kind == "signed frame":
            signer = mavlink.MAVLink(None, srcSystem=mav.srcSystem, srcComponent=190)
            signer.signing.secret_key = bytes(rng.randrange(256) for _ in range(32))
            signer.signing.sign_outgoing = True
            signer.signing.link_id = rng.randrange(256)
            signer.signing.timestamp = rng.randrange(2 ** 48 - 2 ** 20)
            data = random_message(rng, signer, special=rng.random() < 0.5, commanding=commanding)
        else:
            data = b"".join(random_message(rng, mav, special=rng.random() < 0.5, commanding=commanding) for _ in range(rng.randint(2, 6)))
        yield kind, data
