"""The compiled frames (quadlib.wire) are fastlink's bytes, and so pymavlink's
(tests/quadlib/test_fastlink.py ties fastlink to pymavlink), and read back what they wrote."""
from __future__ import annotations

import os
import random
import subprocess
import sys

import numpy as np

from quadlib import fastlink, simlink, wire
from quadlib.simlink import VehicleSample, f32s


def random_samples(n, seed=3):
    rng = random.Random(seed)
    for _ in range(n):
        v = f32s([rng.uniform(-50.0, 50.0) for _ in range(13)])
        yield VehicleSample(rng.randrange(0, 10 ** 10), v[0:3], v[3:6], v[6:10], v[10:13],
                            landed=rng.random() < 0.5, crashed=rng.random() < 0.2)


def test_state_datagrams_equal_fastlink_bytes_and_read_back_exactly():
    mav, tx, out = simlink.new_mavlink(1, 25), np.zeros(512, np.uint8), np.zeros(15)
    for s in random_samples(300):
        state = (*s.pos_ned_m, *s.vel_ned_m_s, *s.q_ned_frd, *s.rates_frd_rad_s)
        seq = mav.seq
        ref = simlink.encode_sample(mav, s)
        n = wire.put_state(tx, s.time_usec, np.array(state), -1 if s.crashed else 100, 1 if s.landed else 2,
                           seq, 1, 25)
        assert bytes(tx[:n]) == ref
        assert wire.get_state(ref, out) == (1, s.time_usec)
        assert tuple(out[:13].tolist()) == state
        assert out[13] == (-1 if s.crashed else 100) and out[14] == (1 if s.landed else 2)


def test_control_frames_equal_fastlink_bytes_including_zero_truncation():
    mav, tx, out = simlink.new_mavlink(1, 1), np.zeros(512, np.uint8), np.zeros(4)
    rng = random.Random(5)
    for k in range(300):
        controls = f32s([rng.choice((0.0, 1.0, rng.random())) for _ in range(4)])
        stamp = 4000 * k
        seq = mav.seq
        ref = simlink.encode_controls(mav, stamp, controls)
        n = wire.put_controls(tx, stamp, np.array(controls), seq, 1, 1)
        assert bytes(tx[:n]) == ref
        assert wire.get_controls(ref, out) == (1, stamp) and tuple(out.tolist()) == controls
    short = simlink.encode_controls(mav, 4000, (0.5, 0.5, 0.0, 0.0))
    assert len(short) < 12 + fastlink.HIL_CONTROLS.size and wire.get_controls(short, out) == (1, 4000)


def test_readers_refuse_what_fastlink_refuses_and_huge_stamps():
    mav = simlink.new_mavlink(1, 1)
    data = simlink.encode_controls(mav, 4000, (0.5,) * 4)
    bad_crc = data[:-2] + bytes([data[-2] ^ 1, data[-1]])
    hb = bytes(mav.heartbeat_encode(2, 12, 0, 0, 0).pack(mav))
    for junk in (data[:-1], bad_crc, hb, data + data, b"\xfd" * 11):
        assert wire.get_controls(junk, np.zeros(4)) == (wire.NOT_FAST, 0)
    for junk in (data[:-1], bad_crc, hb + data):
        assert fastlink.split(junk) is None and wire.get_state(junk, np.zeros(15))[0] == wire.NOT_FAST
    assert wire.get_state(data, np.zeros(15)) == (0, 0)        # clean, but no state in it
    huge = simlink.encode_controls(mav, 2 ** 60, (0.5,) * 4)
    assert wire.get_controls(huge, np.zeros(4)) == (wire.NOT_FAST, 0)


PLAIN = """
import numpy as np
from quadlib import simlink, wire
from quadlib.simlink import VehicleSample, f32s
v = f32s([0.5 * k - 3.0 for k in range(13)])
s = VehicleSample(123456, v[0:3], v[3:6], v[6:10], v[10:13], landed=False, crashed=True)
tx, out = np.zeros(512, np.uint8), np.zeros(15)
n = wire.put_state(tx, s.time_usec, np.array(v), -1, 2, 7, 1, 25)
mav = simlink.new_mavlink(1, 25)
mav.seq = 7
assert bytes(tx[:n]) == simlink.encode_sample(mav, s)
assert wire.get_state(bytes(tx[:n]), out) == (1, 123456) and tuple(out[:13].tolist()) == v
n = wire.put_controls(tx, 4000, (0.5, 0.25, 0.0, 0.0), 3, 1, 1)
mav = simlink.new_mavlink(1, 1)
mav.seq = 3
assert bytes(tx[:n]) == simlink.encode_controls(mav, 4000, (0.5, 0.25, 0.0, 0.0))
print("plain ok")
"""


def test_the_frames_are_the_same_as_plain_python_without_numba():
    r = subprocess.run([sys.executable, "-c", PLAIN], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "NUMBA_DISABLE_JIT": "1"})
    assert r.returncode == 0 and "plain ok" in r.stdout, r.stderr
