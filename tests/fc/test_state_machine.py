"""GIVEN the FC's vehicle state machine alone (fc.state_machine: no sockets, no processes, the
wall clock a number the test sets) WHEN it is fed samples, commands and ticks THEN it does
what the README's "The flight controller" promises: the pre-arm checks, disarm refused in
the air unless forced, each mode and its effect, arming in MISSION mode starting the
mission, simulated time standing still unless a flight is active, the failsafes, mission
progress, reset only when disarmed — and a mission flown through it logs the same bits as
the in-process harness."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fc.flight import Outcome
from quadlib import mission as M
from quadlib.modes import SUB_LAND, SUB_LOITER, SUB_MISSION, SUB_NAMES, SUB_RTL, SUB_TAKEOFF
from tests.fc.fc_parts import HOME, HOP, PERIOD_US, START_ENU, VEHICLE, Parts, sample

ACCEPTED, DENIED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED
TEMPORARILY_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
FS_SIM_TIMEOUT_S, FS_GCS_TIMEOUT_S = 1.0, 5.0        # quadlib.params defaults, as the README lists them


def armed_in_flight(kind="takeoff", items=HOP, **params) -> Parts:
    """Flying: a 1 m takeoff (force-armed, NAV_TAKEOFF) or the mission (armed in MISSION mode)."""
    p = Parts(items, **params)
    p.ready()
    if kind == "takeoff":
        assert p.vehicle.arm(p.now, force=True) == ACCEPTED
        assert p.vehicle.takeoff(1.0) == ACCEPTED
    else:
        assert p.vehicle.set_mode(SUB_MISSION)
        assert p.vehicle.arm(p.now) == ACCEPTED
    assert p.vehicle.flight is not None
    return p


# -- arming and its pre-arm checks ----------------------------------------------------
def test_arm_is_accepted_with_a_live_simulator_on_the_ground_and_a_valid_mission():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.arm(p.now) == ACCEPTED
    assert p.vehicle.armed
    assert p.heartbeat().base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


def test_arm_is_refused_before_the_simulator_was_ever_heard():
    p = Parts(HOP)
    assert p.vehicle.arm(p.now) == DENIED and p.vehicle.arm(p.now, force=True) == DENIED
    assert not p.vehicle.armed
    assert p.texts_with("arming refused: no simulator link")


@pytest.mark.parametrize("timeout_s", [FS_SIM_TIMEOUT_S, 0.2])
def test_arm_is_refused_once_the_simulator_has_been_silent_for_fs_sim_timeout(timeout_s):
    p = Parts(HOP, FS_SIM_TIMEOUT=timeout_s)
    p.ready()
    p.now += timeout_s + 0.01
    assert p.vehicle.arm(p.now) == DENIED and p.vehicle.arm(p.now, force=True) == DENIED
    assert p.texts_with("no simulator link")
    p.feed(sample(0))                                   # it speaks again: the link is alive
    p.now += timeout_s * 0.9
    assert p.vehicle.arm(p.now) == ACCEPTED


def test_arm_is_refused_when_the_vehicle_is_not_on_the_ground():
    p = Parts(HOP)
    p.feed(sample(0, (3.0, 0.0, 0.5)))                  # 0.5 m up
    assert p.vehicle.arm(p.now) == DENIED and p.vehicle.arm(p.now, force=True) == DENIED
    assert p.texts_with("not on the ground") and not p.vehicle.armed


def test_arm_is_refused_after_a_crash_until_the_vehicle_is_reset():
    p = Parts(HOP)
    p.feed(sample(0, landed=True, crashed=True))
    assert p.vehicle.arm(p.now) == DENIED and p.vehicle.arm(p.now, force=True) == DENIED
    assert p.texts_with("crashed") and not p.vehicle.armed
    assert p.heartbeat().system_status == mav.MAV_STATE_EMERGENCY


def wp(x):
    return M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=x, y=0.0, z=1.0)


TAKEOFF, LAND = HOP[0], HOP[2]
INVALID_MISSIONS = {
    "no mission": [],
    "waypoint first": [wp(4.0), TAKEOFF, LAND],
    "land first": [LAND, TAKEOFF, wp(4.0), LAND],
    "no land": [TAKEOFF, wp(4.0)],
    "waypoint after the land": [TAKEOFF, LAND, wp(4.0)],
}


@pytest.mark.parametrize("why", INVALID_MISSIONS)
def test_arming_in_mission_mode_needs_a_mission_with_nav_takeoff_first_and_nav_land_last(why):
    p = Parts(INVALID_MISSIONS[why])
    p.ready()
    assert p.vehicle.set_mode(SUB_MISSION)
    assert p.vehicle.arm(p.now) == DENIED and not p.vehicle.armed
    assert p.texts_with("arming refused: " + M.validate_mission(INVALID_MISSIONS[why]))


@pytest.mark.parametrize("why", INVALID_MISSIONS)
def test_arming_in_hold_needs_no_mission_as_on_px4(why):
    p = Parts(INVALID_MISSIONS[why])
    p.ready()
    assert p.vehicle.arm(p.now) == ACCEPTED and p.vehicle.armed and p.vehicle.flight is None


@pytest.mark.parametrize("why", INVALID_MISSIONS)
def test_forced_arm_needs_no_valid_mission(why):
    p = Parts(INVALID_MISSIONS[why])
    p.ready()
    assert p.vehicle.arm(p.now, force=True) == ACCEPTED and p.vehicle.armed


def test_armed_in_hold_the_vehicle_waits_and_its_time_stands_still():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.arm(p.now) == ACCEPTED
    assert p.vehicle.sub_mode == SUB_LOITER and p.vehicle.flight is None
    for _ in range(3):
        p.feed(sample(0), dt_s=0.1)                     # the simulator re-sends its held state
    assert p.answers == []                              # never answered: simulated time does not move


def test_samples_are_not_answered_while_disarmed():
    p = Parts(HOP)
    for k in range(3):
        p.feed(sample(0), dt_s=0.1)
    assert p.answers == [] and p.ended == []


# -- disarming -------------------------------------------------------------------------
def test_disarm_on_the_ground_is_accepted():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.arm(p.now) == ACCEPTED
    assert p.vehicle.disarm() == ACCEPTED and not p.vehicle.armed
    assert not p.heartbeat().base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


def test_disarm_is_refused_in_the_air_unless_forced():
    p = armed_in_flight("takeoff")
    p.follow(100)                                       # 0.4 s into the climb: airborne
    assert not p.vehicle.sample.landed
    assert p.vehicle.disarm() == DENIED
    assert p.vehicle.armed and p.vehicle.flight is not None
    assert p.texts_with("disarm refused in the air")
    assert p.vehicle.disarm(force=True) == ACCEPTED
    assert not p.vehicle.armed and p.vehicle.flight is None
    (flight, number), = p.ended
    assert flight.outcome is Outcome.DISARMED and number == 1
    assert flight.controls == (0.0, 0.0, 0.0, 0.0)      # motors off


# -- modes -----------------------------------------------------------------------------
@pytest.mark.parametrize("sub", [sub for sub in SUB_NAMES if sub != SUB_RTL])   # RTL: only in the air
def test_each_mode_is_taken_on_the_ground(sub):
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.set_mode(sub)
    assert p.vehicle.sub_mode == sub
    assert p.heartbeat().custom_mode == 4 << 16 | sub << 24          # README: main << 16 | sub << 24, main 4 AUTO
    assert p.vehicle.flight is None and not p.vehicle.armed            # a mode alone flies nothing


@pytest.mark.parametrize("sub", [0, 1, 7, 8, 255])
def test_a_mode_not_among_the_readmes_is_refused_and_the_mode_kept(sub):
    p = Parts(HOP)
    p.ready()
    assert not p.vehicle.set_mode(sub)
    assert p.vehicle.sub_mode == SUB_LOITER


def test_arming_in_mission_mode_starts_the_mission():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.flight is None
    assert p.vehicle.arm(p.now) == ACCEPTED
    f = p.vehicle.flight
    assert f is not None and f.in_mission and p.vehicle.sub_mode == SUB_MISSION
    assert len(p.answers) == 1 and p.answers[0][0] == 0   # the held state is answered at once
    assert p.texts_with("flight 1 started")


def test_mission_start_starts_the_mission_of_an_armed_vehicle_in_hold():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.arm(p.now) == ACCEPTED and p.vehicle.flight is None
    assert p.vehicle.start_mission(0) == ACCEPTED
    assert p.vehicle.flight.in_mission and p.vehicle.sub_mode == SUB_MISSION


def test_mission_start_is_refused_disarmed_and_without_a_valid_mission():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.start_mission(0) == TEMPORARILY_REJECTED
    q = Parts([TAKEOFF, wp(4.0)])
    q.ready()
    assert q.vehicle.arm(q.now, force=True) == ACCEPTED
    assert q.vehicle.start_mission(0) == DENIED and q.vehicle.flight is None


def test_takeoff_climbs_straight_up_to_its_altitude_and_holds():
    p = Parts()
    p.ready()
    assert p.vehicle.takeoff(1.5) == TEMPORARILY_REJECTED             # disarmed
    assert p.vehicle.arm(p.now, force=True) == ACCEPTED
    assert p.vehicle.takeoff(1.5) == ACCEPTED
    assert p.vehicle.sub_mode == SUB_TAKEOFF and not p.vehicle.flight.in_mission
    p.follow(int(6.0 / (PERIOD_US * 1e-6)))            # 1.5 m at 0.5 m/s: 3 s, and some hovering
    ref = p.vehicle.flight.last_ref
    assert ref.pos_m == (START_ENU[0], START_ENU[1], 1.5) and ref.vel_m_s == (0.0, 0.0, 0.0)
    assert p.vehicle.takeoff(3.0) == TEMPORARILY_REJECTED             # already flying


def test_hold_in_flight_stops_at_the_current_reference():
    p = armed_in_flight("takeoff")
    p.follow(150)                                       # mid-climb
    here = p.vehicle.flight.last_ref.pos_m
    assert 0.0 < here[2] < 1.0
    assert p.vehicle.set_mode(SUB_LOITER)
    p.follow(500)
    ref = p.vehicle.flight.last_ref
    assert ref.pos_m == here and ref.vel_m_s == (0.0, 0.0, 0.0)
    assert p.vehicle.flight is not None and p.vehicle.armed


def test_land_in_flight_descends_at_mis_land_spd_and_disarms_on_touchdown():
    p = armed_in_flight("takeoff", MIS_LAND_SPD=0.3)
    p.follow(1000)                                      # hovering at 1 m
    assert p.vehicle.set_mode(SUB_LAND) and p.vehicle.sub_mode == SUB_LAND
    p.follow(500)                                       # 2 s later: past the 0.5 s ramp-in, 0.5 m down
    assert p.vehicle.flight.kind == "land"
    assert p.vehicle.flight.last_ref.vel_m_s[2] == pytest.approx(-0.3, abs=1e-6)
    p.follow_until(lambda: p.vehicle.flight is None)
    assert not p.vehicle.armed
    (flight, _), = p.ended
    assert flight.outcome is Outcome.LANDED_EARLY                     # a landing, not the mission's end


def test_mission_mode_in_flight_flies_the_mission_from_where_the_reference_is():
    p = armed_in_flight("takeoff")
    p.follow(1000)
    assert p.vehicle.set_mode(SUB_MISSION)
    assert p.vehicle.flight.in_mission and p.vehicle.sub_mode == SUB_MISSION
    p.follow_until(lambda: p.vehicle.flight is None)
    (flight, _), = p.ended
    assert flight.outcome is Outcome.COMPLETED


def test_a_mission_flown_to_its_land_item_completes_and_disarms():
    p = armed_in_flight("mission")
    p.follow_until(lambda: p.vehicle.flight is None)
    (flight, number), = p.ended
    assert flight.outcome is Outcome.COMPLETED and number == 1
    assert not p.vehicle.armed and p.vehicle.sub_mode == SUB_LOITER
    x, y, _ = flight.last_ref.pos_m
    assert (x, y) == (4.0, 0.0)                          # landed at the NAV_LAND item
    assert p.texts_with("flight 1 started")


# -- lockstep ----------------------------------------------------------------------------
def test_each_state_is_answered_once_a_repeat_gets_the_same_answer_an_older_one_none():
    p = armed_in_flight("takeoff")
    p.follow(10)
    assert [t for t, _ in p.answers] == [PERIOD_US * k for k in range(11)]
    last = p.answers[-1]
    p.feed(p.vehicle.sample)                            # our answer was lost: the same state again
    assert p.answers[-1] == last and len(p.answers) == 12
    p.feed(sample(PERIOD_US * 3, p.vehicle.flight.last_ref.pos_m, landed=False))   # an old one
    assert len(p.answers) == 12


# -- failsafes ------------------------------------------------------------------------
@pytest.mark.parametrize("timeout_s", [FS_SIM_TIMEOUT_S, 0.3])
def test_simulator_silent_for_fs_sim_timeout_cuts_the_motors_disarms_and_aborts(timeout_s):
    p = armed_in_flight("takeoff", FS_SIM_TIMEOUT=timeout_s)
    p.follow(100)
    p.tick(timeout_s * 0.9)
    assert p.vehicle.flight is not None and p.vehicle.armed            # not yet
    p.tick(timeout_s * 0.2)
    assert p.vehicle.flight is None and not p.vehicle.armed
    (flight, _), = p.ended
    assert flight.outcome is Outcome.SIM_LOST and flight.controls == (0.0, 0.0, 0.0, 0.0)
    assert any("simulator link lost" in t and s == mav.MAV_SEVERITY_CRITICAL for t, s in p.texts)
    summary = flight.summary()
    assert not summary["completed"] and math.isfinite(summary["iae"])   # finite indices up to the event


def test_simulator_silent_while_armed_on_the_ground_disarms():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.arm(p.now) == ACCEPTED
    p.tick(FS_SIM_TIMEOUT_S + 0.01)
    assert not p.vehicle.armed and p.ended == []


def test_crash_reported_by_the_simulator_disarms_and_marks_the_flight_crashed():
    p = armed_in_flight("mission")
    p.follow(200)
    ref = p.vehicle.flight.last_ref.pos_m
    p.feed(sample(p.vehicle.answered_us + PERIOD_US, ref, landed=True, crashed=True))
    assert p.vehicle.flight is None and not p.vehicle.armed
    (flight, _), = p.ended
    assert flight.outcome is Outcome.CRASHED and flight.summary()["crashed"]


def test_position_error_past_fs_pos_err_max_aborts_as_diverged():
    p = armed_in_flight("mission", FS_POS_ERR_MAX=0.5)
    p.follow(300)
    x, y, z = p.vehicle.flight.last_ref.pos_m
    p.feed(sample(p.vehicle.answered_us + PERIOD_US, (x + 0.6, y, z), landed=False))
    (flight, _), = p.ended
    assert flight.outcome is Outcome.DIVERGED_POSITION and flight.summary()["diverged"]
    assert not p.vehicle.armed


def test_flight_past_fs_time_max_aborts_as_diverged():
    p = armed_in_flight("takeoff", FS_TIME_MAX=2.0)
    p.follow(int(3.0 / (PERIOD_US * 1e-6)))
    (flight, _), = p.ended
    assert flight.outcome is Outcome.DIVERGED_TIME
    assert 2.0 < flight.rows[-1][0] <= 2.0 + PERIOD_US * 1e-6 + 1e-9


def fly_for(p: Parts, wall_s: float, dt_s: float = 0.05) -> None:
    """``wall_s`` of wall time in flight, the simulator answering every ``dt_s`` and the
    failsafes ticking between (as the shell's loop does)."""
    for _ in range(round(wall_s / dt_s)):
        p.follow(1, dt_s)
        p.tick(0.0)


def gcs_goes_silent(action: int) -> Parts:
    p = armed_in_flight("mission", FS_GCS_ACTION=action)
    p.vehicle.on_gcs_heard(p.now)
    p.follow(int(2.5 / (PERIOD_US * 1e-6)))            # on the waypoint leg
    assert p.vehicle.flight.kind != "land"
    fly_for(p, FS_GCS_TIMEOUT_S * 0.9)
    assert not p.texts_with("GCS link lost") and p.vehicle.flight is not None     # not yet
    fly_for(p, FS_GCS_TIMEOUT_S * 0.2)
    return p


def test_ground_station_silent_for_fs_gcs_timeout_with_action_0_continues_the_mission():
    p = gcs_goes_silent(0)
    assert p.texts_with("GCS link lost: mission continues")
    assert p.vehicle.sub_mode == SUB_MISSION and p.vehicle.flight.in_mission
    p.follow_until(lambda: p.vehicle.flight is None)
    assert p.ended[0][0].outcome is Outcome.COMPLETED


def test_ground_station_silent_for_fs_gcs_timeout_with_action_1_lands_where_it_is():
    p = gcs_goes_silent(1)
    assert p.texts_with("GCS link lost: landing")
    here = p.vehicle.flight.last_ref.pos_m
    assert p.vehicle.sub_mode == SUB_LAND
    p.follow(1)
    assert p.vehicle.flight.kind == "land"
    p.follow_until(lambda: p.vehicle.flight is None)
    flight = p.ended[0][0]
    assert flight.last_ref.pos_m[:2] == here[:2]          # straight down, not on to the mission's land item
    assert flight.outcome is Outcome.LANDED_EARLY and not p.vehicle.armed


def test_a_ground_station_heard_again_is_not_lost():
    p = armed_in_flight("mission", FS_GCS_ACTION=1)
    for _ in range(4):
        p.vehicle.on_gcs_heard(p.now)
        fly_for(p, FS_GCS_TIMEOUT_S * 0.6)
    assert not p.texts_with("GCS link lost") and p.vehicle.sub_mode == SUB_MISSION
    assert p.vehicle.flight is not None


# -- mission progress --------------------------------------------------------------------
def test_mission_progress_reports_each_item_reached_once_and_the_current_item():
    square = [TAKEOFF, wp(4.0), M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=4.0, y=1.0, z=1.0),
              M.Item(M.DO_CHANGE_SPEED, M.FRAME_MISSION, param2=0.5),
              M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=3.0, y=1.0, z=1.0),
              M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=3.0, y=1.0)]
    p = armed_in_flight("mission", items=square)
    currents = [p.missions.current]

    def watch():
        if p.missions.current != currents[-1]:
            currents.append(p.missions.current)
        return p.vehicle.flight is None
    p.follow_until(watch)
    assert p.ended[0][0].outcome is Outcome.COMPLETED
    assert currents == sorted(set(currents)) and currents[0] == 0 and currents[-1] == 5   # on to the land item
    assert p.reached == sorted(set(p.reached)) and p.reached[-1] == 5   # the NAV_LAND too, on touchdown (PX4)
    assert {0, 1, 2, 4} <= set(p.reached)                                 # every nav item before the land
    sent_current = [m.seq for m in p.sent if m.get_type() == "MISSION_CURRENT"]
    assert sent_current == currents[1:] + [5]   # each change published at once, and the completion at touchdown


def test_arming_in_mission_mode_starts_at_the_current_item():
    items = [TAKEOFF, wp(4.0), M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=4.0, y=1.0, z=1.0), LAND]
    p = Parts(items)
    p.ready()
    assert p.missions.set_current(2)
    assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.arm(p.now) == ACCEPTED
    p.follow(1)
    assert p.vehicle.flight.seq == 2 and p.missions.current == 2


# -- reset -----------------------------------------------------------------------------
def test_reset_is_refused_while_armed():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.arm(p.now) == ACCEPTED
    assert p.vehicle.request_reset(p.now, object()) == TEMPORARILY_REJECTED
    assert p.resets == 0


def test_reset_when_disarmed_is_acknowledged_once_the_simulator_is_back_at_t0_keeping_mission_and_parameters():
    p = Parts(HOP, MIS_CRUISE_SPD=0.75)
    p.ready()
    src = type("Src", (), {"get_srcSystem": lambda self: 245, "get_srcComponent": lambda self: 190})()
    assert p.vehicle.request_reset(p.now, src) is None                # acknowledged later
    assert p.resets == 1 and not [m for m in p.sent if m.get_type() == "COMMAND_ACK"]
    p.vehicle.on_sim_reset_ack(ACCEPTED)
    p.feed(sample(0), dt_s=0.01)
    ack, = [m for m in p.sent if m.get_type() == "COMMAND_ACK"]
    assert (ack.command, ack.result) == (mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, ACCEPTED)
    assert (ack.target_system, ack.target_component) == (245, 190)
    assert p.missions.items == HOP and p.store.values["MIS_CRUISE_SPD"] == 0.75
    assert p.vehicle.arm(p.now) == ACCEPTED


def test_a_reset_the_simulator_never_answers_is_still_acknowledged():
    p = Parts(HOP)
    p.ready()
    src = type("Src", (), {"get_srcSystem": lambda self: 245, "get_srcComponent": lambda self: 190})()
    assert p.vehicle.request_reset(p.now, src) is None
    p.tick(10.0)
    ack, = [m for m in p.sent if m.get_type() == "COMMAND_ACK"]
    assert ack.result == mav.MAV_RESULT_FAILED


# -- the same bits as the harness -------------------------------------------------------
def test_a_mission_flown_through_the_state_machine_logs_the_harness_bits():
    from harness.closed_loop import fly_mission
    from sitl import telemetry
    from sitl.world import SimVehicle

    p = Parts(HOP)
    sim = SimVehicle(VEHICLE, start_position_m=START_ENU)
    rng = telemetry.noise_generator(sim)
    p.feed(telemetry.sample(sim, 0, rng))
    assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.arm(p.now) == ACCEPTED
    while p.vehicle.flight is not None:               # the simulator's side of the lockstep, in process
        t_us, controls = p.answers[-1]
        sim.advance(telemetry.rotor_command(sim, controls), PERIOD_US * 1e-6)
        p.feed(telemetry.sample(sim, t_us + PERIOD_US, rng))
    (flight, _), = p.ended
    assert flight.outcome is Outcome.COMPLETED
    reference = fly_mission(VEHICLE, VEHICLE, Parts(HOP).store, HOP, HOME, start_position_m=START_ENU)
    assert np.array_equal(np.array(flight.rows), np.array(reference.rows))


def test_states_that_do_not_move_time_on_count_as_a_lost_simulator():
    """GIVEN a flight WHEN the simulator keeps sending, but an old instant (the t = 0 state of
    a reset someone else asked for) THEN FS_SIM_TIMEOUT runs out as if it were silent."""
    p = armed_in_flight("takeoff", FS_SIM_TIMEOUT=0.5)
    p.follow(100)
    for _ in range(12):                       # 0.6 s of wall time, a state every 50 ms, all at t = 0
        p.feed(sample(0, (3.0, 0.0, 0.0)), 0.05)
        p.tick(0.0)
    assert p.vehicle.flight is None and not p.vehicle.armed
    (flight, _), = p.ended
    assert flight.outcome is Outcome.SIM_LOST


def test_the_hot_path_answers_as_on_sample_does_and_leaves_it_what_it_cannot_answer():
    """GIVEN the same mission flown twice WHEN one flight is fed VehicleSamples (on_sample) and
    the other the simulator's own frames read as the FC's loop reads them (quadlib.wire's
    FcEnd.parse, then on_state, else on_sample) THEN both answer the same commands at the same
    stamps, log the harness bits, most steps take the hot path, the sample it holds is the
    one on_sample would hold, and a state it turns down (a repeat, a landed state that
    changed) leaves everything as it was."""
    from harness.closed_loop import fly_mission
    from quadlib import simlink, wire
    from sitl import telemetry
    from sitl.world import SimVehicle

    def fly(hot: bool):
        p = Parts(HOP)
        sim = SimVehicle(VEHICLE, start_position_m=START_ENU)
        rng = telemetry.noise_generator(sim)
        codec, end = simlink.new_mavlink(1, 1), wire.FcEnd(simlink.new_mavlink(1, 1))
        taken, turned_down = [], []

        def feed(s):
            p.now += 0.001                               # the wall clock moves: last_sim_s must follow
            if not hot:
                return p.feed(s)
            found, stamp = end.parse(simlink.encode_sample(codec, s))
            assert found == 1 and end.sample(stamp) == s
            v = p.vehicle
            before = (v.answered_us, v.answer, v.last_sim_s, len(p.answers), len(p.published), len(p.texts))
            if v.on_state(stamp, end.state, p.now):
                taken.append(stamp)
                assert v.last_sim_s == p.now
                if len(taken) == 200:                    # the frame buffer reused before the sample is asked for
                    other = s._replace(time_usec=stamp + 7, pos_ned_m=(9.0, 9.0, -9.0), rates_frd_rad_s=(1.0, 2.0, 3.0))
                    assert end.parse(simlink.encode_sample(codec, other))[0] == 1
                if len(taken) % 100 == 0:
                    assert v.sample == s
            else:
                turned_down.append(before == (v.answered_us, v.answer, v.last_sim_s, len(p.answers),
                                              len(p.published), len(p.texts)))
                p.vehicle.on_sample(end.sample(stamp), p.now)
        feed(telemetry.sample(sim, 0, rng))
        assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.arm(p.now) == ACCEPTED
        while p.vehicle.flight is not None:
            t_us, controls = p.answers[-1]
            if hot and t_us == 100 * PERIOD_US:          # a repeat: answered again, the same bits
                feed(telemetry.sample(sim, t_us, rng))
                assert p.answers[-1] == p.answers[-2]
            sim.advance(telemetry.rotor_command(sim, controls), PERIOD_US * 1e-6)
            feed(telemetry.sample(sim, t_us + PERIOD_US, rng))
        (flight, _), = p.ended
        return p, flight, taken, turned_down

    plain, plain_flight, _, _ = fly(hot=False)
    hot, hot_flight, taken, turned_down = fly(hot=True)
    assert hot_flight.outcome is plain_flight.outcome is Outcome.COMPLETED
    repeat = [k for k in range(1, len(hot.answers)) if hot.answers[k] == hot.answers[k - 1]]
    assert len(repeat) == 1 and hot.answers[:repeat[0]] + hot.answers[repeat[0] + 1:] == plain.answers
    assert np.array_equal(np.array(hot_flight.rows), np.array(plain_flight.rows))
    reference = fly_mission(VEHICLE, VEHICLE, Parts(HOP).store, HOP, HOME, start_position_m=START_ENU)
    assert np.array_equal(np.array(hot_flight.rows), np.array(reference.rows))
    steps = len(hot_flight.rows)
    assert len(taken) > 0.95 * steps and all(turned_down) and len(turned_down) >= 4   # ground, lift-off, repeat, touchdown


@pytest.mark.parametrize("case", ["crash", "reset pending", "plain flight", "no flight"])
def test_the_hot_path_turns_down_what_on_sample_must_see(case):
    """GIVEN a flight in its climb (or none) WHEN a state comes that on_state must not answer
    alone — a crash, one during a reset, one for a flight on the readable path, one with no
    flight — THEN it returns False having changed nothing, and on_sample then does what it
    always did (a crash ends the flight CRASHED)."""
    from quadlib import simlink, wire

    p = armed_in_flight("takeoff") if case != "no flight" else Parts(HOP)
    if case == "no flight":
        p.ready()
    else:
        p.follow(100)
    v = p.vehicle
    if case == "reset pending":
        v.pending_reset = object()
    if case == "plain flight":
        v.flight._compiled = False
    s = sample(max(v.answered_us, 0) + PERIOD_US, (3.0, 0.0, 0.5), landed=False, crashed=(case == "crash"))
    end = wire.FcEnd(simlink.new_mavlink(1, 1))
    found, stamp = end.parse(simlink.encode_sample(simlink.new_mavlink(1, 1), s))
    assert found == 1 and end.sample(stamp).crashed is (case == "crash")   # (its floats now float32)
    before = (v.answered_us, v.answer, v.last_sim_s, v.sample, len(p.answers), len(p.published), v.flight)
    assert v.on_state(stamp, end.state, p.now + 0.5) is False
    assert before == (v.answered_us, v.answer, v.last_sim_s, v.sample, len(p.answers), len(p.published), v.flight)
    if case == "crash":
        flight = v.flight
        v.on_sample(end.sample(stamp), p.now + 0.5)
        assert v.flight is None and flight.outcome is Outcome.CRASHED


@pytest.mark.parametrize("served", [False, True], ids=["one call", "compiled loop"])
@pytest.mark.parametrize("items, events", [(HOP, False), ("figure8", False), (HOP, True)],
                         ids=["hop", "figure-8", "hop, then goto, change of speed, RTL"])
def test_the_one_call_answer_sends_the_bits_the_readable_loop_sends(items, events, served):
    """GIVEN a mission flown twice with the FC's frames (quadlib.wire.FcEnd) WHEN one flight
    answers each state through on_sample and the other as fc.autopilot's loop does (on_frame:
    the whole answer in one compiled call on a leg with a compiled fill, fc.lockstep.answer_leg;
    else on_state, else on_sample; ``served``: first the compiled loop, VehicleStateMachine.serve,
    over a real socket, one state at a time, what it leaves going that way) — and, with
    ``events``, is sent elsewhere mid-flight (a goto, a change of speed that replans the goto
    because it is one, RTL) THEN both send the same datagrams byte for byte (commands and
    MAVLink sequence numbers), log the harness's rows (without events), know the same leg
    kind at every step, the one call answers the legs' steps, a state sent again gets the
    same answer again, and the sample and mission progress are what on_sample leaves."""
    import socket

    from quadlib import udp
    from quadlib.spin import block_in_recv
    from gcs import missionfile
    from harness.closed_loop import fly_mission
    from quadlib import simlink, wire
    from sitl import telemetry
    from sitl.world import SimVehicle
    from tests.paths import FIGURE8

    if items == "figure8":
        m = missionfile.load(FIGURE8)
        items, home, start = m.items, m.home, (*m.start_m, 0.0)
    else:
        home, start = HOME, START_ENU

    def fly(loop: bool):
        p = Parts(items)
        sim = SimVehicle(VEHICLE, start_position_m=start)
        rng = telemetry.noise_generator(sim)
        codec, end = simlink.new_mavlink(1, 1), wire.FcEnd(simlink.new_mavlink(1, mav.MAV_COMP_ID_AUTOPILOT1))
        p.vehicle._encode = end.controls                 # the autopilot's: real frames, counted sequence numbers
        fused, kinds = [], []

        def feed(s):
            p.now += 0.001
            v = p.vehicle
            if not loop:
                return v.on_sample(s, p.now)
            data = simlink.encode_sample(codec, s)
            if served:
                simulator.sendto(data, fc_sock.getsockname())
                r = v.serve(end, fc_sock.fileno(), buffers, sim_addr, 0.0)   # one state, then due
                while r is not None and r[0] == udp.FULL:                    # the log grown: again
                    r = v.serve(end, fc_sock.fileno(), buffers, sim_addr, 0.0)
                if r is None:
                    data = fc_sock.recv(65536)
                elif r[0] == udp.LEFT:
                    data = buffers[0][:r[1]].tobytes()
                else:
                    assert r[0] in (udp.DUE, udp.TAIL), r
                    fused.append(v.answered_us)
                    if r[0] == udp.DUE:            # answered and sent, on the socket
                        p.answers.append(simulator.recv(65536))
                    return
            found, stamp, answered = v.on_frame(data, end, p.now)
            assert found == 1 and stamp == s.time_usec
            if answered:
                fused.append(stamp)
                assert v.last_sim_s == p.now and v.answered_us == stamp
                if len(fused) % 97 == 0:
                    assert v.sample == s
            elif not v.on_state(stamp, end.state, p.now):
                v.on_sample(end.sample(stamp), p.now)
        feed(telemetry.sample(sim, 0, rng))
        assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.arm(p.now) == ACCEPTED
        while p.vehicle.flight is not None:
            t_us = p.vehicle.answered_us
            controls = p.vehicle.flight.controls
            kinds.append(p.vehicle.flight.kind)
            if events and len(kinds) == 400:
                assert p.vehicle.goto((6.0, 2.0, 1.5)) == ACCEPTED
            if events and len(kinds) == 900:
                assert p.vehicle.flight.kind == "goto" and p.vehicle.change_speed(1.0) == ACCEPTED
            if events and len(kinds) == 1600:
                assert p.vehicle.set_mode(SUB_RTL)
            sim.advance(telemetry.rotor_command(sim, controls), PERIOD_US * 1e-6)
            s = telemetry.sample(sim, t_us + PERIOD_US, rng)
            feed(s)
            if len(kinds) % 300 == 150 and p.vehicle.flight is not None:
                feed(s)                                   # the simulator sent it again: the same answer again
        (flight, _), = p.ended
        return p, flight, fused, kinds

    simulator, fc_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM), socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for sock in (simulator, fc_sock):
        sock.bind(("127.0.0.1", 0))
    block_in_recv(fc_sock, 0.5)
    sim_addr = udp.sockaddr(*simulator.getsockname())
    buffers = (np.zeros(65536, np.uint8), np.zeros(16, np.uint8), np.zeros(1, np.uint32), np.zeros(2, np.int64),
               np.zeros(15))

    plain, plain_flight, _, plain_kinds = fly(loop=False)
    fast, fast_flight, fused, fast_kinds = fly(loop=True)
    assert fast_flight.outcome is plain_flight.outcome
    assert fast.answers == plain.answers and all(isinstance(a, bytes) for a in fast.answers)
    assert np.array_equal(np.array(fast_flight.rows), np.array(plain_flight.rows))
    assert fast_kinds == plain_kinds
    if events:
        assert {"goto", "rtl", "land"} <= set(fast_kinds)
    else:
        assert fast_flight.outcome is Outcome.COMPLETED
        reference = fly_mission(VEHICLE, VEHICLE, Parts(items).store, items, home, start_position_m=start)
        assert np.array_equal(np.array(fast_flight.rows), np.array(reference.rows))
    assert fast.reached == plain.reached and fast.published == plain.published
    steps = len(fast_flight.rows)   # the path legs' share of them: the hop's 1 m, the figure-8's two thirds
    assert len(fused) > (0.2 if items is HOP else 0.6) * steps, (len(fused), steps)
