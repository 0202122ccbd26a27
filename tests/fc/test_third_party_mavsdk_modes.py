"""GIVEN a real sitl + fc pair flying in real time (``--speedup 1``) WHEN MAVSDK (the PyPI
``mavsdk`` package, its own MAVLink stack in C++) flies it the way MAVSDK scripts fly PX4 —
Action arm/takeoff/land, takeoff altitude, return_to_launch, goto_location, Offboard
position setpoints — THEN each does what it does on PX4, positions read back through
MAVSDK's own telemetry and checked against the points commanded."""
from __future__ import annotations

import math
import time

import pytest
from mavsdk.plugins.action import Action, ActionError, ActionResult, OrbitYawBehavior
from mavsdk.plugins.offboard import Offboard, PositionNedYaw
from mavsdk.plugins.telemetry import FlightMode, Telemetry

from quadlib import mission as M
from tests.fc.test_third_party_mavsdk import arm_when_ready, wait_until
from tests.mavsdk_session import session

HOME = M.Home()
START_NED = (0.0, 3.0, 0.0)          # tests.pairs starts the simulator 3 m East of home
REALTIME = ("--speedup", "1")
# Measured (SMC defaults, real time, LOCAL_POSITION_NED at 10 Hz through MAVSDK): a second after
# each offboard corner the vehicle sat 6-11 mm from it, flew the 2 m sides within 3.6 cm of the
# straight line and the height; a goto settled within 9 mm, RTL ended 0.03 mm from home. 0.1 m
# (0.2 m while moving) leaves a margin of 3-10 for a loaded machine's timing, yet a wrong point,
# frame or sign — metres off, the square's side is 2 m — cannot pass.
HOLD_TOL_M = 0.1


def mavsdk_on(instance, tmp_path):
    return session(instance, tmp_path, (Action, Telemetry, Offboard), sim_args=REALTIME)


def ned(telemetry) -> tuple:
    p = telemetry.position_velocity_ned().position
    return p.north_m, p.east_m, p.down_m


def holds_at(telemetry, point, seconds: float) -> bool:
    """Within HOLD_TOL_M of ``point`` (NED, m) within ``seconds``."""
    return wait_until(lambda: math.dist(ned(telemetry), point) < HOLD_TOL_M, seconds)


def take_off(action, telemetry, height_m: float) -> None:
    arm_when_ready(action)
    action.takeoff()
    assert wait_until(lambda: telemetry.flight_mode() == FlightMode.TAKEOFF, 3)
    # climb Δz / MIS_TAKEOFF_SPD (0.5 m/s) of real time, then AUTO.LOITER (MAVSDK: HOLD) at the altitude
    assert wait_until(lambda: telemetry.flight_mode() == FlightMode.HOLD, height_m / 0.5 + 3)
    assert holds_at(telemetry, (START_NED[0], START_NED[1], -height_m), 3), ned(telemetry)


def lands(action, telemetry) -> None:
    action.land()
    assert wait_until(lambda: not telemetry.in_air(), 30)
    assert wait_until(lambda: not telemetry.armed(), 5)


def test_mavsdk_sets_the_takeoff_altitude_arms_takes_off_holds_in_loiter_and_lands(tmp_path, instance):
    with mavsdk_on(instance, tmp_path) as (action, telemetry, _):
        assert action.get_takeoff_altitude() == 2.5                    # PX4's default MIS_TAKEOFF_ALT
        action.set_takeoff_altitude(2.0)
        assert action.get_takeoff_altitude() == 2.0
        take_off(action, telemetry, 2.0)
        time.sleep(2.0)
        assert telemetry.flight_mode() == FlightMode.HOLD and telemetry.in_air()
        assert holds_at(telemetry, (START_NED[0], START_NED[1], -2.0), 1)
        lands(action, telemetry)


def test_mavsdk_return_to_launch_ends_at_home_on_the_ground_disarmed(tmp_path, instance):
    with mavsdk_on(instance, tmp_path) as (action, telemetry, _):
        take_off(action, telemetry, 2.5)
        action.return_to_launch()
        assert wait_until(lambda: telemetry.flight_mode() == FlightMode.RETURN_TO_LAUNCH, 3)
        top = 0.0
        end = time.monotonic() + 40
        while telemetry.armed() and time.monotonic() < end:
            top = max(top, -ned(telemetry)[2])
            time.sleep(0.05)
        assert not telemetry.armed() and not telemetry.in_air()
        assert abs(top - 5.0) < HOLD_TOL_M * 2                          # it climbed to RTL_RETURN_ALT first
        n, e, d = ned(telemetry)
        assert math.hypot(n, e) < HOLD_TOL_M and abs(d) < 0.05, (n, e, d)   # home, on the ground


def test_mavsdk_goto_location_reaches_the_point_and_holds(tmp_path, instance):
    with mavsdk_on(instance, tmp_path) as (action, telemetry, _):
        take_off(action, telemetry, 2.5)
        lat, lon = HOME.to_global(6.0, 4.0)                            # 6 m East, 4 m North of home
        action.goto_location(lat, lon, HOME.alt_m + 3.0, 0.0)
        assert holds_at(telemetry, (4.0, 6.0, -3.0), 15), ned(telemetry)
        assert telemetry.flight_mode() == FlightMode.HOLD
        time.sleep(1.0)
        assert holds_at(telemetry, (4.0, 6.0, -3.0), 0.5)
        # an orbit is not flown here: MAVSDK hears COMMAND_ACK UNSUPPORTED, the vehicle holds on
        statuses = []
        telemetry.subscribe_status_text(lambda status, _: statuses.append(status.text))
        with pytest.raises(ActionError) as refused:
            action.do_orbit(3.0, 1.0, OrbitYawBehavior.HOLD_INITIAL_HEADING, lat, lon, HOME.alt_m + 3.0)
        assert refused.value.result == ActionResult.UNSUPPORTED
        assert wait_until(lambda: any("DO_ORBIT is not supported" in t for t in statuses), 3), statuses
        assert holds_at(telemetry, (4.0, 6.0, -3.0), 0.5) and telemetry.flight_mode() == FlightMode.HOLD
        lands(action, telemetry)


def test_mavsdk_offboard_flies_a_square_of_position_setpoints(tmp_path, instance):
    height = 2.5
    corners = [(2.0, 3.0), (2.0, 5.0), (0.0, 5.0), (0.0, 3.0)]      # a 2 m square, NED north/east
    with mavsdk_on(instance, tmp_path) as (action, telemetry, offboard):
        take_off(action, telemetry, height)
        offboard.set_position_ned(PositionNedYaw(START_NED[0], START_NED[1], -height, 0.0))
        offboard.start()
        assert wait_until(lambda: telemetry.flight_mode() == FlightMode.OFFBOARD, 3)
        previous = (START_NED[0], START_NED[1])
        for north, east in corners:
            offboard.set_position_ned(PositionNedYaw(north, east, -height, 90.0))
            worst, end = 0.0, time.monotonic() + 3.57 + 3.0                # 2 m at 1 m/s on the ramp: 3.57 s
            while time.monotonic() < end and math.dist(ned(telemetry), (north, east, -height)) >= HOLD_TOL_M:
                n, e, d = ned(telemetry)
                # off the straight side: the distance across it, and the height
                across = abs((north - previous[0]) * (e - previous[1]) - (east - previous[1]) * (n - previous[0])) / 2.0
                worst = max(worst, across, abs(d + height))
                time.sleep(0.05)
            assert math.dist(ned(telemetry), (north, east, -height)) < HOLD_TOL_M, (north, east, ned(telemetry))
            assert worst < 2 * HOLD_TOL_M, worst
            previous = (north, east)
        offboard.stop()
        assert wait_until(lambda: telemetry.flight_mode() == FlightMode.HOLD, 3)
        assert holds_at(telemetry, (START_NED[0], START_NED[1], -height), 2)
        lands(action, telemetry)
