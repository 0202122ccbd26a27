"""What `gcs fly` waits for between starting a pair and flying (issue 18): nothing the
protocol does not need. A link bound before the flight controller starts hears its very
first HEARTBEAT; the flight controller says its sensors are healthy as soon as it hears the
simulator, not at its next 1 Hz SYS_STATUS; both processes, leaving without the
interpreter's teardown, still exit 0 with their last line said."""
from __future__ import annotations

import os
import time

from pymavlink.dialects.v20 import common as mav

from gcs.link import link_after
from gcs.processes import Pair, claim_instance
from tests.pairs import FIRST_TEST_INSTANCE


def test_a_link_listening_before_the_pair_starts_hears_the_first_heartbeat_and_healthy_sensors_before_the_second(tmp_path):
    instance, claim = claim_instance(FIRST_TEST_INSTANCE)
    try:
        pair = Pair(instance, "smc", (0.0, 3.0, 0.0), 0.0, tmp_path)
        try:
            link = link_after(pair.start, pair.url, timeout_s=20)
            assert link.heartbeat.get_seq() == 0          # the FC's first message of all
            seen = []
            end = time.monotonic() + 5.0
            while time.monotonic() < end and len([k for k, _ in seen if k == "HEARTBEAT"]) < 1:
                m = link.recv(0.2)
                if m is None or m.get_srcComponent() != mav.MAV_COMP_ID_AUTOPILOT1:
                    continue
                if m.get_type() == "HEARTBEAT":
                    seen.append(("HEARTBEAT", None))
                elif m.get_type() == "SYS_STATUS":
                    seen.append(("SYS_STATUS", bool(m.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_3D_GYRO)))
            # before the FC's second HEARTBEAT (1 s after its first) it has said it hears the simulator
            assert ("SYS_STATUS", True) in seen[:seen.index(("HEARTBEAT", None))], seen
            link.close()
            pair.terminate()
            assert [p.wait(timeout=10) for p in pair.procs] == [0, 0]
        finally:
            tails = list(pair.stderr)
            pair.stop()
        lines = [t.last() for t in tails]
        assert lines[0].startswith("sitl: stopped at t=") and lines[1].startswith("fc: stopped after 0 flights")
    finally:
        os.close(claim)
