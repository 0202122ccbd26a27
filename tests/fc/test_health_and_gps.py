"""GIVEN the FC's telemetry and vehicle state machine, with no sockets (tests.fc.fc_parts) WHEN a
ground station reads SYS_STATUS and GPS_RAW_INT THEN they say what PX4's say: the gyro,
accelerometer, magnetometer, barometer, GPS, motor outputs and AHRS present and enabled, healthy
while the simulator's states come; the pre-arm check present, enabled and healthy exactly when
COMPONENT_ARM_DISARM would be accepted (and while armed, as the MAVLink spec asks); no geofence
present or enabled, its health bit set (not breached: MAVProxy reads a clear one as a breach); and a simulated GPS with a 3D fix, 10 satellites and the position of GLOBAL_POSITION_INT,
both the home plus the local position on the tangent plane (computed here by hand), with ground
speed and course over ground from the velocity. GPS_RAW_INT streams at 2 Hz by default, and
REQUEST_MESSAGE and SET_MESSAGE_INTERVAL serve it."""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from tests.fc.fc_parts import HOME, HOP, Parts, command, sample

GYRO, ACCEL, MAG = mav.MAV_SYS_STATUS_SENSOR_3D_GYRO, mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL, mav.MAV_SYS_STATUS_SENSOR_3D_MAG
BARO, GPS = mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE, mav.MAV_SYS_STATUS_SENSOR_GPS
MOTORS, AHRS, PREARM = mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS, mav.MAV_SYS_STATUS_AHRS, mav.MAV_SYS_STATUS_PREARM_CHECK
SENSORS = GYRO | ACCEL | MAG | BARO | GPS | MOTORS | AHRS
FENCE = mav.MAV_SYS_STATUS_GEOFENCE
R_EARTH_M = 6378137.0   # WGS-84 equatorial radius


def sys_status(p: Parts):
    return p.tele.builders[mav.MAVLINK_MSG_ID_SYS_STATUS]()


def built(p: Parts, msg_id: int):
    return p.tele.builders[msg_id]()


def test_sys_status_reports_the_simulated_sensors_present_enabled_and_healthy_and_no_geofence():
    p = Parts(HOP)
    before = sys_status(p)
    assert before.onboard_control_sensors_present == before.onboard_control_sensors_enabled == SENSORS | PREARM
    assert before.onboard_control_sensors_health == FENCE                  # no simulator heard yet
    p.ready()
    st = sys_status(p)
    assert st.onboard_control_sensors_health == SENSORS | PREARM | FENCE
    assert not (st.onboard_control_sensors_present | st.onboard_control_sensors_enabled) & FENCE
    p.now += 1.5                                                           # the simulator falls silent
    assert sys_status(p).onboard_control_sensors_health == FENCE


def test_the_prearm_bit_is_healthy_exactly_when_arming_would_be_accepted():
    seen = []
    # in HOLD, as on PX4, no mission is needed (it is checked when a mission starts)
    for items, ready in (((), False), (HOP, False), ((), True), (HOP, True)):
        p = Parts(items)
        if ready:
            p.ready()
        prearm = bool(sys_status(p).onboard_control_sensors_health & PREARM)
        result = p.arm()
        seen.append((prearm, result))
        if result == mav.MAV_RESULT_ACCEPTED:                              # the spec: healthy while armed
            assert sys_status(p).onboard_control_sensors_health & PREARM
    assert seen == [(False, mav.MAV_RESULT_DENIED), (False, mav.MAV_RESULT_DENIED),
                    (True, mav.MAV_RESULT_ACCEPTED), (True, mav.MAV_RESULT_ACCEPTED)]


def test_prearm_is_unhealthy_on_a_crashed_vehicle_whose_sensors_are_healthy():
    p = Parts(HOP)
    p.feed(sample(0, crashed=True))
    st = sys_status(p)
    assert st.onboard_control_sensors_health == SENSORS | FENCE and p.arm() == mav.MAV_RESULT_DENIED


def by_hand(e_m: float, n_m: float, u_m: float) -> tuple[int, int, int]:
    lat = HOME.lat_deg + math.degrees(n_m / R_EARTH_M)
    lon = HOME.lon_deg + math.degrees(e_m / (R_EARTH_M * math.cos(math.radians(HOME.lat_deg))))
    return round(lat * 1e7), round(lon * 1e7), round((HOME.alt_m + u_m) * 1000)


def test_gps_raw_int_has_a_3d_fix_and_global_position_ints_position_from_the_same_state():
    p = Parts(HOP)
    p.feed(sample(0, pos_enu=(12.5, -7.25, 3.5), vel_enu=(3.0, 4.0, 0.5)))   # moving North-East at 5 m/s
    gps, glob = built(p, mav.MAVLINK_MSG_ID_GPS_RAW_INT), built(p, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)
    assert (gps.lat, gps.lon, gps.alt) == (glob.lat, glob.lon, glob.alt)
    lat, lon, alt = by_hand(12.5, -7.25, 3.5)
    assert abs(gps.lat - lat) <= 1 and abs(gps.lon - lon) <= 1 and gps.alt == alt == 103500
    assert gps.fix_type == mav.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible == 10
    assert (gps.eph, gps.epv) == (80, 120)                                 # HDOP 0.8, VDOP 1.2
    assert gps.vel == 500                                                  # hypot(3, 4) m/s in cm/s
    assert gps.cog == 3687                                                 # atan2(3 East, 4 North) = 36.87 deg


def test_gps_raw_int_course_is_unknown_at_rest_and_due_south_is_18000():
    p = Parts(HOP)
    p.ready()
    rest = built(p, mav.MAVLINK_MSG_ID_GPS_RAW_INT)
    assert (rest.vel, rest.cog) == (0, 65535)
    p.feed(sample(4000, pos_enu=(3.0, 0.0, 1.0), vel_enu=(0.0, -2.0, 0.0)))
    south = built(p, mav.MAVLINK_MSG_ID_GPS_RAW_INT)
    assert (south.vel, south.cog) == (200, 18000)


def test_gps_raw_int_streams_at_2_hz_and_answers_request_message_and_set_message_interval():
    p = Parts(HOP)
    p.ready()
    p.sent.clear()
    start = p.now
    for k in range(41):                                                    # 2 s of the telemetry loop at 20 Hz
        p.tele.run_due(start + k * 0.05)
    gps = [m for m in p.sent if m.get_type() == "GPS_RAW_INT"]
    assert len(gps) == 5                                                   # at 0, 0.5, 1, 1.5 and 2 s
    sent = p.send(command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_GPS_RAW_INT))
    assert [m.get_type() for m in sent[-2:]] == ["COMMAND_ACK", "GPS_RAW_INT"]
    assert sent[-2].result == mav.MAV_RESULT_ACCEPTED
    assert p.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_GPS_RAW_INT, 100_000) == mav.MAV_RESULT_ACCEPTED
    p.sent.clear()
    start = p.now + 10.0
    for k in range(200):                                                   # 1 s of the loop at 200 Hz
        p.tele.run_due(start + k * 0.005)
    assert len([m for m in p.sent if m.get_type() == "GPS_RAW_INT"]) == 10   # 10 Hz
