"""Telemetry to ground stations on the wall clock, each rate settable with
MAV_CMD_SET_MESSAGE_INTERVAL, and the messages MAV_CMD_REQUEST_MESSAGE can ask for.

States are converted from the simulator's NED sample (what the FC knows) — position in
local NED, attitude as NED Euler angles, global position through the home's tangent plane.
"""
from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import common as mav

from quadlib import frames

VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 0xFF   # 0.1.0 release

DEFAULT_RATES_HZ = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0, mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0, mav.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 0.5, mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
    mav.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0, mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 5.0,
}


def _heartbeat(ap):
    from fc.autopilot import AUTO
    base = (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_AUTO_ENABLED | mav.MAV_MODE_FLAG_GUIDED_ENABLED
            | mav.MAV_MODE_FLAG_STABILIZE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if ap.armed else 0))
    state = mav.MAV_STATE_ACTIVE if ap.armed else mav.MAV_STATE_STANDBY
    if ap.sample is not None and ap.sample.crashed:
        state = mav.MAV_STATE_EMERGENCY
    return ap.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, base,
                                   (AUTO << 16) | (ap.sub_mode << 24), state)


def _sys_status(ap):
    sensors = mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_GPS
    healthy = sensors if ap.sample is not None and time.monotonic() - ap.last_sim_s < 1.0 else 0
    return ap.mav.sys_status_encode(sensors, sensors, healthy, 0, 12600, -1, 100, 0, 0, 0, 0, 0, 0)


def _attitude(ap):
    s = ap.sample
    roll, pitch, yaw = frames.euler_zyx_from_quat(*s.q_ned_frd)
    return ap.mav.attitude_encode(ap._boot_ms(), roll, pitch, yaw, *s.rates_frd_rad_s)


def _local_position(ap):
    s = ap.sample
    return ap.mav.local_position_ned_encode(ap._boot_ms(), *s.pos_ned_m, *s.vel_ned_m_s)


def _global_position(ap):
    s = ap.sample
    home = ap.opt.home
    e, n, u = frames.pos_ned_to_enu(*s.pos_ned_m)
    lat, lon = home.to_global(e, n)
    _, _, yaw = frames.euler_zyx_from_quat(*s.q_ned_frd)
    hdg = int(round(math.degrees(yaw) * 100)) % 36000
    v = s.vel_ned_m_s
    return ap.mav.global_position_int_encode(ap._boot_ms(), int(round(lat * 1e7)), int(round(lon * 1e7)),
                                             int(round((home.alt_m + u) * 1000)), int(round(u * 1000)),
                                             *(int(round(c * 100)) for c in v), hdg)


def _home(ap):
    h = ap.opt.home
    return ap.mav.home_position_encode(int(round(h.lat_deg * 1e7)), int(round(h.lon_deg * 1e7)),
                                       int(round(h.alt_m * 1000)), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                                       0.0, 0.0, 0.0, 0)


def _extended(ap):
    s = ap.sample
    if s is None:
        landed = mav.MAV_LANDED_STATE_UNDEFINED
    elif s.landed:
        landed = mav.MAV_LANDED_STATE_ON_GROUND
    elif ap.flight is not None and ap.flight.kind == "land":
        landed = mav.MAV_LANDED_STATE_LANDING
    elif ap.flight is not None and ap.flight.kind == "takeoff":
        landed = mav.MAV_LANDED_STATE_TAKEOFF
    else:
        landed = mav.MAV_LANDED_STATE_IN_AIR
    return ap.mav.extended_sys_state_encode(mav.MAV_VTOL_STATE_MC, landed)


def _mission_current(ap):
    state = mav.MISSION_STATE_ACTIVE if (ap.flight is not None and ap.flight.in_mission) else (
        mav.MISSION_STATE_NOT_STARTED if ap.missions.items else mav.MISSION_STATE_NO_MISSION)
    return ap.mav.mission_current_encode(ap.missions.current, len(ap.missions.items), state, 0)


def _target(ap):
    ref = ap.flight.last_ref if ap.flight is not None else None
    if ref is None:
        return None
    p, v, a = (frames.pos_enu_to_ned(*ref.pos_m), frames.pos_enu_to_ned(*ref.vel_m_s),
               frames.pos_enu_to_ned(*ref.acc_m_s2))
    return ap.mav.position_target_local_ned_encode(ap._boot_ms(), mav.MAV_FRAME_LOCAL_NED, 0b0000_1000_0000_0000,
                                                   *p, *v, *a, math.pi / 2 - ref.yaw_rad, 0.0)


def _autopilot_version(ap):
    caps = (mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT)
    return ap.mav.autopilot_version_encode(caps, VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0,
                                           1000 + ap.opt.instance)


NEEDS_SAMPLE = {mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT}
BUILDERS = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: _heartbeat, mav.MAVLINK_MSG_ID_SYS_STATUS: _sys_status,
    mav.MAVLINK_MSG_ID_ATTITUDE: _attitude, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: _local_position,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: _global_position, mav.MAVLINK_MSG_ID_HOME_POSITION: _home,
    mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: _extended, mav.MAVLINK_MSG_ID_MISSION_CURRENT: _mission_current,
    mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: _target,
    mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: _autopilot_version,
}


class Scheduler:
    """Which message is due when; intervals in seconds, None = off."""

    def __init__(self):
        self.interval = {mid: 1.0 / hz for mid, hz in DEFAULT_RATES_HZ.items()}
        self.due = {mid: 0.0 for mid in self.interval}

    def set_interval(self, msg_id: int, interval_us: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL: −1 off, 0 default, else µs."""
        if msg_id not in BUILDERS or not math.isfinite(interval_us):
            return False
        if interval_us == -1:
            self.interval.pop(msg_id, None)
            self.due.pop(msg_id, None)
        elif interval_us == 0:
            if msg_id in DEFAULT_RATES_HZ:
                self.interval[msg_id] = 1.0 / DEFAULT_RATES_HZ[msg_id]
                self.due[msg_id] = 0.0
            else:
                self.interval.pop(msg_id, None)
                self.due.pop(msg_id, None)
        elif interval_us > 0:
            self.interval[msg_id] = interval_us * 1e-6
            self.due[msg_id] = 0.0
        else:
            return False
        return True

    def next_due(self) -> float:
        return min(self.due.values(), default=time.monotonic() + 1.0)

    def run_due(self, ap, now: float) -> None:
        for mid, due in list(self.due.items()):
            if now >= due:
                self.send_now(ap, mid)
                self.due[mid] = max(due + self.interval[mid], now)

    def can_send(self, msg_id: int) -> bool:
        return msg_id in BUILDERS

    def send_now(self, ap, msg_id: int) -> bool:
        builder = BUILDERS.get(msg_id)
        if builder is None:
            return False
        if msg_id in NEEDS_SAMPLE and ap.sample is None:
            return True
        msg = builder(ap)
        if msg is not None:
            ap.send_gcs(msg)
        return True
