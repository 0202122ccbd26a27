"""The lockstep hot path's MAVLink 2 frames, compiled: what quadlib.fastlink does in Python,
as numba functions that kernels call without coming back to the interpreter.

Same bytes as fastlink (and so as pymavlink: the tests compare all three), same CRC
(CRC-16/MCRF4XX with the message's CRC extra), same truncation of trailing zero bytes.
Readers are strict: a datagram that is not a clean sequence of ODOMETRY,
EXTENDED_SYS_STATE and HIL_ACTUATOR_CONTROLS frames is refused (NOT_FAST) and the caller
hands it to pymavlink, exactly as with ``fastlink.split``.
"""
from __future__ import annotations

import numpy as np

from quadlib import fastlink, simlink
from quadlib.jit import njit

NOT_FAST = -1
ODO_ID, ODO_EXTRA, ODO_SIZE = fastlink.ODOMETRY.id, fastlink.ODOMETRY.crc_extra, fastlink.ODOMETRY.size
EXT_ID, EXT_EXTRA, EXT_SIZE = fastlink.EXT_STATE.id, fastlink.EXT_STATE.crc_extra, fastlink.EXT_STATE.size
HIL_ID, HIL_EXTRA, HIL_SIZE = (fastlink.HIL_CONTROLS.id, fastlink.HIL_CONTROLS.crc_extra,
                               fastlink.HIL_CONTROLS.size)
ODO_FLOATS = 55            # x y z, q[4], vx vy vz, three rates, then two covariances of 21
ODO_STATE_FLOATS = 13
# ODOMETRY's wire order is position, quaternion, velocity, rates; callers hold the state as
# telemetry reports it (position, velocity, quaternion, rates): wire slot j is state[WIRE[j]]
WIRE = (0, 1, 2, 6, 7, 8, 9, 3, 4, 5, 10, 11, 12)
MAX_TIME_USEC = 2 ** 53    # stamps above this go through Python, which keeps every integer exact
NAN32 = np.float32(np.nan)


@njit(cache=True)
def crc(buf, start, stop, extra):
    """CRC-16/MCRF4XX (X.25) of buf[start:stop] followed by the byte ``extra``."""
    c = 0xFFFF
    for i in range(start, stop + 1):
        v = extra if i == stop else int(buf[i])   # int: plain Python on a uint8 array must not wrap
        t = (v ^ (c & 0xFF)) & 0xFF
        t = (t ^ (t << 4)) & 0xFF
        c = ((c >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4)) & 0xFFFF
    return c


@njit(cache=True)
def _put_u64(tx, at, v):
    for j in range(8):
        tx[at + j] = (v >> (8 * j)) & 0xFF


@njit(cache=True)
def _put_f32(tx, at, v, f32, f32_bytes):
    f32[0] = v
    for j in range(4):
        tx[at + j] = f32_bytes[j]


@njit(cache=True)
def _close(tx, at, size, seq, sysid, compid, msgid, extra):
    """Header and CRC around the payload already at tx[at+10 : at+10+size]; trailing zero
    bytes dropped (one kept). Returns where the next frame starts."""
    n = size
    while n > 1 and tx[at + 9 + n] == 0:
        n -= 1
    tx[at] = 0xFD
    tx[at + 1] = n
    tx[at + 2] = 0
    tx[at + 3] = 0
    tx[at + 4] = seq & 0xFF
    tx[at + 5] = sysid
    tx[at + 6] = compid
    tx[at + 7] = msgid & 0xFF
    tx[at + 8] = (msgid >> 8) & 0xFF
    tx[at + 9] = (msgid >> 16) & 0xFF
    stop = at + 10 + n
    c = crc(tx, at + 1, stop, extra)
    tx[stop] = c & 0xFF
    tx[stop + 1] = c >> 8
    return stop + 2


@njit(cache=True)
def put_state(tx, time_usec, vals, quality, landed_state, seq, sysid, compid):
    """ODOMETRY (the 13 float32 values of sitl.kernel.state_sample: NED position, NED
    velocity, quaternion, FRD rates; NaN covariances, LOCAL_NED
    frames, naive estimator, ``quality``) then EXTENDED_SYS_STATE, sequence numbers seq and
    seq + 1, into tx. Returns the datagram's length."""
    f32 = np.empty(1, np.float32)
    f32_bytes = f32.view(np.uint8)
    p = 10
    _put_u64(tx, p, time_usec)
    for j in range(ODO_STATE_FLOATS):
        _put_f32(tx, p + 8 + 4 * j, vals[WIRE[j]], f32, f32_bytes)
    for j in range(ODO_STATE_FLOATS, ODO_FLOATS):
        _put_f32(tx, p + 8 + 4 * j, NAN32, f32, f32_bytes)
    tail = p + 8 + 4 * ODO_FLOATS
    tx[tail] = 1           # frame_id MAV_FRAME_LOCAL_NED
    tx[tail + 1] = 1       # child_frame_id MAV_FRAME_LOCAL_NED
    tx[tail + 2] = 0       # reset_counter
    tx[tail + 3] = 1       # estimator_type MAV_ESTIMATOR_TYPE_NAIVE
    tx[tail + 4] = quality & 0xFF
    at = _close(tx, 0, ODO_SIZE, seq, sysid, compid, ODO_ID, ODO_EXTRA)
    tx[at + 10] = 0        # vtol_state
    tx[at + 11] = landed_state
    return _close(tx, at, EXT_SIZE, seq + 1, sysid, compid, EXT_ID, EXT_EXTRA)


@njit(cache=True)
def put_controls(tx, time_usec, controls, seq, sysid, compid):
    """HIL_ACTUATOR_CONTROLS as simlink.encode_controls: controls[0:4], twelve zeros, lockstep
    flag, mode 0. Returns the frame's length."""
    f32 = np.empty(1, np.float32)
    f32_bytes = f32.view(np.uint8)
    _put_u64(tx, 10, time_usec)
    _put_u64(tx, 18, 1)    # flags: lockstep
    for j in range(16):
        _put_f32(tx, 26 + 4 * j, controls[j] if j < 4 else 0.0, f32, f32_bytes)
    tx[90] = 0             # mode
    return _close(tx, 0, HIL_SIZE, seq, sysid, compid, HIL_ID, HIL_EXTRA)


@njit(cache=True)
def _frame(rx, at, end):
    """(msgid, payload length, crc extra, full size) of a clean fast frame at rx[at:], or
    msgid -1 if it is not one."""
    if end - at < 12 or rx[at] != 0xFD or rx[at + 2] != 0:
        return -1, 0, 0, 0
    n = rx[at + 1]
    msgid = rx[at + 7] | (rx[at + 8] << 8) | (rx[at + 9] << 16)
    if msgid == ODO_ID:
        extra, size = ODO_EXTRA, ODO_SIZE
    elif msgid == EXT_ID:
        extra, size = EXT_EXTRA, EXT_SIZE
    elif msgid == HIL_ID:
        extra, size = HIL_EXTRA, HIL_SIZE
    else:
        return -1, 0, 0, 0
    stop = at + 10 + n
    if stop + 2 > end or n > size:
        return -1, 0, 0, 0
    if crc(rx, at + 1, stop, extra) != (rx[stop] | (rx[stop + 1] << 8)):
        return -1, 0, 0, 0
    return msgid, n, extra, size


@njit(cache=True)
def _byte(rx, at, n, i):
    """Payload byte i of a frame whose payload (length n) starts at rx[at]: 0 past the end."""
    return rx[at + i] if i < n else 0


@njit(cache=True)
def _get_u64(rx, at, n, i):
    v = 0
    for j in range(8):
        v |= _byte(rx, at, n, i + j) << (8 * j)
    return v


@njit(cache=True)
def _get_f32(rx, at, n, i, f32, f32_bytes):
    for j in range(4):
        f32_bytes[j] = _byte(rx, at, n, i + j)
    return f32[0]


@njit(cache=True)
def get_state(rx, out):
    """Read a datagram from the simulator: out[0:13] = the ODOMETRY state floats (in
    put_state's order), out[13] =
    quality, out[14] = landed state (0, UNDEFINED, without EXTENDED_SYS_STATE). Returns
    (1, time_usec) with an ODOMETRY frame, (0, 0) for a clean datagram without one,
    (NOT_FAST, 0) otherwise."""
    f32 = np.empty(1, np.float32)
    f32_bytes = f32.view(np.uint8)
    at, end = 0, len(rx)
    found, stamp, landed = 0, 0, 0
    while at < end:
        msgid, n, _, _ = _frame(rx, at, end)
        if msgid < 0:
            return NOT_FAST, 0
        p = at + 10
        if msgid == ODO_ID:
            stamp = _get_u64(rx, p, n, 0)
            if stamp < 0 or stamp >= MAX_TIME_USEC:
                return NOT_FAST, 0
            for j in range(ODO_STATE_FLOATS):
                out[WIRE[j]] = _get_f32(rx, p, n, 8 + 4 * j, f32, f32_bytes)
            q = _byte(rx, p, n, 8 + 4 * ODO_FLOATS + 4)
            out[13] = q - 256 if q > 127 else q
            found = 1
        elif msgid == EXT_ID:
            landed = _byte(rx, p, n, 1)
        at = p + n + 2
    out[14] = landed
    return found, stamp


@njit(cache=True)
def get_controls(rx, out):
    """Read a datagram from the flight controller that is exactly one HIL_ACTUATOR_CONTROLS
    frame: out[0:4] = controls[0:4]. Returns (1, time_usec), or (NOT_FAST, 0)."""
    msgid, n, _, _ = _frame(rx, 0, len(rx))
    if msgid != HIL_ID or 10 + n + 2 != len(rx):
        return NOT_FAST, 0
    stamp = _get_u64(rx, 10, n, 0)
    if stamp < 0 or stamp >= MAX_TIME_USEC:
        return NOT_FAST, 0
    f32 = np.empty(1, np.float32)
    f32_bytes = f32.view(np.uint8)
    for j in range(4):
        out[j] = _get_f32(rx, 10, n, 16 + 4 * j, f32, f32_bytes)
    return 1, stamp


class FcEnd:
    """The flight controller's end of the lockstep link, on these frames: a datagram from
    the simulator → VehicleSample, commands → the HIL_ACTUATOR_CONTROLS datagram, its
    sequence number counted on the pymavlink object ``mav`` (as simlink.encode_controls)."""

    def __init__(self, mav):
        self.mav = mav
        self.state, self.tx = np.zeros(15), np.zeros(128, np.uint8)   # tx: the answer frame's buffer

    def parse(self, data: bytes):
        """get_state into ``state`` (reused: valid until the next call): (found, time_usec)."""
        return get_state(data, self.state)

    def sample(self, time_usec: int):
        """The VehicleSample of the state ``parse`` read."""
        v = self.state.tolist()
        return simlink.sample_from_state(time_usec, v, v[14] == simlink.ON_GROUND, v[13] == simlink.QUALITY_CRASHED)

    def read(self, data: bytes):
        """(found, sample) as get_state: (1, the sample), (0, None) for a clean datagram
        without state, (NOT_FAST, None) for one to hand to pymavlink."""
        found, stamp = get_state(data, self.state)
        return (1, self.sample(stamp)) if found == 1 else (found, None)

    def controls(self, time_usec: int, controls) -> bytes:
        m = self.mav
        n = put_controls(self.tx, time_usec, controls, m.seq, m.srcSystem, m.srcComponent)
        return self.sent(n)

    def sent(self, n: int) -> bytes:
        """The frame of length ``n`` in ``tx`` (written with the sequence number now), as bytes,
        its sequence number counted."""
        m = self.mav
        m.seq = (m.seq + 1) % 256
        return self.tx[:n].tobytes()


def warm_up() -> None:
    """Compile (or load from numba's cache) every reader and writer."""
    tx = np.zeros(512, np.uint8)
    n = put_state(tx, 0, np.zeros(13), 100, 1, 0, 1, 25)
    get_state(bytes(tx[:n]), np.zeros(15))
    n = put_controls(tx, 0, np.zeros(4), 0, 1, 1)
    n = put_controls(tx, 0, (0.0, 0.0, 0.0, 0.0), 0, 1, 1)    # the FC hands over a tuple
    get_controls(bytes(tx[:n]), np.zeros(4))
