"""The hot-path codec writes pymavlink's bytes and reads what pymavlink writes."""
from __future__ import annotations

import math

from quadlib import fastlink, simlink
from quadlib.simlink import VehicleSample, f32


def sample(crashed=False, landed=False):
    return VehicleSample(time_usec=123_456_789, pos_ned_m=(f32(1.5), f32(-2.25), f32(-3.0)),
                         vel_ned_m_s=(f32(0.1), f32(0.2), f32(-0.3)), q_ned_frd=(f32(0.7), f32(0.1), f32(0.2), f32(0.68)),
                         rates_frd_rad_s=(f32(0.01), f32(-0.02), f32(0.03)), landed=landed, crashed=crashed)


def test_sample_frames_equal_pymavlink_bytes_and_round_trip():
    for s in (sample(), sample(crashed=True, landed=True)):
        a, b = simlink.new_mavlink(1, 25), simlink.new_mavlink(1, 25)
        ours = simlink.encode_sample(a, s)
        nan21 = [math.nan] * 21
        theirs = bytes(b.odometry_encode(s.time_usec, 1, 1, *s.pos_ned_m, list(s.q_ned_frd), *s.vel_ned_m_s,
                                         *s.rates_frd_rad_s, nan21, nan21, 0, 1, -1 if s.crashed else 100).pack(b))
        b.seq += 1  # pymavlink's pack() leaves counting to send(); a link counts every frame
        theirs += bytes(b.extended_sys_state_encode(0, 1 if s.landed else 2).pack(b))
        assert ours == theirs
        msgs, bad = simlink.parse_datagram(simlink.new_mavlink(1, 1), ours)
        assert bad == 0 and simlink.decode_sample(msgs[0], msgs[1].landed_state) == s
        frames = fastlink.split(ours)
        assert simlink.sample_from_fields(frames[0][1], frames[1][1][1]) == s
    assert a.seq == 2


def test_control_frames_equal_pymavlink_bytes_including_zero_truncation():
    a, b = simlink.new_mavlink(1, 1), simlink.new_mavlink(1, 1)
    controls = (f32(0.7), f32(0.69), f32(0.71), 0.0)
    ours = simlink.encode_controls(a, 4000, controls)
    theirs = bytes(b.hil_actuator_controls_encode(4000, list(controls) + [0.0] * 12, 0, 1).pack(b))
    assert ours == theirs and len(ours) < 12 + 81
    (msgid, fields), = fastlink.split(ours)
    assert msgid == 93 and fields[0] == 4000 and fields[1] == 1 and fields[2:6] == controls


def test_split_refuses_corrupt_or_foreign_frames():
    data = simlink.encode_controls(simlink.new_mavlink(1, 1), 4000, (0.5,) * 4)
    assert fastlink.split(data[:-1]) is None
    assert fastlink.split(data[:-2] + bytes([data[-2] ^ 1, data[-1]])) is None
    hb = simlink.new_mavlink(1, 1)
    assert fastlink.split(bytes(hb.heartbeat_encode(2, 12, 0, 0, 0).pack(hb))) is None
    assert fastlink.split(b"") == []
