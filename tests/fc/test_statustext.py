"""GIVEN the FC's STATUSTEXT chunking (fc.telemetry.TextChunks) and the severities its flight
outcomes carry (fc.flight.Outcome.severity), alone and in a real sitl + fc pair watched by a
raw-pymavlink ground station (tests.rawgcs) WHEN texts longer than 50 bytes are sent back to
back and flights end THEN every chunked text has an id of its own in this FC run (1..65535 and
round again, never 0), so each reassembles apart from the next, and a flight that ends as it
was asked to — the mission's landing, a commanded land — is INFO, not a warning."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from fc.flight import Outcome
from fc.telemetry import TextChunks
from quadlib.modes import SUB_LAND
from tests.fc.fc_parts import HOP, Parts
from tests.pairs import raw_pair, settled
from tests.rawgcs import FORCE, INT32_MAX

INFO, NOTICE, WARNING = mav.MAV_SEVERITY_INFO, mav.MAV_SEVERITY_NOTICE, mav.MAV_SEVERITY_WARNING
# two refusals of 57 bytes each (counted by hand), as the FC words them
SIG1 = "PARAM_SET refused: SMC_SIG1 = -5 is outside [1e-06, 50] N"
SIG2 = "PARAM_SET refused: SMC_SIG2 = -5 is outside [1e-06, 50] N"


def test_texts_of_one_length_get_ids_of_their_own_and_a_short_text_id_0():
    chunks = TextChunks()
    first, second = chunks.split(SIG1), chunks.split(SIG2)
    assert len(SIG1.encode()) == len(SIG2.encode()) == 57
    assert [(len(t), seq) for t, _, seq in first] == [(50, 0), (7, 1)]
    assert {i for _, i, _ in first} == {1} and {i for _, i, _ in second} == {2}
    assert b"".join(t for t, _, _ in second).decode() == SIG2
    assert chunks.split("armed") == [(b"armed", 0, 0)]          # not chunked: id 0
    assert chunks.split(SIG1)[0][1] == 3                        # a short text uses no id


def test_ids_wrap_past_65535_to_1_never_0():
    chunks = TextChunks()
    chunks.last_id = 65534
    assert [chunks.split(SIG1)[0][1] for _ in range(3)] == [65535, 1, 2]


def test_a_text_of_exactly_100_bytes_ends_with_an_empty_chunk():
    parts = TextChunks().split("x" * 100)
    assert [(len(t), i, seq) for t, i, seq in parts] == [(50, 1, 0), (50, 1, 1), (0, 1, 2)]


def ended(p: Parts):
    (flight, _), = p.ended
    return flight.outcome, flight.outcome.severity(flight.kind)


def test_a_commanded_land_after_a_takeoff_ends_at_info_severity():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.arm(p.now, force=True) == mav.MAV_RESULT_ACCEPTED and p.vehicle.takeoff(1.0) == 0
    p.follow(600)
    assert p.vehicle.set_mode(SUB_LAND)
    p.follow_until(lambda: p.vehicle.flight is None)
    assert ended(p) == (Outcome.LANDED_EARLY, INFO)


def test_a_completed_mission_is_info_and_a_disarm_on_command_notice():
    p = Parts(HOP)
    p.ready()
    p.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    p.command(mav.MAV_CMD_MISSION_START, 0, 0)
    p.follow_until(lambda: p.vehicle.flight is None)
    assert ended(p) == (Outcome.COMPLETED, INFO)
    q = Parts(HOP)
    q.ready()
    q.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    q.command(mav.MAV_CMD_MISSION_START, 0, 0)
    q.follow(300)
    assert q.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE) == mav.MAV_RESULT_ACCEPTED
    assert ended(q) == (Outcome.DISARMED, NOTICE)


def test_a_touchdown_while_taking_off_is_a_warning():
    assert Outcome.LANDED_EARLY.severity("takeoff") == WARNING > Outcome.DIVERGED_TILT.severity("waypoint")
    assert Outcome.CRASHED.severity("land") == Outcome.SIM_LOST.severity("land") == mav.MAV_SEVERITY_CRITICAL


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    with raw_pair(tmp_path_factory.mktemp("logs"), sim_args=("--speedup", "10")) as g:
        yield g


@pytest.fixture
def gcs(link):
    with settled(link) as g:
        yield g


def test_two_57_byte_texts_back_to_back_get_different_ids_and_reassemble_apart(gcs):
    gcs.send("param_set", *gcs.target, b"SMC_SIG1", -5.0, mav.MAV_PARAM_TYPE_REAL32)
    gcs.send("param_set", *gcs.target, b"SMC_SIG2", -5.0, mav.MAV_PARAM_TYPE_REAL32)
    got = gcs.collect(lambda m: SIG2 in gcs.texts, 10, kinds=("STATUSTEXT",))
    chunks = [(m.id, m.chunk_seq, m.text) for _, m in got]
    ids = [i for i, _, _ in chunks]
    assert len(chunks) == 4 and ids[0] == ids[1] != ids[2] == ids[3] and 0 not in ids, chunks
    assert [seq for _, seq, _ in chunks] == [0, 1, 0, 1]
    assert gcs.texts[-2:] == [SIG1, SIG2]


def test_a_takeoff_then_land_on_a_real_pair_ends_with_an_info_statustext(gcs):
    assert gcs.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, FORCE) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command_int(mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, 0, 0, 0, math.nan,
                           INT32_MAX, INT32_MAX, 1.0) == mav.MAV_RESULT_ACCEPTED
    gcs.expect("LOCAL_POSITION_NED", lambda m: abs(m.z + 1.0) < 0.05, 30, "at 1 m")
    gcs.mark()
    assert gcs.command_long(mav.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, 0) == mav.MAV_RESULT_ACCEPTED
    got = gcs.collect(lambda m: any(t.startswith("FLIGHT LOG ") for t in gcs.texts), 60, kinds=("STATUSTEXT",))
    end = [m for _, m in got if m.text.startswith("flight ") or "before the mission" in m.text]
    assert end and {m.severity for m in end} == {INFO}, [(m.severity, m.text) for m in end]
    assert any(" ended: touched down before the mission's landing" in t for t in gcs.texts), gcs.texts
