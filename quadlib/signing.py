"""MAVLink 2 message signing as quadtune's processes use it: one secret key, made from a
passphrase the way MAVProxy makes it (SHA-256 of the ASCII passphrase, so MAVProxy's
``signing key PASSPHRASE`` and a key file holding that passphrase give the same key), and
pymavlink's own signing put on a codec.

A key file holds the passphrase on one line: printable ASCII without spaces, 8 to 64
characters. Timestamps are MAVLink's: 10 µs units since 2015-01-01 00:00 UTC.
"""
from __future__ import annotations

import functools
import hashlib
import struct
import time
from pathlib import Path

from quadlib.config import ConfigError, read_text

EPOCH_2015_S = 1420070400          # 2015-01-01 00:00:00 UTC, the signing timestamps' origin
KEY_BYTES = 32
PASSPHRASE_CHARS = (8, 64)
NEW_STREAM_LAG = 6000 * 1000        # a new stream may start this far (one minute) behind our clock
FUTURE_LIMIT = 3600 * 100_000       # a timestamp more than an hour ahead of the wall clock is refused
MAX_STREAMS = 256                   # signed streams remembered (only streams that signed correctly count)
_STAMP = struct.Struct("<IH")


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte secret key of ``passphrase`` (as MAVProxy's ``signing`` module)."""
    return hashlib.sha256(passphrase.encode("ascii")).digest()


def check_passphrase(passphrase: str) -> str | None:
    """Why ``passphrase`` cannot be a key, or None."""
    lo, hi = PASSPHRASE_CHARS
    if not lo <= len(passphrase) <= hi:
        return f"the passphrase must have {lo} to {hi} characters, it has {len(passphrase)}"
    bad = [c for c in passphrase if not (33 <= ord(c) <= 126)]
    if bad:
        return f"the passphrase must be printable ASCII without spaces (found {bad[0]!r})"
    return None


def read_key(path: str | Path) -> bytes:
    """The key of the passphrase in ``path``; ConfigError in one line naming the file."""
    lines = read_text(path).splitlines()
    words = [ln.strip() for ln in lines if ln.strip()]
    if len(words) != 1:
        raise ConfigError(f"{path}: passphrase: expected the passphrase on one line, found {len(words)} lines")
    why = check_passphrase(words[0])
    if why:
        raise ConfigError(f"{path}: passphrase: {why}")
    return key_from_passphrase(words[0])


def timestamp_now() -> int:
    """Now as a signing timestamp (10 µs since 2015)."""
    return int((max(time.time(), EPOCH_2015_S) - EPOCH_2015_S) * 1e5)


def enable(codec, key: bytes, link_id: int = 0, initial_timestamp: int | None = None) -> None:
    """Sign everything ``codec`` (a pymavlink MAVLink object) sends with ``key``, and check
    the signature of what it receives. Unsigned and wrongly signed messages are still
    decoded — ``msg.get_signed()`` tells which is which — so the receiver decides what each
    may do (the FC refuses commands, but reads telemetry requests)."""
    if len(key) != KEY_BYTES:
        raise ValueError(f"a signing key has {KEY_BYTES} bytes, not {len(key)}")
    s = codec.signing
    s.secret_key = bytes(key)
    s.link_id = link_id
    s.sign_outgoing = True
    s.timestamp = max(s.timestamp, timestamp_now(), initial_timestamp or 0)
    s.allow_unsigned_callback = lambda codec, msg_id: True
    codec.check_signature = functools.partial(check_signature, codec)   # decode() calls it


def check_signature(codec, msgbuf, src_system: int, src_component: int) -> bool:
    """pymavlink's check, in the safe order: the signature first, and only a frame that
    signed correctly may touch the per-stream timestamps (pymavlink stores a stream's
    timestamp before it checks the signature, so one forged frame with the victim's stream
    and a huge timestamp would lock that ground station out, and forged streams would grow
    the table without bound). A timestamp more than FUTURE_LIMIT ahead of the wall clock is
    refused, so no frame can push the receiver's own clock out of reach."""
    s = codec.signing
    if hashlib.sha256(s.secret_key + bytes(msgbuf[:-6])).digest()[:6] != bytes(msgbuf[-6:]):
        return False
    tlow, thigh = _STAMP.unpack(bytes(msgbuf[-12:-6]))
    stamp = tlow + (thigh << 32)
    stream = (msgbuf[-13], src_system, src_component)
    last = s.stream_timestamps.get(stream)
    if (last is not None and stamp <= last) or (last is None and stamp + NEW_STREAM_LAG < s.timestamp):
        return False
    if stamp > timestamp_now() + FUTURE_LIMIT:
        return False
    s.stream_timestamps.pop(stream, None)
    s.stream_timestamps[stream] = stamp
    while len(s.stream_timestamps) > MAX_STREAMS:
        del s.stream_timestamps[next(iter(s.stream_timestamps))]
    s.timestamp = max(s.timestamp, stamp)
    return True


def disable(codec) -> None:
    s = codec.signing
    s.secret_key, s.sign_outgoing, s.allow_unsigned_callback = None, False, None
    s.stream_timestamps = {}


def signed_frame(msg) -> bool:
    """Whether ``msg`` arrived with a signature block at all (right or wrong)."""
    header = getattr(msg, "_header", None)
    return bool(header is not None and header.incompat_flags & 0x01)
