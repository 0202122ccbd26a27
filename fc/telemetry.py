"""Telemetry to ground stations on the wall clock, each rate settable with
MAV_CMD_SET_MESSAGE_INTERVAL, and the messages MAV_CMD_REQUEST_MESSAGE can ask for.

Each message is built from what the vehicle state machine and the mission server hold:
the simulator's NED sample (position in local NED, attitude as NED Euler angles, global
position through the home's tangent plane), the armed state and mode (PX4's numbers,
quadlib.modes), the flight's reference. No sockets: built with ``send(msg)`` and the clock.
"""
from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import common as mav

from quadlib import frames

STATUSTEXT_CHARS = 50   # STATUSTEXT.text: a longer text goes in chunks of this many bytes

VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 0xFF   # 0.1.0 release

DEFAULT_RATES_HZ = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0, mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0, mav.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 0.5, mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
    mav.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0, mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 5.0,
    mav.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
}


NEEDS_SAMPLE = {mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_GPS_RAW_INT}
BASE_MODE = (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_AUTO_ENABLED | mav.MAV_MODE_FLAG_GUIDED_ENABLED
             | mav.MAV_MODE_FLAG_STABILIZE_ENABLED)
SIM_HEALTHY_S = 1.0    # SYS_STATUS reports the sensors healthy while samples come this often
# What the simulator stands in for, as PX4 reports it in SYS_STATUS: the inertial sensors,
# magnetometer and barometer behind its state, the GPS, the motor outputs it is sent, the
# attitude estimate (AHRS) it hands over. Present and enabled always, healthy while samples
# come. There is no geofence: its bit is not present nor enabled, but healthy (nothing is
# breached), as ArduPilot reports it: MAVProxy's fence module starts out believing the fence
# healthy and says "fence breach" as soon as that health bit is clear, present or not.
FENCE_NOT_BREACHED = mav.MAV_SYS_STATUS_GEOFENCE
SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
           | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_SENSOR_GPS
           | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | mav.MAV_SYS_STATUS_AHRS)
PREARM = mav.MAV_SYS_STATUS_PREARM_CHECK   # present and enabled; healthy when arming would pass, or armed
# The simulated GPS reports the simulator's position itself, with what an open-sky receiver
# reports of its quality: a 3D fix, 10 satellites, HDOP 0.8 and VDOP 1.2 (eph, epv: DOP × 100).
GPS_FIX, GPS_SATELLITES, GPS_EPH, GPS_EPV = mav.GPS_FIX_TYPE_3D_FIX, 10, 80, 120
COG_UNKNOWN = 65535    # GPS_RAW_INT cog when the vehicle does not move over the ground


class Telemetry:
    """Which message is due when (intervals in seconds, None = off), and how each is built.

    ``vehicle`` is the fc.state_machine.VehicleStateMachine, ``missions`` the
    fc.mission_server.MissionServer; ``send(msg)`` sends a pymavlink message to every ground
    station; ``clock()`` is the wall clock (monotonic s), which also stamps time_boot_ms."""

    def __init__(self, mav_codec, send, vehicle, missions, home, instance: int, clock=time.monotonic):
        self.mav, self.send, self.vehicle, self.missions = mav_codec, send, vehicle, missions
        self.home, self.instance, self.clock = home, instance, clock
        self.boot_s = clock()
        self.interval = {mid: 1.0 / hz for mid, hz in DEFAULT_RATES_HZ.items()}
        self.due = {mid: 0.0 for mid in self.interval}
        self.builders = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat, mav.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mav.MAVLINK_MSG_ID_ATTITUDE: self._attitude, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position,
            mav.MAVLINK_MSG_ID_HOME_POSITION: self._home,
            mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._extended,
            mav.MAVLINK_MSG_ID_MISSION_CURRENT: self._mission_current,
            mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self._target,
            mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version,
            mav.MAVLINK_MSG_ID_GPS_RAW_INT: self._gps_raw,
        }

    def boot_ms(self) -> int:
        return int((self.clock() - self.boot_s) * 1000) & 0xFFFFFFFF

    # -- scheduling ----------------------------------------------------------------
    def set_interval(self, msg_id: int, interval_us: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL: −1 off, 0 default, else µs."""
        if msg_id not in self.builders or not math.isfinite(interval_us):
            return False
        if msg_id == mav.MAVLINK_MSG_ID_HEARTBEAT and (interval_us == -1 or interval_us > 1e6):
            return False   # ground stations find the vehicle by it: never off, never under 1 Hz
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
        elif interval_us >= 1000:   # at most 1 kHz
            self.interval[msg_id] = interval_us * 1e-6
            self.due[msg_id] = 0.0
        else:
            return False
        return True

    def next_due(self) -> float:
        return min(self.due.values(), default=self.clock() + 1.0)

    def run_due(self, now: float) -> None:
        for mid, due in list(self.due.items()):
            if now >= due:
                self.send_now(mid)
                nxt = due + self.interval[mid]
                self.due[mid] = nxt if nxt > now else now + self.interval[mid]   # late: one interval from now, not at once

    def can_send(self, msg_id: int) -> bool:
        return msg_id in self.builders

    def send_now(self, msg_id: int) -> bool:
        builder = self.builders.get(msg_id)
        if builder is None:
            return False
        if msg_id in NEEDS_SAMPLE and self.vehicle.sample is None:
            return True
        msg = builder()
        if msg is not None:
            self.send(msg)
        return True

    # -- the messages --------------------------------------------------------------
    def _heartbeat(self):
        v = self.vehicle
        base = BASE_MODE | (mav.MAV_MODE_FLAG_SAFETY_ARMED if v.armed else 0)
        state = mav.MAV_STATE_ACTIVE if v.armed else mav.MAV_STATE_STANDBY
        if v.sample is not None and v.sample.crashed:
            state = mav.MAV_STATE_EMERGENCY
        return self.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, base,
                                         v.custom_mode, state)

    def _sys_status(self):
        now = self.clock()
        healthy = FENCE_NOT_BREACHED | (SENSORS if self.vehicle.sim_heard_within(now, SIM_HEALTHY_S) else 0)
        if self.vehicle.armed or self.vehicle.prearm_failure(now) is None:   # the spec: healthy when armed
            healthy |= PREARM
        return self.mav.sys_status_encode(SENSORS | PREARM, SENSORS | PREARM, healthy, 0, 12600, -1, 100,
                                          0, 0, 0, 0, 0, 0)

    def _attitude(self):
        s = self.vehicle.sample
        roll, pitch, yaw = frames.euler_zyx_from_quat(*s.q_ned_frd)
        return self.mav.attitude_encode(self.boot_ms(), roll, pitch, yaw, *s.rates_frd_rad_s)

    def _local_position(self):
        s = self.vehicle.sample
        return self.mav.local_position_ned_encode(self.boot_ms(), *s.pos_ned_m, *s.vel_ned_m_s)

    def _global(self, s) -> tuple[int, int, int, int]:
        """(lat, lon in 1e-7 degrees, altitude above mean sea level and above home in mm) of
        sample ``s``: the home plus its local position on the home's tangent plane."""
        e, n, u = frames.pos_ned_to_enu(*s.pos_ned_m)
        lat, lon = self.home.to_global(e, n)
        return (int(round(lat * 1e7)), int(round(lon * 1e7)), int(round((self.home.alt_m + u) * 1000)),
                int(round(u * 1000)))

    def _global_position(self):
        s = self.vehicle.sample
        _, _, yaw = frames.euler_zyx_from_quat(*s.q_ned_frd)
        hdg = int(round(math.degrees(yaw) * 100)) % 36000
        v = s.vel_ned_m_s
        return self.mav.global_position_int_encode(self.boot_ms(), *self._global(s),
                                                   *(int(round(c * 100)) for c in v), hdg)

    def _gps_raw(self):
        """The simulated GPS: GLOBAL_POSITION_INT's position (the same rounding), the ground
        speed (cm/s) and course over ground (centidegrees from North, COG_UNKNOWN at rest)."""
        s = self.vehicle.sample
        lat, lon, alt_mm, _ = self._global(s)
        vn, ve, _ = s.vel_ned_m_s
        vel_cm_s = int(round(math.hypot(vn, ve) * 100))
        cog = int(round(math.degrees(math.atan2(ve, vn)) * 100)) % 36000 if vel_cm_s > 0 else COG_UNKNOWN
        return self.mav.gps_raw_int_encode(int((self.clock() - self.boot_s) * 1e6), GPS_FIX, lat, lon, alt_mm,
                                           GPS_EPH, GPS_EPV, vel_cm_s, cog, GPS_SATELLITES)

    def _home(self):
        h = self.home
        return self.mav.home_position_encode(int(round(h.lat_deg * 1e7)), int(round(h.lon_deg * 1e7)),
                                             int(round(h.alt_m * 1000)), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                                             0.0, 0.0, 0.0, 0)

    def _extended(self):
        s, flight = self.vehicle.sample, self.vehicle.flight
        if s is None:
            landed = mav.MAV_LANDED_STATE_UNDEFINED
        elif s.landed:
            landed = mav.MAV_LANDED_STATE_ON_GROUND
        elif flight is not None and flight.kind == "land":
            landed = mav.MAV_LANDED_STATE_LANDING
        elif flight is not None and flight.kind == "takeoff":
            landed = mav.MAV_LANDED_STATE_TAKEOFF
        else:
            landed = mav.MAV_LANDED_STATE_IN_AIR
        return self.mav.extended_sys_state_encode(mav.MAV_VTOL_STATE_MC, landed)

    def _mission_current(self):
        """As PX4 reports it: ``total`` the item count (UINT16_MAX with no mission), the state
        ACTIVE while the mission is flown, PAUSED when a started mission's flight holds or
        lands instead, COMPLETE from touchdown after the last item until the mission changes
        or restarts, NOT_STARTED before, NO_MISSION without one."""
        v, missions = self.vehicle, self.missions
        flight = v.flight
        if not missions.items:
            state = mav.MISSION_STATE_NO_MISSION
        elif missions.completed:
            state = mav.MISSION_STATE_COMPLETE
        elif flight is not None and flight.in_mission:
            state = mav.MISSION_STATE_ACTIVE
        elif flight is not None and v.reached >= 0:
            state = mav.MISSION_STATE_PAUSED
        else:
            state = mav.MISSION_STATE_NOT_STARTED
        mode = 1 if (flight is not None and flight.in_mission) else (2 if state == mav.MISSION_STATE_PAUSED else 0)
        total = len(missions.items) or 0xFFFF
        return self.mav.mission_current_encode(missions.current, total, state, mode)

    def _target(self):
        flight = self.vehicle.flight
        ref = flight.last_ref if flight is not None else None
        if ref is None:
            return None
        p, v, a = (frames.pos_enu_to_ned(*ref.pos_m), frames.pos_enu_to_ned(*ref.vel_m_s),
                   frames.pos_enu_to_ned(*ref.acc_m_s2))
        return self.mav.position_target_local_ned_encode(self.boot_ms(), mav.MAV_FRAME_LOCAL_NED, 0b0000_1000_0000_0000,
                                                         *p, *v, *a, math.pi / 2 - ref.yaw_rad, 0.0)

    def _autopilot_version(self):
        caps = (mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT)
        return self.mav.autopilot_version_encode(caps, VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0,
                                                 1000 + self.instance)


class TextChunks:
    """STATUSTEXT chunking (MAVLink: a text of more than 50 bytes goes in chunks that share an
    ``id`` and count up ``chunk_seq``; the last one is shorter than 50 bytes, an empty one if
    need be). Each chunked text gets the next id of this FC run, 1..65535 and round again,
    never 0 (0 means "not chunked"), so two texts sent back to back are never glued together."""

    def __init__(self):
        self.last_id = 0

    def split(self, message: str) -> list[tuple[bytes, int, int]]:
        """[(text bytes, id, chunk_seq)] of the STATUSTEXTs carrying ``message``."""
        raw = message.encode()
        if len(raw) <= STATUSTEXT_CHARS:
            return [(raw, 0, 0)]
        self.last_id = self.last_id % 65535 + 1
        out = [(raw[i:i + STATUSTEXT_CHARS], self.last_id, i // STATUSTEXT_CHARS)
               for i in range(0, len(raw), STATUSTEXT_CHARS)]
        if len(raw) % STATUSTEXT_CHARS == 0:
            out.append((b"", self.last_id, len(raw) // STATUSTEXT_CHARS))
        return out
