"""GIVEN the FC's sans-I/O parts (tests/fc/fc_parts.py) and a follower simulator WHEN a ground
station uses the modes and commands a PX4 user expects — arm without a mission, takeoff,
RTL, DO_REPOSITION, DO_CHANGE_SPEED, DO_ORBIT, OFFBOARD setpoints — THEN the vehicle does
what PX4 does, every number checked against a hand computation of the executor's profiles
(quintic takeoff over Δz / MIS_TAKEOFF_SPD, raised-cosine path ramps at MIS_ACCEL, landing at
MIS_LAND_SPD), and every hostile field is refused with a STATUSTEXT reason."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from fc.authority import is_write
from fc.flight import Outcome
from quadlib import mission as M
from quadlib import modes
from tests.fc.fc_parts import HOME, PERIOD_US, Parts, command, sample, wire
from tests.fc.test_authority import A, B, arm_cmd, arrive, gate, sender

ACCEPTED, DENIED, UNSUPPORTED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED, mav.MAV_RESULT_UNSUPPORTED
TEMPORARILY_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
ARM, TAKEOFF, RTL = mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH
REPOSITION, SPEED, SET_MODE = mav.MAV_CMD_DO_REPOSITION, mav.MAV_CMD_DO_CHANGE_SPEED, mav.MAV_CMD_DO_SET_MODE
CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
INT32_MAX = 2 ** 31 - 1
NAN = math.nan
POSITION_MASK = 0b1001_1111_1000       # MAVSDK's set_position_ned: velocity, acceleration, yaw rate ignored
VELOCITY_MASK = 0b1001_1100_0111       # MAVSDK's set_velocity_ned: position, acceleration, yaw rate ignored


def ramp_time(length_m, speed_m_s=1.0, accel_m_s2=1.0):
    """Duration of a path of ``length_m`` on the executor's raised-cosine ramp (by hand:
    v = min(speed, √(2aL/π)), Ta = πv/2a, T = 2Ta + (L − vTa)/v)."""
    v = min(speed_m_s, math.sqrt(2 * accel_m_s2 * length_m / math.pi))
    ta = math.pi * v / (2 * accel_m_s2)
    return 2 * ta + (length_m - v * ta) / v


def land_time(height_m, speed_m_s=0.4, accel_m_s2=1.0):
    """Descent of ``height_m`` at MIS_LAND_SPD after its raised-cosine ramp in."""
    ta = math.pi * speed_m_s / (2 * accel_m_s2)
    return ta + (height_m - speed_m_s * ta / 2) / speed_m_s


def mode(p) -> int:
    return p.heartbeat().custom_mode


def flying(height_m=1.0, **params) -> Parts:
    """Armed without a mission, taken off to ``height_m`` above home, holding (AUTO.LOITER)."""
    p = Parts([], **params)
    p.ready()
    assert p.arm() == ACCEPTED
    assert p.command(TAKEOFF, 0, 0, 0, NAN, NAN, NAN, HOME.alt_m + height_m) == ACCEPTED
    p.follow_until(lambda: mode(p) == modes.auto(modes.SUB_LOITER))
    return p


def until_hold(p):
    """Fly the plan just set (its first step) until it holds."""
    p.follow(1)
    p.follow_until(lambda: p.vehicle.flight.kind == "hold")


def here(p):
    return p.vehicle.flight.last_ref.pos_m


def idle(p, seconds, step_s=0.5):
    """Armed on the ground: the simulator keeps sending its held state, the clock ticks."""
    for _ in range(round(seconds / step_s)):
        p.feed(sample(0), dt_s=step_s)
        p.tick(0.0)


# -- arming and takeoff -------------------------------------------------------------------
def test_arming_without_a_mission_is_accepted_and_flies_nothing():
    p = Parts([])
    p.ready()
    assert p.arm() == ACCEPTED and p.vehicle.armed and p.vehicle.flight is None
    assert mode(p) == modes.auto(modes.SUB_LOITER)


def test_mission_start_without_a_mission_is_denied_with_the_reason():
    p = Parts([])
    p.ready()
    assert p.arm() == ACCEPTED
    assert p.command(mav.MAV_CMD_MISSION_START) == DENIED
    assert p.texts_with("mission start refused: no mission")


@pytest.mark.parametrize("alt_param", [None, 4.0])
def test_takeoff_without_an_altitude_climbs_to_mis_takeoff_alt_then_holds_in_loiter(alt_param):
    params = {} if alt_param is None else {"MIS_TAKEOFF_ALT": alt_param}
    height = 2.5 if alt_param is None else alt_param          # PX4's default MIS_TAKEOFF_ALT: 2.5 m
    p = Parts([], **params)
    p.ready()
    assert p.arm() == ACCEPTED
    assert p.command(TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN) == ACCEPTED
    climb_s = height / 0.5                                     # Δz / MIS_TAKEOFF_SPD
    p.follow(int((climb_s - 0.1) * 1e6 / PERIOD_US))
    assert mode(p) == modes.auto(modes.SUB_TAKEOFF)
    p.follow(int(0.2 * 1e6 / PERIOD_US))
    assert mode(p) == modes.auto(modes.SUB_LOITER)            # at the altitude: AUTO.LOITER, as PX4
    assert here(p) == pytest.approx((3.0, 0.0, height), abs=1e-12)
    p.follow(500)                                              # and it holds there
    assert here(p) == pytest.approx((3.0, 0.0, height), abs=1e-12) and p.vehicle.armed


# -- auto-disarm --------------------------------------------------------------------------
def test_armed_on_the_ground_without_taking_off_disarms_after_com_disarm_prflt():
    p = Parts([])
    p.ready()
    assert p.arm() == ACCEPTED
    idle(p, 9.5)
    assert p.vehicle.armed
    idle(p, 1.0)
    assert not p.vehicle.armed
    assert p.texts_with("disarmed: armed 10 s without taking off (COM_DISARM_PRFLT)")
    assert p.ended == [] and p.vehicle.flights_flown == 0     # nothing was flown: no flight, no log
    assert not p.heartbeat().base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


@pytest.mark.parametrize("value", [0.0, -1.0])
def test_com_disarm_prflt_zero_or_negative_never_disarms(value):
    p = Parts([], COM_DISARM_PRFLT=value)
    p.ready()
    assert p.arm() == ACCEPTED
    idle(p, 60.0)
    assert p.vehicle.armed


def test_com_disarm_prflt_does_not_disarm_a_vehicle_in_the_air():
    p = flying(1.0, COM_DISARM_PRFLT=2.0)
    for _ in range(10):
        p.follow(250, dt_s=0.004)                            # 10 s of wall and simulated time
        p.tick(0.0)
    assert p.vehicle.armed and p.vehicle.flight is not None


def test_a_flight_that_never_leaves_the_ground_ends_auto_disarmed_with_its_log():
    p = Parts([], COM_DISARM_PRFLT=1.0)
    p.ready()
    assert p.arm() == ACCEPTED
    ground = wire(mav.MAVLink(None).set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED,
                                                                           POSITION_MASK, 0, 3, 0, 0, 0, 0, 0, 0,
                                                                           0, 0, 0))
    p.send(ground)                                             # offboard to where it stands: it stays down
    assert p.command(SET_MODE, CUSTOM, modes.MAIN_OFFBOARD, 0) == ACCEPTED
    for _ in range(30):
        p.send(ground)
        p.follow(10, dt_s=0.005)
        p.tick(0.0)
    assert not p.vehicle.armed
    (flight, number), = p.ended
    assert flight.outcome is Outcome.AUTO_DISARMED and number == 1 and not flight.airborne


# -- RTL --------------------------------------------------------------------------------
def test_rtl_climbs_to_rtl_return_alt_flies_home_level_lands_and_disarms():
    p = flying(1.0)                                            # holding at (3, 0, 1), home is (0, 0, 0)
    t0 = p.vehicle.answered_us
    assert p.command(RTL) == ACCEPTED and mode(p) == modes.auto(modes.SUB_RTL)
    track = []
    while p.vehicle.flight is not None:
        track.append(here(p))
        p.follow(1)
    rtl_s = (p.vehicle.answered_us - t0) * 1e-6
    # by hand: climb 4 m at 0.5 m/s (8 s), 3 m level at 1 m/s (ramp_time), 5 m down at 0.4 m/s
    assert rtl_s == pytest.approx(8.0 + ramp_time(3.0) + land_time(5.0), abs=0.01)
    assert max(z for _, _, z in track) == pytest.approx(5.0, abs=1e-12)             # RTL_RETURN_ALT
    assert all(z == pytest.approx(5.0, abs=1e-9) for x, _, z in track if 1e-9 < x < 3.0 - 1e-9)   # level
    assert p.vehicle.sample.pos_ned_m == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)  # home, on the ground
    (flight, _), = p.ended
    assert flight.outcome is Outcome.LANDED_EARLY and not p.vehicle.armed


def test_rtl_above_rtl_return_alt_flies_home_at_its_height():
    p = flying(7.0)
    assert p.command(RTL) == ACCEPTED
    p.follow_until(lambda: p.vehicle.flight.kind == "land")
    assert here(p) == pytest.approx((0.0, 0.0, 7.0), abs=1e-6)


def test_rtl_on_the_ground_is_denied_with_the_reason():
    p = Parts([])
    p.ready()
    assert p.arm() == ACCEPTED
    assert p.command(RTL) == DENIED and p.texts_with("RTL refused: the vehicle is not flying")
    assert p.command(SET_MODE, CUSTOM, modes.MAIN_AUTO, modes.SUB_RTL) == DENIED


def test_rtl_by_set_mode_in_flight_returns():
    p = flying(1.0)
    assert p.command(SET_MODE, CUSTOM, modes.MAIN_AUTO, modes.SUB_RTL) == ACCEPTED
    p.follow_until(lambda: p.vehicle.flight is None)
    assert p.vehicle.sample.pos_ned_m == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


# -- DO_REPOSITION (goto) -----------------------------------------------------------------
def reposition_int(p, frame, lat_e7, lon_e7, z, speed=-1.0):
    msg = wire(mav.MAVLink(None).command_int_encode(1, 1, frame, REPOSITION, 0, 0, speed, 1, 0, NAN,
                                                     lat_e7, lon_e7, z))
    ack, = [m for m in p.send(msg) if m.get_type() == "COMMAND_ACK"]
    return ack.result


def test_reposition_by_command_int_flies_to_the_point_and_holds_in_loiter():
    p = flying(1.0)
    lat, lon = HOME.to_global(10.0, 5.0)
    t0 = p.vehicle.answered_us
    assert reposition_int(p, mav.MAV_FRAME_GLOBAL_INT, round(lat * 1e7), round(lon * 1e7), HOME.alt_m + 3.0) == ACCEPTED
    assert mode(p) == modes.auto(modes.SUB_LOITER)
    until_hold(p)
    # degE7 rounding: at most 0.5e-7° ≈ 6 mm on each axis
    assert here(p) == pytest.approx((10.0, 5.0, 3.0), abs=0.01)
    length = math.dist((3.0, 0.0, 1.0), here(p))
    assert (p.vehicle.answered_us - t0) * 1e-6 == pytest.approx(ramp_time(length), abs=0.01)
    p.follow(500)
    assert here(p) == pytest.approx((10.0, 5.0, 3.0), abs=0.01) and p.vehicle.armed


def test_reposition_by_command_long_with_nan_latitude_and_longitude_keeps_the_horizontal_position():
    p = flying(1.0)
    assert p.command(REPOSITION, -1, 1, 0, NAN, NAN, NAN, HOME.alt_m + 2.0) == ACCEPTED
    until_hold(p)
    assert here(p) == pytest.approx((3.0, 0.0, 2.0), abs=1e-9)


def test_reposition_relative_frame_int32_max_and_param1_speed():
    p = flying(1.0)
    t0 = p.vehicle.answered_us
    assert reposition_int(p, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, INT32_MAX, INT32_MAX, 9.0, speed=2.0) == ACCEPTED
    until_hold(p)
    assert here(p) == pytest.approx((3.0, 0.0, 9.0), abs=1e-9)
    assert (p.vehicle.answered_us - t0) * 1e-6 == pytest.approx(ramp_time(8.0, speed_m_s=2.0), abs=0.01)


HOSTILE_REPOSITIONS = {
    "latitude past 90": (mav.MAV_FRAME_GLOBAL_INT, 91 * 10 ** 7, 0, 103.0, -1.0, "latitude"),
    "longitude past 180": (mav.MAV_FRAME_GLOBAL_INT, 0, -181 * 10 ** 7, 103.0, -1.0, "longitude"),
    "far from home": (mav.MAV_FRAME_GLOBAL_INT, round(HOME.lat_deg * 1e7) + 10 ** 6, round(HOME.lon_deg * 1e7),
                      103.0, -1.0, "from home"),
    "below home": (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, INT32_MAX, INT32_MAX, -3.0, -1.0, "above home"),
    "infinite altitude": (mav.MAV_FRAME_GLOBAL_INT, INT32_MAX, INT32_MAX, math.inf, -1.0, "not finite"),
    "a local frame": (mav.MAV_FRAME_LOCAL_NED, 0, 0, 1.0, -1.0, "not a global frame"),
    "too fast": (mav.MAV_FRAME_GLOBAL_INT, INT32_MAX, INT32_MAX, NAN, 50.0, "speed"),
    "NaN speed is fine but negative is not": (mav.MAV_FRAME_GLOBAL_INT, INT32_MAX, INT32_MAX, NAN, -2.0, "speed"),
}


@pytest.mark.parametrize("why", HOSTILE_REPOSITIONS)
def test_a_hostile_reposition_is_denied_with_the_reason_and_the_vehicle_holds(why):
    p = flying(1.0)
    frame, x, y, z, speed, words = HOSTILE_REPOSITIONS[why]
    assert reposition_int(p, frame, x, y, z, speed) == DENIED
    assert any("DO_REPOSITION" in t and words in t for t, _ in p.texts)
    p.follow(250)
    assert here(p) == pytest.approx((3.0, 0.0, 1.0), abs=1e-12)


def test_reposition_on_the_ground_is_denied_with_the_reason():
    p = Parts([])
    p.ready()
    assert p.arm() == ACCEPTED
    assert p.command(REPOSITION, -1, 1, 0, NAN, NAN, NAN, HOME.alt_m + 2.0) == DENIED
    assert p.texts_with("goto refused: the vehicle is not flying")


# -- DO_CHANGE_SPEED ----------------------------------------------------------------------
LONG_HOP = [M.Item(M.NAV_TAKEOFF, M.FRAME_LOCAL_ENU, z=1.0),
            M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=13.0, y=0.0, z=1.0),
            M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=13.0, y=0.0, z=0.0)]


def test_change_speed_in_a_mission_flies_the_rest_of_it_at_that_speed():
    p = Parts(LONG_HOP)
    p.ready()
    assert p.vehicle.set_mode(modes.SUB_MISSION) and p.arm() == ACCEPTED
    p.follow_until(lambda: p.vehicle.flight.kind == "path")   # the climb is over, the 10 m leg begins
    assert p.command(SPEED, 1, 2.0, -1) == ACCEPTED
    t0, top = p.vehicle.answered_us, 0.0
    while p.vehicle.flight.kind != "land":
        top = max(top, abs(p.vehicle.flight.last_ref.vel_m_s[0]))
        p.follow(1)
    assert top == pytest.approx(2.0, abs=1e-9)
    assert (p.vehicle.answered_us - t0) * 1e-6 == pytest.approx(ramp_time(10.0, speed_m_s=2.0), abs=0.01)
    assert p.vehicle.flight.in_mission and mode(p) == modes.AUTO_MISSION


def test_change_speed_then_a_goto_flies_at_it():
    p = flying(1.0)
    assert p.command(SPEED, 0, 0.5) == ACCEPTED
    t0 = p.vehicle.answered_us
    assert p.command(REPOSITION, -1, 1, 0, NAN, NAN, NAN, HOME.alt_m + 5.0) == ACCEPTED
    until_hold(p)
    assert (p.vehicle.answered_us - t0) * 1e-6 == pytest.approx(ramp_time(4.0, speed_m_s=0.5), abs=0.01)


@pytest.mark.parametrize("params", [(1, 0.0), (1, -5.0), (1, 11.0), (1, NAN), (1, math.inf), (2, 1.0), (NAN, 1.0)])
def test_a_hostile_change_speed_is_denied_with_the_reason(params):
    p = flying(1.0)
    assert p.command(SPEED, *params) == DENIED
    assert p.texts_with("DO_CHANGE_SPEED")
    assert p.vehicle.speeds().cruise_m_s == pytest.approx(1.0)


# -- orbit and the rest -------------------------------------------------------------------
def test_orbit_is_refused_unsupported_with_the_reason():
    p = flying(1.0)
    assert p.command(mav.MAV_CMD_DO_ORBIT, 5.0, 1.0, 0, NAN, NAN, NAN, NAN) == UNSUPPORTED
    assert p.texts_with("DO_ORBIT is not supported")


def test_a_mode_not_flown_is_denied_with_the_reason():
    p = flying(1.0)
    assert p.command(SET_MODE, CUSTOM, 3, 0) == DENIED                # POSCTL
    assert p.texts_with("mode main 3, sub 0 refused")


# -- offboard -----------------------------------------------------------------------------
def setpoint_msg(mask, x=0.0, y=0.0, z=0.0, vx=0.0, vy=0.0, vz=0.0, frame=mav.MAV_FRAME_LOCAL_NED):
    return wire(mav.MAVLink(None).set_position_target_local_ned_encode(0, 1, 1, frame, mask, x, y, z, vx, vy, vz,
                                                                         0, 0, 0, 0, 0))


def stream(p, msg, seconds, every_s=0.05):
    """Send ``msg`` every ``every_s`` of wall time while the follower flies in real time."""
    steps = round(every_s * 1e6 / PERIOD_US)
    for _ in range(math.ceil(seconds * 1e6 / (steps * PERIOD_US))):
        p.send(msg)
        p.follow(steps, dt_s=PERIOD_US * 1e-6)
        p.tick(0.0)


def test_offboard_is_refused_without_setpoints_streaming():
    p = flying(1.0)
    assert p.command(SET_MODE, CUSTOM, modes.MAIN_OFFBOARD, 0) == DENIED
    assert p.texts_with("OFFBOARD refused: no setpoint in the last 0.5 s")
    p.send(setpoint_msg(POSITION_MASK, 0, 3, -1))
    p.follow(150, dt_s=PERIOD_US * 1e-6)                      # 0.6 s later: stale
    assert p.command(SET_MODE, CUSTOM, modes.MAIN_OFFBOARD, 0) == DENIED
    assert mode(p) == modes.auto(modes.SUB_LOITER)


def test_offboard_position_setpoints_are_flown_to_and_held():
    p = flying(1.0)
    corner = setpoint_msg(POSITION_MASK, 4.0, 3.0, -2.0)          # NED: 4 m North, 3 m East, 2 m up
    p.send(corner)
    assert p.command(SET_MODE, CUSTOM, modes.MAIN_OFFBOARD, 0) == ACCEPTED and mode(p) == modes.OFFBOARD
    length = math.dist((3.0, 0.0, 1.0), (3.0, 4.0, 2.0))
    stream(p, corner, ramp_time(length) + 0.2)
    assert here(p) == pytest.approx((3.0, 4.0, 2.0), abs=1e-9) and p.vehicle.flight.kind == "hold"
    assert mode(p) == modes.OFFBOARD


def test_offboard_velocity_setpoint_ramps_at_mis_accel_and_integrates():
    p = flying(1.0)
    north = setpoint_msg(VELOCITY_MASK, vx=1.0)
    p.send(north)
    assert p.command(SET_MODE, CUSTOM, modes.MAIN_OFFBOARD, 0) == ACCEPTED
    t0 = p.vehicle.answered_us
    stream(p, north, 3.0)
    t = (p.vehicle.answered_us - t0) * 1e-6
    # by hand: 1 m/s reached after 1 s at 1 m/s² (0.5 m), then 1 m/s; a step of lag at most
    assert here(p)[1] == pytest.approx(0.5 + (t - 1.0), abs=PERIOD_US * 1e-6)
    assert here(p)[0] == 3.0 and here(p)[2] == 1.0
    assert p.vehicle.flight.last_ref.vel_m_s == pytest.approx((0.0, 1.0, 0.0))


def test_offboard_setpoints_lost_for_half_a_second_hold_in_loiter():
    p = flying(1.0)
    north = setpoint_msg(VELOCITY_MASK, vx=1.0)
    p.send(north)
    assert p.command(SET_MODE, CUSTOM, modes.MAIN_OFFBOARD, 0) == ACCEPTED
    stream(p, north, 1.0)
    for _ in range(5):                                        # 0.6 s, nothing sent
        p.follow(30, dt_s=PERIOD_US * 1e-6)
        p.tick(0.0)
    assert mode(p) == modes.auto(modes.SUB_LOITER)
    assert p.texts_with("offboard setpoints lost for 0.5 s: holding")
    still = here(p)
    p.follow(250)
    assert here(p) == still                                   # holding where the reference was


def test_set_mode_message_enters_offboard_and_arming_in_offboard_starts_the_flight():
    p = Parts([])
    p.ready()
    up = setpoint_msg(POSITION_MASK, 0.0, 3.0, -1.5)
    p.send(up)
    p.send(wire(mav.MAVLink(None).set_mode_encode(1, CUSTOM, modes.OFFBOARD)))
    assert mode(p) == modes.OFFBOARD and p.vehicle.flight is None
    assert p.arm() == ACCEPTED and p.vehicle.flight is not None
    stream(p, up, ramp_time(1.5) + 0.2)
    assert here(p) == pytest.approx((3.0, 0.0, 1.5), abs=1e-9)


HOSTILE_SETPOINTS = {
    "body frame": (setpoint_msg(POSITION_MASK, 1, 1, -1, frame=mav.MAV_FRAME_BODY_NED), "only MAV_FRAME_LOCAL_NED"),
    "NaN position": (setpoint_msg(POSITION_MASK, NAN, 1, -1), "not finite"),
    "some axes": (setpoint_msg(POSITION_MASK | 0b100, 1, 1, -1), "some axes ignored"),
    "acceleration": (setpoint_msg(0b1000_0011_1111), "acceleration"),
    "nothing": (setpoint_msg(0b1001_1111_1111), "ignores both"),
    "too fast": (setpoint_msg(VELOCITY_MASK, vx=30.0), "over 10 m/s"),
    "far away": (setpoint_msg(POSITION_MASK, 5000.0, 0, -1), "within 1000 m"),
    "underground": (setpoint_msg(POSITION_MASK, 0, 0, 3.0), "above it"),
}


@pytest.mark.parametrize("why", HOSTILE_SETPOINTS)
def test_a_hostile_setpoint_is_refused_with_the_reason_and_not_flown(why):
    p = flying(1.0)
    msg, words = HOSTILE_SETPOINTS[why]
    p.send(msg)
    assert p.vehicle.setpoint is None
    assert any("SET_POSITION_TARGET_LOCAL_NED refused" in t and words in t for t, _ in p.texts)
    assert p.command(SET_MODE, CUSTOM, modes.MAIN_OFFBOARD, 0) == DENIED


def test_setpoints_are_a_write_the_authority_gates():
    assert is_write(setpoint_msg(POSITION_MASK, 0, 0, -1))
    assert not is_write(command(mav.MAV_CMD_REQUEST_MESSAGE, 0))
    auth, vehicle, rec, fc = gate()
    a, b = sender(255), sender(200)
    armed_by_a = arrive(fc, a, arm_cmd(a))
    assert auth.admit(armed_by_a, A, 0.0)
    vehicle.armed = True
    auth.after(armed_by_a, A, 0.0, was_armed=False)
    setpoint = a.set_position_target_local_ned_encode(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, POSITION_MASK,
                                                      0, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0)
    assert auth.admit(arrive(fc, a, setpoint), A, 0.5)               # the one in control streams
    assert not auth.admit(arrive(fc, b, setpoint), B, 0.6)           # another one may not
    assert "SET_POSITION_TARGET_LOCAL_NED from 200/190" in rec.texts[-1] and "in control" in rec.texts[-1]


def test_change_speed_minus_one_goes_back_to_mis_cruise_spd():
    p = flying(1.0, MIS_CRUISE_SPD=1.5)
    assert p.command(SPEED, 1, 3.0) == ACCEPTED and p.vehicle.speeds().cruise_m_s == 3.0
    assert p.command(SPEED, 1, -1) == ACCEPTED and p.vehicle.speeds().cruise_m_s == 1.5
    t0 = p.vehicle.answered_us
    assert p.command(REPOSITION, -1, 1, 0, NAN, NAN, NAN, HOME.alt_m + 5.0) == ACCEPTED
    until_hold(p)
    assert (p.vehicle.answered_us - t0) * 1e-6 == pytest.approx(ramp_time(4.0, speed_m_s=1.5), abs=0.01)
