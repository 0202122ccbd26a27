"""GIVEN a real sitl + fc pair with a home in the south-east quadrant of the globe (simulator
paced at 5x real time, telemetry raised to 100 Hz) WHEN a raw-pymavlink ground station
(tests.rawgcs) watches a mission that moves East, North and Up THEN the numbers in the
telemetry are the flight's own, converted as MAVLink defines them: ATTITUDE is the logged
attitude turned from the paper's ENU/FLU into NED/FRD (by sign rules and by scipy's
rotations), LOCAL_POSITION_NED the logged state in NED, GLOBAL_POSITION_INT the home plus
the local position on the flat-earth tangent plane (computed here), GPS_RAW_INT the same
position with the ground speed and course over ground of the logged velocity, POSITION_TARGET_LOCAL_NED
the logged reference in NED and the mission item itself while it is held,
MISSION_ITEM_REACHED one per item as the reference gets there, and HOME_POSITION the --home
given (without --home, the documented default: tests/fc/test_mission_protocol.py).

A telemetry message carries no simulated time, so each is matched to the logged sample it
came from: by its float32 fields, which the FC copies from the simulator's float32 sample
(exact), or, for the integer fields of GLOBAL_POSITION_INT, within one unit of rounding."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav
from scipy.spatial.transform import Rotation

from quadlib import flightlog
from quadlib.flightlog import COL
from tests.pairs import raw_pair, settled
from tests.rawgcs import SUB_LAND, Item, f32, px4_mode

R_EARTH_M = 6378137.0
HOME = ("-33.8688", "151.2093", "58.5")       # --home, as typed
HOME_E7 = (-338688000, 1512093000, 58500)     # the same by hand: 1e-7 degrees, mm
LAT0, LON0, ALT0 = (float(v) for v in HOME)
ENU, NAV_TAKEOFF, NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LAND = mav.MAV_FRAME_LOCAL_ENU, 22, 16, 19, 21
# takeoff at the start (3, 0) to 1 m, then East, North and Up through two waypoints, land
POINTS_ENU = [(3.0, 0.0, 1.0), (4.0, 1.0, 1.5), (4.5, 2.0, 1.5), (4.5, 2.0, 0.0)]
MISSION = [Item(NAV_TAKEOFF, ENU, z=1.0), Item(NAV_WAYPOINT, ENU, x=40000, y=10000, z=1.5),
           Item(NAV_WAYPOINT, ENU, x=45000, y=20000, z=1.5), Item(NAV_LAND, ENU, x=45000, y=20000)]
FAST = (mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, mav.MAVLINK_MSG_ID_GPS_RAW_INT)


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    with raw_pair(tmp_path_factory.mktemp("logs"), sim_args=("--speedup", "5"), fc_args=("--home=" + ",".join(HOME),)) as g:
        yield g


@pytest.fixture
def gcs(link):
    with settled(link) as g:
        yield g


def upload_ok(gcs, items):
    result, _ = gcs.upload(items)
    assert result == mav.MAV_MISSION_ACCEPTED


@pytest.fixture(scope="module")
def flight(link):
    """Every message seen while MISSION was flown with the fast telemetry at 100 Hz, and the log."""
    link.settle()
    try:
        for msg_id in FAST:
            assert link.command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 10_000) == mav.MAV_RESULT_ACCEPTED
        upload_ok(link, MISSION)
        link.reset()
        link.mark()
        assert link.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
        assert link.command_long(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_ACCEPTED
        msgs = link.collect(lambda m: any(t.startswith("FLIGHT LOG ") for t in link.texts), 120)
        outcome, path = link.wait_flight_end(5)
        assert outcome == "landed at the end of the mission"
        data, _ = flightlog.read(path)
        return [m for _, m in msgs], data
    finally:
        for msg_id in FAST:
            link.command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 0)   # back to the default rates
        link.settle()


def of(msgs, kind):
    return [m for m in msgs if m.get_type() == kind]


def cols(data, *names):
    return [data[:, COL[n]] for n in names]


def assert_enough_in_the_air(data, rows, kind):
    """The test says something: at least 5 messages came from samples in the air."""
    airborne = sum(1 for k in rows if data[k, COL["z_m"]] > 0.05)
    assert airborne >= 5, f"only {airborne} {kind} messages from the air"


def test_attitude_is_the_logged_attitude_in_frd_ned(flight):
    msgs, data = flight
    p, q, r, phi, theta, psi = cols(data, "p_rad_s", "q_rad_s", "r_rad_s", "phi_rad", "theta_rad", "psi_rad")
    ned_from_enu = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    flu_from_frd = np.diag([1, -1, -1])
    rows = []
    for m in of(msgs, "ATTITUDE"):
        # body rates FLU → FRD: (p, -q, -r); the FC copies the simulator's float32 rates
        hits = np.flatnonzero((p == m.rollspeed) & (-q == m.pitchspeed) & (-r == m.yawspeed))
        assert hits.size, f"ATTITUDE rates {(m.rollspeed, m.pitchspeed, m.yawspeed)} are no logged sample's"
        got = np.array([m.roll, m.pitch, m.yaw])
        # by sign rules: roll about the same forward axis, pitch about right = -left, yaw from North = 90° - from East
        rule = np.stack([phi[hits], -theta[hits], np.pi / 2 - psi[hits]], axis=1)
        err_rule = np.abs(np.angle(np.exp(1j * (rule - got)))).max(axis=1)
        # by scipy: R_ned_frd = A · R_enu_flu · B, then its ZYX Euler angles
        r_enu_flu = Rotation.from_euler("ZYX", np.stack([psi[hits], theta[hits], phi[hits]], axis=1)).as_matrix()
        ypr = Rotation.from_matrix(ned_from_enu @ r_enu_flu @ flu_from_frd).as_euler("ZYX")
        err_scipy = np.abs(np.angle(np.exp(1j * (ypr[:, ::-1] - got)))).max(axis=1)
        k = int(np.argmin(err_rule))
        # float32 angles: half an ulp is 1.2e-7 rad at pi
        assert err_rule[k] < 1e-6 and err_scipy[k] < 1e-6, f"ATTITUDE {got} vs logged {rule[k]} / scipy {ypr[k, ::-1]}"
        rows.append(hits[k])
    assert_enough_in_the_air(data, rows, "ATTITUDE")
    tilt = [abs(data[k, COL["phi_rad"]]) + abs(data[k, COL["theta_rad"]]) for k in rows]
    assert max(tilt) > 0.01                                          # some of them tilted, not all level


def test_local_position_ned_is_the_logged_state_in_ned(flight):
    msgs, data = flight
    x, y, z, vx, vy, vz = cols(data, "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s")
    rows = []
    for m in of(msgs, "LOCAL_POSITION_NED"):
        hits = np.flatnonzero((y == m.x) & (x == m.y) & (-z == m.z) & (vy == m.vx) & (vx == m.vy) & (-vz == m.vz))
        assert hits.size, f"LOCAL_POSITION_NED {m} is no logged sample in NED"
        rows.append(hits[0])
    assert_enough_in_the_air(data, rows, "LOCAL_POSITION_NED")


def global_of(east, north, up):
    """Flat earth: lat0 + north/R, lon0 + east/(R cos lat0), in 1e-7 degrees; altitude AMSL
    and relative, mm."""
    lat = np.rint((LAT0 + np.degrees(north / R_EARTH_M)) * 1e7)
    lon = np.rint((LON0 + np.degrees(east / (R_EARTH_M * math.cos(math.radians(LAT0))))) * 1e7)
    return lat, lon, np.rint((ALT0 + up) * 1000), np.rint(up * 1000)


def test_global_position_int_is_the_home_plus_the_local_position_on_the_tangent_plane(flight):
    msgs, data = flight
    x, y, z, vx, vy, vz, psi = cols(data, "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "psi_rad")
    lat, lon, alt, rel = global_of(x, y, z)
    v_cm = np.rint(np.stack([vy, vx, -vz], axis=1) * 100)             # NED, cm/s
    hdg = np.rint(np.degrees(np.mod(np.pi / 2 - psi, 2 * np.pi)) * 100) % 36000
    rows = []
    for m in of(msgs, "GLOBAL_POSITION_INT"):
        # one unit of each integer: the rounding, with float32 positions underneath
        ok = ((np.abs(lat - m.lat) <= 1) & (np.abs(lon - m.lon) <= 1) & (np.abs(alt - m.alt) <= 1)
              & (np.abs(rel - m.relative_alt) <= 1) & np.all(np.abs(v_cm - (m.vx, m.vy, m.vz)) <= 1, axis=1)
              & (np.abs((hdg - m.hdg + 18000) % 36000 - 18000) <= 1))
        hits = np.flatnonzero(ok)
        assert hits.size, f"GLOBAL_POSITION_INT {m} is no logged sample on the tangent plane"
        rows.append(hits[0])
    assert_enough_in_the_air(data, rows, "GLOBAL_POSITION_INT")
    north = [data[k, COL["y_m"]] for k in rows]
    assert max(north) - min(north) > 1.0                             # the check saw latitude change


def test_gps_raw_int_is_the_logged_position_with_its_ground_speed_and_course(flight):
    msgs, data = flight
    x, y, z, vx, vy = cols(data, "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s")
    lat, lon, alt, _ = global_of(x, y, z)
    vel = np.rint(np.hypot(vx, vy) * 100)                              # cm/s over the ground
    cog = np.rint(np.degrees(np.mod(np.arctan2(vx, vy), 2 * np.pi)) * 100) % 36000   # from North, East positive
    rows = []
    for m in of(msgs, "GPS_RAW_INT"):
        assert (m.fix_type, m.satellites_visible) == (mav.GPS_FIX_TYPE_3D_FIX, 10)
        ok = ((np.abs(lat - m.lat) <= 1) & (np.abs(lon - m.lon) <= 1) & (np.abs(alt - m.alt) <= 1)
              & (np.abs(vel - m.vel) <= 1))
        if m.cog != 65535:                                             # at rest the course is unknown
            ok &= np.abs((cog - m.cog + 18000) % 36000 - 18000) <= 1
        hits = np.flatnonzero(ok)
        assert hits.size, f"GPS_RAW_INT {m} is no logged sample on the tangent plane"
        rows.append(hits[0])
    assert_enough_in_the_air(data, rows, "GPS_RAW_INT")
    assert any(m.cog != 65535 and m.vel > 10 for m in of(msgs, "GPS_RAW_INT"))   # it saw the vehicle move


def test_position_target_local_ned_is_the_logged_reference_in_ned(flight):
    msgs, data = flight
    f = data.astype(np.float32).astype(float)                        # what float32 fields carry
    xd, yd, zd, vxd, vyd, vzd, axd, ayd, azd, psid = (f[:, COL[c]] for c in (
        "xd_m", "yd_m", "zd_m", "vxd_m_s", "vyd_m_s", "vzd_m_s", "axd_m_s2", "ayd_m_s2", "azd_m_s2", "psid_rad"))
    yaw = (np.pi / 2 - data[:, COL["psid_rad"]]).astype(np.float32).astype(float)
    rows = []
    for m in of(msgs, "POSITION_TARGET_LOCAL_NED"):
        assert m.coordinate_frame == mav.MAV_FRAME_LOCAL_NED
        hits = np.flatnonzero((yd == m.x) & (xd == m.y) & (-zd == m.z) & (vyd == m.vx) & (vxd == m.vy) & (-vzd == m.vz)
                              & (ayd == m.afx) & (axd == m.afy) & (-azd == m.afz) & (yaw == m.yaw))
        assert hits.size, f"POSITION_TARGET_LOCAL_NED {m} is no logged reference in NED"
        rows.append(hits[0])
    assert_enough_in_the_air(data, rows, "POSITION_TARGET_LOCAL_NED")


def test_mission_item_reached_comes_once_per_item_as_the_reference_gets_there(flight):
    msgs, data = flight
    reached = [m.seq for m in of(msgs, "MISSION_ITEM_REACHED")]
    assert reached[:3] == [0, 1, 2] and len(set(reached)) == len(reached), f"MISSION_ITEM_REACHED seqs {reached}"
    seq = data[:, COL["seq"]]
    ref = data[:, [COL["xd_m"], COL["yd_m"], COL["zd_m"]]]
    for k in (0, 1, 2):
        first_after = np.flatnonzero(seq > k)[0]
        # when the plan moves on, its reference is at the item (within a step of 1 m/s × 4 ms)
        assert np.linalg.norm(ref[first_after] - POINTS_ENU[k]) < 5e-3, f"item {k} reported reached away from it"


def test_mission_item_reached_for_the_land_item_on_touchdown(flight):
    # PX4 (MissionBlock::is_mission_item_reached: NAV_CMD_LAND is reached once landed)
    # reports the land item too, before the mission ends
    msgs, _ = flight
    reached = [m.seq for m in of(msgs, "MISSION_ITEM_REACHED")]
    assert 3 in reached, f"MISSION_ITEM_REACHED seqs {reached}: none for the NAV_LAND item 3"


def test_home_position_is_the_home_given_and_global_position_at_rest_is_its_tangent_plane(gcs):
    hp = gcs.request(mav.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION")
    assert (hp.latitude, hp.longitude, hp.altitude) == HOME_E7
    assert (hp.x, hp.y, hp.z) == (0.0, 0.0, 0.0)                     # home is the local origin
    # at rest at the simulator's start, 3 m East of home, facing East
    gpi = gcs.request(mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, "GLOBAL_POSITION_INT")
    lat, lon, alt, rel = global_of(3.0, 0.0, 0.0)
    assert gpi.lat == HOME_E7[0] == lat and abs(gpi.lon - lon) <= 1
    assert (gpi.alt, gpi.relative_alt, gpi.vx, gpi.vy, gpi.vz, gpi.hdg) == (HOME_E7[2], 0, 0, 0, 0, 9000)


def test_held_target_is_the_mission_item_in_ned_and_global_position_follows_the_local_one(gcs):
    point = (4.0, 1.0, 1.25)    # ENU
    upload_ok(gcs, [Item(NAV_TAKEOFF, ENU, z=1.0),
                    Item(NAV_LOITER_TIME, ENU, param1=3600.0, x=40000, y=10000, z=1.25),
                    Item(NAV_LAND, ENU, x=40000, y=10000)])
    gcs.reset()
    assert gcs.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command_long(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_ACCEPTED
    ned = (point[1], point[0], -point[2])
    target = gcs.expect("POSITION_TARGET_LOCAL_NED", lambda m: (m.x, m.y, m.z) == ned, 60, "at the loiter point")
    assert (target.vx, target.vy, target.vz, target.afx, target.afy, target.afz) == (0.0,) * 6
    assert target.yaw == f32(math.pi / 2)                             # yaw held at 0 ENU: facing East
    # hovering there: GLOBAL_POSITION_INT is the LOCAL_POSITION_NED just before it on the plane
    # (SMC holds z 2 mm low and its switching keeps vz chattering at about ±2 cm/s: README)
    gcs.expect("LOCAL_POSITION_NED", lambda m: math.dist((m.x, m.y, m.z), ned) < 0.01
               and math.hypot(m.vx, m.vy) < 0.005 and abs(m.vz) < 0.05, 60, "settled at the loiter point")
    pos = gcs.request(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, "LOCAL_POSITION_NED")
    gpi = gcs.request(mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, "GLOBAL_POSITION_INT")
    # a few 4 ms steps apart: < 0.1 mm of motion, under the 1 mm / 1e-7° of rounding
    lat, lon, alt, rel = global_of(pos.y, pos.x, -pos.z)
    assert abs(gpi.lat - lat) <= 1 and abs(gpi.lon - lon) <= 1
    assert abs(gpi.alt - alt) <= 1 and abs(gpi.relative_alt - rel) <= 1
    assert gcs.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, SUB_LAND) \
        == mav.MAV_RESULT_ACCEPTED
    assert gcs.heartbeat_now().custom_mode == px4_mode(SUB_LAND)
    gcs.wait_flight_end()
    assert not gcs.armed()
