"""The flight controller's sans-I/O parts — vehicle state machine, mission server, parameter
server, telemetry, command table — wired as fc.autopilot wires them, but to recorders
instead of sockets and to a clock the test sets. Nothing here opens a socket or starts a
process; a test drives the parts with events and reads what they did.

A ``follower`` stands in for the simulator where a test needs flight without physics: each
new state is the flight's last reference (level, yaw as the paper's task holds it, z
clamped at the ground), so the vehicle tracks its plan exactly and no failsafe trips.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from fc.commands import FORCE_ARM_MAGIC, CommandTable
from fc.control import ControlModel
from fc.mission_server import MissionServer
from fc.param_store import ParamServer, ParamStore
from fc.state_machine import VehicleStateMachine
from fc.telemetry import Telemetry
from quadlib import frames
from quadlib import mission as M
from quadlib.simlink import VehicleSample
from quadlib.vehicle import load_vehicle

VEHICLE = load_vehicle()
HOME = M.Home()
PERIOD_US = 4000                       # 250 Hz, the README's default control rate
START_ENU = (3.0, 0.0, 0.0)            # where tests.pairs starts the simulator
LEVEL_Q = frames.quat_enu_flu_to_ned_frd(1.0, 0.0, 0.0, 0.0)   # level, nose East (yaw held at 0)
GCS = (245, 190)                       # the ground station's (system, component)

# up to 1 m, 1 m East, land: the README's valid mission (NAV_TAKEOFF first, NAV_LAND last)
HOP = [M.Item(M.NAV_TAKEOFF, M.FRAME_LOCAL_ENU, z=1.0),
       M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=4.0, y=0.0, z=1.0),
       M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=4.0, y=0.0, z=0.0)]


def sample(t_us: int = 0, pos_enu=START_ENU, vel_enu=(0.0, 0.0, 0.0), landed: bool | None = None,
           crashed: bool = False) -> VehicleSample:
    """A simulator state; on the ground (landed) when z is 0 unless told."""
    if landed is None:
        landed = pos_enu[2] <= 0.0
    return VehicleSample(time_usec=t_us, pos_ned_m=frames.pos_enu_to_ned(*pos_enu),
                         vel_ned_m_s=frames.pos_enu_to_ned(*vel_enu), q_ned_frd=LEVEL_Q,
                         rates_frd_rad_s=(0.0, 0.0, 0.0), landed=landed, crashed=crashed)


def wire(msg, system: int = GCS[0], component: int = GCS[1]):
    """``msg`` as the FC would receive it from a ground station: packed and parsed again."""
    tx = mav.MAVLink(None, srcSystem=system, srcComponent=component)
    rx = mav.MAVLink(None)
    out = rx.parse_buffer(bytes(msg.pack(tx)))
    assert out and len(out) == 1
    return out[0]


def command(cmd: int, *params: float):
    """A COMMAND_LONG from the ground station to system 1."""
    p = list(params) + [0.0] * (7 - len(params))
    return wire(mav.MAVLink(None).command_long_encode(1, 1, cmd, 0, *p))


class Parts:
    """The FC's logic, one of each part, as fc.autopilot builds it.

    Recorded: ``sent`` (every message to ground stations, COMMAND_ACKs included, in order),
    ``texts`` ((message, severity)), ``published`` (telemetry msg ids sent as events),
    ``reached`` (MISSION_ITEM_REACHED seqs), ``ended`` ((flight, number)), ``answers``
    ((time_usec, controls) sent to the simulator), ``resets`` (reset requests sent to it)."""

    def __init__(self, items=(), controller: str = "smc", **params):
        self.now = 100.0                                    # wall clock, s (the test moves it)
        self.store = ParamStore(controller)
        for name, value in params.items():
            assert self.store.set(name, value) is None, name
        self.mav = mav.MAVLink(None, srcSystem=1, srcComponent=mav.MAV_COMP_ID_AUTOPILOT1)
        self.sent, self.texts, self.published, self.reached = [], [], [], []
        self.ended, self.answers, self.resets = [], [], 0
        self.missions = MissionServer(self.mav, self.sent.append, HOME, lambda text: self.texts.append((text, 6)))
        self.missions.items = list(items)
        self.param_server = ParamServer(self.store, self.mav, self.sent.append, self.text)
        self.vehicle = VehicleStateMachine(
            self.store, self.missions, ControlModel.from_params(VEHICLE), PERIOD_US * 1e-6, HOME,
            encode_controls=lambda t_us, controls: (t_us, controls), send_sim=self.answers.append,
            reset_sim=self._reset_sim, text=self.text, publish=self._publish, item_reached=self.reached.append,
            flight_ended=lambda flight, n: self.ended.append((flight, n)), ack=self.ack)
        self.tele = Telemetry(self.mav, self.sent.append, self.vehicle, self.missions, HOME, 0, clock=lambda: self.now)
        self.commands = CommandTable(self.vehicle, self.missions, self.tele, self.ack, self.text)

    # -- the callbacks -------------------------------------------------------------
    def text(self, message: str, severity: int = mav.MAV_SEVERITY_INFO) -> None:
        self.texts.append((message, severity))

    def _publish(self, msg_id: int) -> None:
        self.published.append(msg_id)
        self.tele.send_now(msg_id)

    def _reset_sim(self) -> None:
        self.resets += 1

    def ack(self, command: int, result: int, src) -> None:
        self.sent.append(self.mav.command_ack_encode(command, result, 0, 0, src.get_srcSystem(),
                                                     src.get_srcComponent()))

    # -- driving -------------------------------------------------------------------
    def feed(self, s: VehicleSample, dt_s: float = 0.0) -> None:
        """The simulator's state ``s`` arrives ``dt_s`` of wall time after the last event."""
        self.now += dt_s
        self.vehicle.on_sample(s, self.now)

    def tick(self, dt_s: float) -> None:
        self.now += dt_s
        self.vehicle.tick(self.now)

    def send(self, msg):
        """A ground-station message, dispatched as fc.autopilot does; returns what was sent back."""
        before = len(self.sent)
        self.vehicle.on_gcs_heard(self.now)
        for service in (self.missions, self.param_server, self.commands):
            if service.handle(msg, self.now):
                break
        return self.sent[before:]

    def command(self, cmd: int, *params: float) -> int:
        """COMMAND_LONG → the result of its one COMMAND_ACK."""
        acks = [m for m in self.send(command(cmd, *params)) if m.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1 and acks[0].command == cmd, acks
        return acks[0].result

    def ready(self) -> None:
        """The simulator's first state, on the ground at the start: the FC hears its simulator."""
        self.feed(sample(0))

    def arm(self, force: bool = False) -> int:
        return self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, FORCE_ARM_MAGIC if force else 0)

    def heartbeat(self):
        return self.tele.builders[mav.MAVLINK_MSG_ID_HEARTBEAT]()

    def texts_with(self, words: str) -> list:
        return [t for t, _ in self.texts if words in t]

    # -- the follower simulator ----------------------------------------------------
    def follow(self, steps: int, dt_s: float = 0.0) -> None:
        """``steps`` control periods of a vehicle that is exactly where its reference was
        (or until the flight ends)."""
        for _ in range(steps):
            f = self.vehicle.flight
            if f is None:
                return
            x, y, z = f.last_ref.pos_m
            vx, vy, vz = f.last_ref.vel_m_s
            on_ground = z <= 0.0
            s = sample(self.vehicle.answered_us + PERIOD_US, (x, y, max(z, 0.0)),
                       (vx, vy, 0.0 if on_ground else vz), landed=on_ground)
            self.feed(s, dt_s)

    def follow_until(self, done, limit_s: float = 120.0, dt_s: float = 0.0) -> None:
        for _ in range(int(limit_s * 1e6 / PERIOD_US)):
            if done():
                return
            self.follow(1, dt_s)
        raise AssertionError(f"not done within {limit_s} s of simulated time")


def t_s(parts: Parts) -> float:
    """Simulated seconds since the flight began."""
    f = parts.vehicle.flight
    return (parts.vehicle.answered_us - f.t0_us) * 1e-6


def dist(a, b) -> float:
    return math.dist(a, b)
