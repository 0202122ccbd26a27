"""GIVEN a real simulator + flight-controller pair WHEN a plain pymavlink peer (mavutil, as
MAVProxy counts a link) listens to the FC's telemetry, its heartbeats, and the answers to a
parameter read THEN every frame carries the next MAVLink sequence number: pymavlink counts no
loss. (Until session 15 the FC packed its messages without counting, so every frame said 0
and a ground station read 255 frames lost between each two: 15,045 "lost" in 60.)"""
from __future__ import annotations

import time

from pymavlink import mavutil

from tests.pairs import pair


def test_a_pymavlink_peer_counts_no_loss_on_the_fcs_telemetry(tmp_path, instance):
    with pair(instance, tmp_path, connect=False):
        c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{14550 + 10 * instance}", source_system=255)
        try:
            seqs, deadline = [], time.monotonic() + 60
            while len(seqs) < 200 and time.monotonic() < deadline:
                m = c.recv_match(blocking=True, timeout=1)
                if m is None or m.get_srcComponent() != 1:
                    continue
                if len(seqs) == 50:   # the FC answers a request in the same stream
                    c.mav.param_request_read_send(1, 1, b"CTRL_TYPE", -1)
                seqs.append((m.get_type(), m.get_seq()))
        finally:
            c.close()
    assert len(seqs) == 200
    assert all((b[1] - a[1]) % 256 == 1 for a, b in zip(seqs, seqs[1:])), seqs
    assert {"HEARTBEAT", "ATTITUDE", "PARAM_VALUE"} <= {t for t, _ in seqs}
    assert c.mav_loss == 0 and c.mav_count >= 200
