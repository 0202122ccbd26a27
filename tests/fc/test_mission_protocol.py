"""GIVEN a real sitl + fc pair WHEN a raw-pymavlink ground station (tests.rawgcs) runs the
mavlink.io mission protocol against it THEN clear-all and set-current work; a missing item
is re-requested every 0.5 s, five times, then the upload is cancelled and the old mission
kept; every invalid item gets the README's MISSION_ACK code and leaves the old mission in
place; NAV_LOITER_TIME holds for param1 seconds; and items in the float frames
MAV_FRAME_GLOBAL (0), GLOBAL_RELATIVE_ALT (3) and LOCAL_NED (1), sent as MISSION_ITEM_INT or
the legacy float MISSION_ITEM, download byte-exact and fly the same flight as the
equivalent LOCAL_ENU item (flight logs compared).

Positions are worked out here by hand: LOCAL_NED is (North, East, Down); a global item is
placed on the home's local tangent plane, north = Δlat·R, east = Δlon·R·cos(lat0) with
R = 6378137 m (the flat-earth form the README's "1e-7°, about 1 cm" implies)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadlib import flightlog
from quadlib.flightlog import COL
from tests.pairs import raw_pair, settled
from tests.rawgcs import Item, f32, f32_bytes, item_wire

R_EARTH_M = 6378137.0
GLOBAL, LOCAL_NED, MISSION, GLOBAL_REL, LOCAL_ENU, GLOBAL_REL_INT = 0, 1, 2, 3, 4, 6
NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF, DO_CHANGE_SPEED = 16, 19, 21, 22, 178
HOP = [Item(NAV_TAKEOFF, LOCAL_ENU, z=1.0), Item(NAV_WAYPOINT, LOCAL_ENU, x=40000, y=0, z=1.0),
       Item(NAV_LAND, LOCAL_ENU, x=40000, y=0, z=0.0)]


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    with raw_pair(tmp_path_factory.mktemp("logs")) as g:
        yield g


@pytest.fixture
def gcs(link):
    with settled(link) as g:
        yield g


@pytest.fixture(scope="module")
def home(link):
    """(lat deg, lon deg, alt m AMSL) as the FC reports it: a ground station plans on it."""
    hp = link.request(mav.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION")
    return hp.latitude / 1e7, hp.longitude / 1e7, hp.altitude / 1000


def test_home_position_without_home_is_the_documented_default(home):
    # this pair runs without --home: `python -m fc --help` says 43.5867,13.5150,100
    assert (round(home[0] * 1e7), round(home[1] * 1e7), round(home[2] * 1000)) == (435867000, 135150000, 100000)


def upload_ok(gcs, items, legacy=False):
    result, requested = gcs.upload(items, legacy)
    assert result == mav.MAV_MISSION_ACCEPTED and requested == list(range(len(items)))


def wire(gcs, legacy=False):
    return [item_wire(m) for m in gcs.download(legacy)]


def sent_wire(items, legacy):
    """What item_wire gives for ``items`` as we sent them (current = 1 on item 0)."""
    xy = (lambda v: f32_bytes(float(v))) if legacy else int
    return [(seq, it.frame, it.command, int(seq == 0), it.autocontinue, f32_bytes(it.param1), f32_bytes(it.param2),
             f32_bytes(it.param3), f32_bytes(it.param4), xy(it.x), xy(it.y), f32_bytes(it.z), 0)
            for seq, it in enumerate(items)]


def fly(gcs, items, legacy=False):
    """Upload, reset, arm, MISSION_START, wait for the landing; the flight log."""
    upload_ok(gcs, items, legacy)
    gcs.reset()
    gcs.mark()
    assert gcs.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command_long(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_ACCEPTED
    outcome, path = gcs.wait_flight_end()
    assert outcome == "landed at the end of the mission"
    return flightlog.read(path)[0]


def test_a_mission_flown_to_touchdown_reports_every_item_reached_and_stays_complete_after_landing(gcs):
    upload_ok(gcs, HOP)
    gcs.reset()
    cur = gcs.request(mav.MAVLINK_MSG_ID_MISSION_CURRENT, "MISSION_CURRENT")
    assert (cur.seq, cur.total, cur.mission_state) == (0, 3, mav.MISSION_STATE_NOT_STARTED)
    gcs.mark()
    assert gcs.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command_long(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_ACCEPTED
    seen = gcs.collect(lambda m: m.get_type() == "STATUSTEXT" and m.text.startswith("FLIGHT LOG"), 60,
                       ("MISSION_ITEM_REACHED", "MISSION_CURRENT", "STATUSTEXT"))
    assert [m.seq for _, m in seen if m.get_type() == "MISSION_ITEM_REACHED"] == [0, 1, 2]
    states = [(m.seq, m.mission_state) for _, m in seen if m.get_type() == "MISSION_CURRENT"]
    assert (2, mav.MISSION_STATE_COMPLETE) in states and mav.MISSION_STATE_ACTIVE in {s for _, s in states}
    assert states.index((2, mav.MISSION_STATE_COMPLETE)) > max(i for i, (_, s) in enumerate(states)
                                                                if s == mav.MISSION_STATE_ACTIVE)
    later = gcs.expect("MISSION_CURRENT", None, 3, "streamed after landing")   # the 1 Hz stream, disarmed
    assert (later.seq, later.total, later.mission_state) == (2, 3, mav.MISSION_STATE_COMPLETE)
    assert not gcs.armed()


def test_mission_clear_all_empties_the_mission(gcs):
    upload_ok(gcs, HOP)
    gcs.send("mission_clear_all", *gcs.target, mav.MAV_MISSION_TYPE_MISSION)
    ack = gcs.expect("MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_ACCEPTED
    assert gcs.download() == []
    cur = gcs.request(mav.MAVLINK_MSG_ID_MISSION_CURRENT, "MISSION_CURRENT")
    assert cur.total == 0xFFFF and cur.mission_state == mav.MISSION_STATE_NO_MISSION   # UINT16_MAX: none (MAVLink)
    # nothing to fly: arming in MISSION mode is refused (PX4 checks the mission when it starts)
    assert gcs.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 4) == mav.MAV_RESULT_ACCEPTED
    try:
        assert gcs.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_DENIED
    finally:   # back to HOLD for the tests after
        gcs.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3)


def test_mission_set_current_moves_the_current_item(gcs):
    four = HOP[:2] + [Item(NAV_WAYPOINT, LOCAL_ENU, x=40000, y=10000, z=1.0),
                      Item(NAV_LAND, LOCAL_ENU, x=40000, y=10000)]
    upload_ok(gcs, four)
    gcs.send("mission_set_current", *gcs.target, 2)
    cur = gcs.expect("MISSION_CURRENT", lambda m: m.seq == 2, 5, "with seq 2")
    assert cur.total == 4
    assert [m.current for m in gcs.download()] == [0, 0, 1, 0]
    assert [m.current for m in gcs.download(legacy=True)] == [0, 0, 1, 0]
    gcs.send("mission_set_current", *gcs.target, 9)                  # no item 9: nothing changes
    assert gcs.request(mav.MAVLINK_MSG_ID_MISSION_CURRENT, "MISSION_CURRENT").seq == 2


def test_a_missing_item_is_requested_again_every_half_second_five_times_then_the_upload_is_cancelled(gcs):
    upload_ok(gcs, HOP)
    old = wire(gcs)
    new = [Item(NAV_TAKEOFF, LOCAL_ENU, z=2.0), Item(NAV_WAYPOINT, LOCAL_ENU, x=0, y=0, z=2.0),
           Item(NAV_LAND, LOCAL_ENU, x=0, y=0)]
    gcs.send("mission_count", *gcs.target, len(new), mav.MAV_MISSION_TYPE_MISSION)
    first = gcs.expect(("MISSION_REQUEST_INT", "MISSION_REQUEST"))
    assert first.seq == 0
    gcs.send_item(0, new[0])
    # item 1 is "lost": we never answer its requests
    got = gcs.collect(lambda m: m.get_type() == "MISSION_ACK", 15,
                      kinds=("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"))
    requests, (t_ack, ack) = got[:-1], got[-1]
    assert [m.seq for _, m in requests] == [1] * 6, "one request and five re-requests of item 1"
    times = [t for t, _ in requests] + [t_ack]
    gaps = np.diff(times)
    # README: re-requested after 0.5 s, and cancelled 0.5 s after the fifth. Each gap is
    # timed on arrival here, so a stall of either process moves one end of it: each gap is
    # held to [0.3, 1.0] s, their mean (six of them: a stall moves it a sixth) to [0.45, 0.7] s.
    assert np.all(gaps > 0.3) and np.all(gaps < 1.0), f"gaps between requests and the cancel: {gaps}"
    assert 0.45 < gaps.mean() < 0.7, f"mean gap {gaps.mean()} s"
    assert ack.type == mav.MAV_MISSION_OPERATION_CANCELLED
    assert wire(gcs) == old                                           # the old mission kept


# (an item that must be refused, whether sent legacy, the MISSION_ACK code the README lists)
BAD = {
    "UNSUPPORTED-return_to_launch": (Item(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, MISSION), False,
                                     mav.MAV_MISSION_UNSUPPORTED),
    "UNSUPPORTED_FRAME-body_frd": (Item(NAV_WAYPOINT, mav.MAV_FRAME_BODY_FRD, x=0, y=0, z=1.0), False,
                                   mav.MAV_MISSION_UNSUPPORTED_FRAME),
    "INVALID_PARAM1-negative_loiter_time": (Item(NAV_LOITER_TIME, LOCAL_ENU, param1=-1.0, x=40000, y=0, z=1.0),
                                            False, mav.MAV_MISSION_INVALID_PARAM1),
    "INVALID_PARAM2-speed_minus_5": (Item(DO_CHANGE_SPEED, MISSION, param1=1, param2=-5.0, param3=-1), False,
                                     mav.MAV_MISSION_INVALID_PARAM2),
    "INVALID_PARAM5_X-latitude_95": (Item(NAV_WAYPOINT, GLOBAL_REL_INT, x=950_000_000, y=135_150_000, z=1.0),
                                     False, mav.MAV_MISSION_INVALID_PARAM5_X),
    "INVALID_PARAM5_X-legacy_latitude_95": (Item(NAV_WAYPOINT, GLOBAL_REL, x=95.0, y=13.515, z=1.0), True,
                                            mav.MAV_MISSION_INVALID_PARAM5_X),
    "INVALID_PARAM6_Y-longitude_200": (Item(NAV_WAYPOINT, GLOBAL_REL_INT, x=435_867_000, y=2_000_000_000, z=1.0),
                                       False, mav.MAV_MISSION_INVALID_PARAM6_Y),
    "INVALID_PARAM6_Y-legacy_longitude_200": (Item(NAV_WAYPOINT, GLOBAL_REL, x=43.5867, y=200.0, z=1.0), True,
                                              mav.MAV_MISSION_INVALID_PARAM6_Y),
    "INVALID_PARAM7-nan_altitude": (Item(NAV_WAYPOINT, LOCAL_ENU, x=40000, y=0, z=math.nan), False,
                                    mav.MAV_MISSION_INVALID_PARAM7),
}


@pytest.mark.parametrize("case", BAD)
def test_an_invalid_item_gets_its_mission_ack_code_and_the_old_mission_is_kept(gcs, case):
    bad, legacy, code = BAD[case]
    upload_ok(gcs, HOP)
    old = wire(gcs)
    takeoff, land = HOP[0], HOP[2]
    if legacy:   # the whole upload in MISSION_ITEM: local x, y in metres
        takeoff, land = takeoff, land._replace(x=4.0)
    result, requested = gcs.upload([takeoff, bad, land], legacy)
    assert result == code, f"MISSION_ACK {result}, expected {code}"
    assert requested == [0, 1]                                        # nothing asked for past the bad item
    assert wire(gcs) == old


def test_nav_loiter_time_holds_its_point_for_param1_seconds(gcs):
    point = (4.0, 1.0, 1.0)    # ENU m
    items = [Item(NAV_TAKEOFF, LOCAL_ENU, z=1.0),
             Item(NAV_LOITER_TIME, LOCAL_ENU, param1=2.0, x=40000, y=10000, z=1.0),
             Item(NAV_LAND, LOCAL_ENU, x=40000, y=10000)]
    data = fly(gcs, items)
    t, seq = data[:, COL["t_s"]], data[:, COL["seq"]]
    ref = data[:, [COL["xd_m"], COL["yd_m"], COL["zd_m"]]]
    pos = data[:, [COL["x_m"], COL["y_m"], COL["z_m"]]]
    dt = float(np.median(np.diff(t)))
    holding = (seq == 1) & np.all(np.abs(ref - point) < 1e-9, axis=1)
    assert abs(holding.sum() * dt - 2.0) <= 2 * dt, f"held {holding.sum() * dt} s"
    idx = np.flatnonzero(holding)
    assert np.all(np.diff(idx) == 1)                                  # one hold, not pieces
    assert np.linalg.norm(pos[idx[-1]] - point) < 0.03                # and the vehicle is there
    assert seq[idx[-1] + 1] == 2                                      # then the landing


# --- the float frames, sent as MISSION_ITEM_INT and as the legacy MISSION_ITEM -------------

E_L, N_L, U_L = 4.125, 1.0625, 1.5   # exact in float32 and in MISSION_ITEM_INT's metres × 1e4


def local_missions():
    enu = [Item(NAV_TAKEOFF, LOCAL_ENU, z=1.0), Item(NAV_WAYPOINT, LOCAL_ENU, x=41250, y=10625, z=U_L),
           Item(NAV_LAND, LOCAL_ENU, x=41250, y=10625, z=0.0)]
    ned_int = [Item(NAV_TAKEOFF, LOCAL_NED, z=-1.0), Item(NAV_WAYPOINT, LOCAL_NED, x=10625, y=41250, z=-U_L),
               Item(NAV_LAND, LOCAL_NED, x=10625, y=41250, z=0.0)]
    ned_float = [it._replace(x=it.x / 1e4, y=it.y / 1e4) for it in ned_int]
    return enu, ned_int, ned_float


def global_point(home):
    """A waypoint about 3.9 m East and 1.2 m North of home, as float32 degrees (what the
    legacy MISSION_ITEM can carry) and the 1e-7° integers of the same point."""
    lat0, lon0, _ = home
    lat_f = f32(lat0 + math.degrees(1.2 / R_EARTH_M))
    lon_f = f32(lon0 + math.degrees(3.9 / (R_EARTH_M * math.cos(math.radians(lat0)))))
    return lat_f, lon_f, round(lat_f * 1e7), round(lon_f * 1e7)


def global_missions(home, frame):
    lat0, lon0, alt0 = home
    lat_f, lon_f, lat7, lon7 = global_point(home)
    up = alt0 if frame == GLOBAL else 0.0            # MAV_FRAME_GLOBAL: altitude above mean sea level
    as_int = [Item(NAV_TAKEOFF, frame, x=round(lat0 * 1e7), y=round(lon0 * 1e7), z=up + 1.0),
              Item(NAV_WAYPOINT, frame, x=lat7, y=lon7, z=up + U_L), Item(NAV_LAND, frame, x=lat7, y=lon7, z=up)]
    as_float = [as_int[0]._replace(x=f32(lat0), y=f32(lon0)), as_int[1]._replace(x=lat_f, y=lon_f),
                as_int[2]._replace(x=lat_f, y=lon_f)]
    # the same place by hand on the tangent plane, as LOCAL_ENU (metres × 1e4)
    east = math.radians(lon7 / 1e7 - lon0) * R_EARTH_M * math.cos(math.radians(lat0))
    north = math.radians(lat7 / 1e7 - lat0) * R_EARTH_M
    ex, ny = round(east * 1e4), round(north * 1e4)
    enu = [Item(NAV_TAKEOFF, LOCAL_ENU, z=1.0), Item(NAV_WAYPOINT, LOCAL_ENU, x=ex, y=ny, z=U_L),
           Item(NAV_LAND, LOCAL_ENU, x=ex, y=ny, z=0.0)]
    return as_int, as_float, enu


def other_encoding(items, legacy, frame):
    """What the download in the other encoding must say: 1e-7° integers ↔ float32 degrees,
    metres × 1e4 ↔ float32 metres."""
    scale = 1e7 if frame in (GLOBAL, GLOBAL_REL) else 1e4
    if legacy:   # sent float, read as int
        return [it._replace(x=round(it.x * scale), y=round(it.y * scale)) for it in items]
    return [it._replace(x=f32(it.x / scale), y=f32(it.y / scale)) for it in items]


def check_round_trip(gcs, items, legacy, frame):
    assert wire(gcs, legacy) == sent_wire(items, legacy), "download in the upload's own encoding: byte-exact"
    assert wire(gcs, not legacy) == sent_wire(other_encoding(items, legacy, frame), not legacy)


@pytest.fixture(scope="module")
def baselines():
    return {}


def baseline(gcs, baselines, name, items):
    if name not in baselines:
        baselines[name] = fly(gcs, items)
    return baselines[name]


@pytest.mark.parametrize("legacy", [False, True], ids=["MISSION_ITEM_INT", "MISSION_ITEM"])
def test_local_ned_items_round_trip_and_fly_the_local_enu_flight_bit_for_bit(gcs, baselines, legacy):
    enu, ned_int, ned_float = local_missions()
    ned = ned_float if legacy else ned_int
    upload_ok(gcs, ned, legacy)
    check_round_trip(gcs, ned, legacy, LOCAL_NED)
    data = fly(gcs, ned, legacy)
    assert np.array_equal(data, baseline(gcs, baselines, "local", enu))


def assert_same_place(data, twin):
    """The two flights' references agree to 1e-4 m row by row (the twin's point is rounded
    to 0.1 mm, 5e-5 m a coordinate, and a straight spline leg moves its reference by no more
    than its end point moves); their states to 1 cm (the sliding-mode inner loop is not
    linear: 5e-5 m of reference became 1.6 mm of state once, measured)."""
    n = min(len(data), len(twin))
    assert abs(len(data) - len(twin)) <= 2
    ref = [COL[c] for c in ("xd_m", "yd_m", "zd_m")]
    state = [COL[c] for c in ("x_m", "y_m", "z_m")]
    worst_ref = np.max(np.abs(data[:n, ref] - twin[:n, ref]))
    worst_state = np.max(np.abs(data[:n, state] - twin[:n, state]))
    assert worst_ref < 1e-4, f"the references differ by up to {worst_ref} m"
    assert worst_state < 1e-2, f"the flown positions differ by up to {worst_state} m"


@pytest.mark.parametrize("frame", [GLOBAL_REL, GLOBAL], ids=["GLOBAL_RELATIVE_ALT", "GLOBAL"])
@pytest.mark.parametrize("legacy", [False, True], ids=["MISSION_ITEM_INT", "MISSION_ITEM"])
def test_global_items_round_trip_and_fly_to_the_same_place_as_local_enu(gcs, baselines, home, frame, legacy):
    as_int, as_float, enu = global_missions(home, frame)
    items = as_float if legacy else as_int
    upload_ok(gcs, items, legacy)
    check_round_trip(gcs, items, legacy, frame)
    data = fly(gcs, items, legacy)
    # Each encoding of the point gives the same 1e-7° integers (chosen so), and GLOBAL's AMSL
    # altitudes are home + the relative ones exactly: all four flights are one flight.
    first = baselines.setdefault("global", data)
    assert np.array_equal(data, first)
    # and it goes where its LOCAL_ENU twin, the point worked out by hand, goes
    assert_same_place(data, baseline(gcs, baselines, "global-as-enu", enu))
