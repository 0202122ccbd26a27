"""GIVEN ``gcs launch --speedup S`` (S = 1, real time, and S = 2) and a ground station that
leaves the pair idle for a few seconds before each flight — after the launch, and again
after a first flight and a reset — WHEN it flies the hop mission (tests/missions.py, 7.3 s
of flight) THEN each flight takes its own duration / S of wall time, within a few percent,
whatever happened before it: simulated time stands still while the vehicle waits, and the
simulator paces from when it moves again, never catching up the idle seconds.

Wall time runs from MISSION_START's COMMAND_ACK to the end-of-flight report (FLIGHT_N).
Tolerance: below, 1 % (73 ms at S = 1): the first period is sent unpaced and the ACK reaches
us a few ms after the FC starts the flight; pacing only delays, so nothing else can make a
flight faster. Above, 25 %: pacing never catches up, so any stall of the machine longer than
one control period (4 ms at S = 1) adds its length; on this shared 2-core VM at load
average 4.8 we measured ratios 1.001–1.017 at S = 1 and 1.017–1.045 at S = 2, and 1.12 at
S = 2 in a CI run that shared the machine with a second whole suite (25 %, then). The fault
this guards against gives far less: catching up 3 s of idle makes the 7.3 s flight take
about 4.3 s at S = 1 (ratio 0.59) and run unpaced at S = 2 (ratio about 0.03); a pacing
that ignored the speedup, or overslept each period by one, would give 2.0 — well above."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from gcs.link import Link
from gcs.processes import ports
from quadlib import mission as M
from tests.pairs import claimed, hop_items

IDLE_S = 3.0
BELOW, ABOVE = 0.01, 0.25


def fly_after_idle(link: Link) -> tuple[float, float]:
    """(FLIGHT_T, wall s from MISSION_START's ACK to the report) of a hop flown after IDLE_S."""
    link.reset_vehicle()
    assert link.upload(hop_items()) == M.ACCEPTED
    link.wait(lambda m: False, IDLE_S)           # listening (heartbeats flow), the vehicle waiting
    link.texts.clear()
    link.require(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arming")
    link.require(mav.MAV_CMD_MISSION_START, what="mission start")
    t0 = time.monotonic()
    rep = link.wait_report(120)
    wall = time.monotonic() - t0
    assert rep.outcome_text == "landed at the end of the mission"
    return rep.values["FLIGHT_T"], wall


@pytest.fixture(scope="module", params=[1.0, 2.0], ids=["speedup-1", "speedup-2"])
def flights(request, tmp_path_factory):
    speedup = request.param
    logs = tmp_path_factory.mktemp("pacing")
    with claimed() as instance:
        proc = subprocess.Popen([sys.executable, "-m", "gcs", "launch", "--instance", str(instance), "--speedup",
                                 f"{speedup:g}", "--log-dir", str(logs)],
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        link = None
        try:
            assert proc.stdout.readline().startswith(f"instance {instance}")
            link = Link(f"udpin:127.0.0.1:{ports(instance)[1]}", timeout_s=30)
            link.wait_ready()
            yield speedup, [fly_after_idle(link), fly_after_idle(link)]
        finally:
            if link is not None:
                link.close()
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=20)


def test_each_flight_after_an_idle_pair_takes_its_own_duration_over_the_speedup(flights):
    speedup, flown = flights
    for n, (flight_s, wall_s) in enumerate(flown, start=1):
        assert flight_s == pytest.approx(7.316, abs=0.01)      # the hop's own duration (MIS_* defaults)
        want = flight_s / speedup
        assert want * (1 - BELOW) <= wall_s <= want * (1 + ABOVE), (
            f"flight {n} at --speedup {speedup:g}: {flight_s:.3f} s of flight in {wall_s:.3f} s of wall time, "
            f"expected {want:.3f} s")
