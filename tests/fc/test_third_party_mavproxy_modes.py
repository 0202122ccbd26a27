"""GIVEN a real sitl + fc pair flying in real time WHEN MAVProxy 1.8 (through its prompt, as a
user types) asks for OFFBOARD without setpoints, arms without a mission, takes off and
returns to launch THEN it is flown as PX4 would be: COMMAND_ACKs ACCEPTED, TAKEOFF then
LOITER at the altitude, the flight ends at home on the ground (read from the FC's log, the
vehicle's x/y/z), and the refused OFFBOARD is told in MAVProxy's console with its reason.

MAVProxy 1.8's mode names (``mode RTL``, ``RTL``) fail for a PX4 vehicle inside MAVProxy
itself: its mode module hands pymavlink 2.4.50's ``set_mode`` the (base, main, sub) tuple of
``px4_map``, which packs it as param1 ("ERROR in command: required argument is not a
float"), nothing is sent. So modes go as MAVProxy's ``long`` command, as a user would work
around it."""
from __future__ import annotations

from quadlib import flightlog
from quadlib.flightlog import COL
from quadlib.simlink import gcs_port
from tests import mavproxy
from tests.pairs import pair


def test_mavproxy_arms_without_a_mission_takes_off_returns_home_and_is_told_why_offboard_is_refused(tmp_path,
                                                                                                      instance):
    with pair(instance, tmp_path, sim_args=("--speedup", "1"), connect=False):
        lines = mavproxy.timed_session(gcs_port(instance), [   # each step once MAVProxy printed the last one's answer
            ("online system 1", "long DO_SET_MODE 1 6 0"),   # OFFBOARD with no setpoints streaming: refused, with the reason
            ("DO_SET_MODE: ", "arm throttle"),               # no mission: PX4 arms in HOLD all the same
            ("COMPONENT_ARM_DISARM: ", "takeoff 2"),         # param7 2 m AMSL is below home: MIS_TAKEOFF_ALT, 2.5 m
            ("NAV_TAKEOFF: ", ""),
            (7.0, "long NAV_RETURN_TO_LAUNCH"),              # up to 5 m, 3 m home, 5 m down: ≈ 25 s
            ("flight 1 ended", "")], tmp_path, wait_s=60.0)
    out = "\n".join(text for _, text in lines)
    acks = [ln.split("Got COMMAND_ACK: ")[1].strip() for ln in out.splitlines() if "Got COMMAND_ACK: " in ln]
    assert "COMPONENT_ARM_DISARM: ACCEPTED" in acks and "NAV_TAKEOFF: ACCEPTED" in acks, out
    assert "OFFBOARD refused: no setpoint in the last 0.5 s" in out, out
    assert out.index("Mode TAKEOFF") < out.index("Mode LOITER", out.index("Mode TAKEOFF")), out   # at altitude: LOITER
    assert "DO_SET_MODE: DENIED" in acks and "NAV_RETURN_TO_LAUNCH: ACCEPTED" in acks, out
    assert "Mode RTL" in out and "flight 1 ended" in out, out
    log, = sorted(tmp_path.glob("instance*/flight-*.npy"))
    data, meta = flightlog.read(log)
    top = data[:, COL["z_m"]].max()
    assert abs(top - 5.0) < 0.2, top                                   # RTL_RETURN_ALT
    end = data[-1]
    assert abs(end[COL["x_m"]]) < 0.1 and abs(end[COL["y_m"]]) < 0.1 and end[COL["z_m"]] < 0.1, end[:4]
