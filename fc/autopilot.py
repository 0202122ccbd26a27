"""The flight-controller process: lockstep with the simulator, services for ground stations.

Simulated time advances only while a flight is active (armed and flying a plan): then each
new simulator state is answered with rotor commands. Disarmed, or armed and waiting for a
start, the FC answers nothing and the vehicle's time stands still, so every flight starts
from the same instant whatever the wall clock did — that is what makes flights repeat
bit for bit. Ground-station traffic and telemetry run on the wall clock.

Modes follow PX4's numbering (MAV_AUTOPILOT_PX4, custom_mode = main << 16 | sub << 24,
main 4 = AUTO with sub 2 TAKEOFF, 3 LOITER (hold), 4 MISSION, 6 LAND), so QGroundControl,
MAVProxy and MAVSDK drive it unmodified; MAV_CMD_DO_SET_STANDARD_MODE is understood too.
"""
from __future__ import annotations

import math
import select
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

from fc import executor
from fc import compiled_step as kernel
from fc.control import ControlModel
from fc.executor import hold_plan, land_plan, mission_plan, takeoff_plan
from fc.flight import Flight, Outcome
from fc.mission_server import MissionServer
from fc.param_store import ParamStore
from fc import telemetry
from quadlib import flightlog, frames, simlink, wire
from quadlib.spin import SPIN_S, block_in_recv, recv_blocking, recv_spinning
from quadlib import mission as M
from quadlib.params import BY_NAME, PARAMS
from quadlib.vehicle import VehicleParams

FORCE_ARM_MAGIC = 21196
AUTO, SUB_TAKEOFF, SUB_LOITER, SUB_MISSION, SUB_LAND = 4, 2, 3, 4, 6
MODE_NAMES = {SUB_TAKEOFF: "TAKEOFF", SUB_LOITER: "HOLD", SUB_MISSION: "MISSION", SUB_LAND: "LAND"}
STANDARD_MODES = {mav.MAV_STANDARD_MODE_POSITION_HOLD: SUB_LOITER, mav.MAV_STANDARD_MODE_MISSION: SUB_MISSION,
                  mav.MAV_STANDARD_MODE_LAND: SUB_LAND, mav.MAV_STANDARD_MODE_TAKEOFF: SUB_TAKEOFF}
SIM_HEARTBEAT_S = 0.5
CHORES_S = 0.001   # telemetry, mission protocol, failsafes and the GCS socket: 1 kHz is plenty


@dataclass
class Options:
    instance: int = 0
    system_id: int = 1
    outs: list = field(default_factory=list)      # extra (host, port) GCS endpoints
    home: M.Home = field(default_factory=M.Home)
    log_dir: Path = Path("runs/fc")
    gcs_default: bool = True                       # send to 127.0.0.1:14550+10I
    control_hz: float = 250.0                      # must match the simulator's
    spin_s: float = SPIN_S                         # 0 when pinned to the simulator's CPU (quadlib.spin)


def warm_up() -> None:
    """Compile (or load from numba's cache) what the loop runs compiled — the control step,
    the path spline, the lockstep frames — so a flight never waits on the compiler."""
    kernel.warm_up()
    executor.warm_up()
    wire.warm_up()


def parse_endpoint(url: str) -> tuple[str, int]:
    """'udp:HOST:PORT', 'udpout:HOST:PORT' or 'HOST:PORT' → (host, port)."""
    parts = url.split(":")
    if parts[0] in ("udp", "udpout"):
        parts = parts[1:]
    if len(parts) != 2 or not parts[1].isdigit() or not 0 < int(parts[1]) < 65536:
        raise ValueError(f"bad endpoint {url!r}: expected udp:HOST:PORT")
    return parts[0], int(parts[1])


class Autopilot:
    def __init__(self, model_params: VehicleParams, store: ParamStore, opt: Options, log=sys.stderr):
        self.model = ControlModel.from_params(model_params)
        self.params, self.opt, self.log = store, opt, log
        self.mav = mav.MAVLink(None, srcSystem=opt.system_id, srcComponent=mav.MAV_COMP_ID_AUTOPILOT1)
        self.mav.robust_parsing = True
        self.sim_mav = simlink.new_mavlink(opt.system_id, simlink.FC_COMPONENT_ID)
        self.sim_end = wire.FcEnd(self.sim_mav)   # the hot path's frames, compiled
        self.missions = MissionServer(self.mav, self.send_gcs, opt.home, self.text)
        self.boot = time.monotonic()
        self.running = True
        # vehicle state
        self.armed = False
        self.sub_mode = SUB_LOITER
        self.sample: simlink.VehicleSample | None = None
        self.flight: Flight | None = None
        self.flights_flown = 0
        self.answered_us = -1
        self.answer: bytes | None = None
        self.last_sim_s = -math.inf
        self.pending_reset = None
        self.last_gcs_s = -math.inf
        self.gcs_lost_reported = False
        self.reached = -1
        self.tele = telemetry.Scheduler()
        self._open_sockets()

    # -- sockets -------------------------------------------------------------------
    def _open_sockets(self) -> None:
        self.sim_addr = ("127.0.0.1", simlink.sim_port(self.opt.instance))
        self.sim_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sim_sock.bind(("127.0.0.1", 0))
        self.sim_sock.setblocking(False)
        self.gcs_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.gcs_sock.bind(("0.0.0.0", simlink.fc_port(self.opt.instance)))
        except OSError:
            self.gcs_sock.bind(("0.0.0.0", 0))
        self.gcs_sock.setblocking(False)
        self.endpoints: list[tuple] = list(self.opt.outs)
        if self.opt.gcs_default:
            self.endpoints.insert(0, ("127.0.0.1", simlink.gcs_port(self.opt.instance)))

    def send_gcs(self, msg) -> None:
        data = bytes(msg.pack(self.mav))
        for ep in self.endpoints:
            try:
                self.gcs_sock.sendto(data, ep)
            except OSError:
                pass  # nobody listening there (yet): UDP telemetry is fire-and-forget

    def _send_sim(self, data: bytes) -> None:
        try:
            self.sim_sock.sendto(data, self.sim_addr)
        except OSError:
            pass

    def text(self, message: str, severity: int = mav.MAV_SEVERITY_INFO) -> None:
        """STATUSTEXT to the GCS (chunked past 50 characters) and a line on stderr."""
        print(f"fc: {message}", file=self.log, flush=True)
        raw = message.encode()
        if len(raw) <= 50:
            self.send_gcs(self.mav.statustext_encode(severity, raw))
            return
        ident = (self.flights_flown * 7919 + len(raw)) % 65535 + 1
        for i in range(0, len(raw), 50):
            self.send_gcs(self.mav.statustext_encode(severity, raw[i:i + 50], ident, i // 50))
        if len(raw) % 50 == 0:
            self.send_gcs(self.mav.statustext_encode(severity, b"", ident, len(raw) // 50))

    # -- the loop ------------------------------------------------------------------
    def run(self) -> None:
        blocking = self.opt.spin_s <= 0.0   # pinned beside the simulator: wait in recvfrom (quadlib.spin)
        if blocking:
            block_in_recv(self.sim_sock, CHORES_S)
        next_sim_hb = next_chores = 0.0
        while self.running:
            now = time.monotonic()
            if self.flight is None or now >= next_chores:   # in flight: once per CHORES_S, not per step
                if now >= next_sim_hb:
                    self._send_sim(bytes(self.sim_mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR,
                                                                       mav.MAV_AUTOPILOT_PX4, 0, 0, 0).pack(self.sim_mav)))
                    next_sim_hb = now + SIM_HEARTBEAT_S
                self.tele.run_due(self, now)
                self.missions.poll(now)
                self._failsafes(now)
                self._drain(self.gcs_sock, self._on_gcs)
                next_chores = now + CHORES_S
            if self.flight is not None:  # lockstep: the next state is due within microseconds
                try:
                    got = recv_blocking(self.sim_sock) if blocking else recv_spinning(self.sim_sock, self.opt.spin_s)
                except OSError:
                    got = None
                if got is not None:
                    self._on_sim(*got)
                    continue
            wait = max(0.0, min(self.tele.next_due() - now, 0.02))
            ready, _, _ = select.select([self.sim_sock, self.gcs_sock], [], [], wait)
            if self.sim_sock in ready:
                self._drain(self.sim_sock, self._on_sim)
            if self.gcs_sock in ready:
                self._drain(self.gcs_sock, self._on_gcs)

    def _drain(self, sock, handler) -> None:
        for _ in range(64):
            try:
                data, addr = sock.recvfrom(65536, socket.MSG_DONTWAIT)
            except (BlockingIOError, ConnectionRefusedError):
                return
            except OSError:
                return
            handler(data, addr)

    # -- simulator link --------------------------------------------------------------
    def _on_sim(self, data: bytes, addr) -> None:
        found, sample = self.sim_end.read(data)   # the hot path: ODOMETRY + EXTENDED_SYS_STATE
        if found == 1:
            self._on_sample(sample)
        if found != wire.NOT_FAST:
            return
        msgs, _ = simlink.parse_datagram(self.sim_mav, data)
        odo = ext = None
        for m in msgs:
            k = m.get_type()
            if k == "ODOMETRY":
                odo = m
            elif k == "EXTENDED_SYS_STATE":
                ext = m
            elif k == "COMMAND_ACK" and m.command == mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and self.pending_reset:
                self.pending_reset["sim_ack"] = m.result
            elif k == "STATUSTEXT":
                self.text(m.text, m.severity)
        if odo is not None:
            self._on_sample(simlink.decode_sample(odo, ext.landed_state if ext else mav.MAV_LANDED_STATE_UNDEFINED))

    def _on_sample(self, s: simlink.VehicleSample) -> None:
        self.last_sim_s = time.monotonic()
        changed = self.sample is None or self.sample.landed != s.landed
        self.sample = s
        if changed:  # an event, not only a stream: fast flights stay observable
            self.tele.send_now(self, mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)
        if self.pending_reset and self.pending_reset.get("sim_ack") == 0 and s.time_usec == 0:
            self._finish_reset(mav.MAV_RESULT_ACCEPTED)
        if self.flight is None:
            return
        if s.time_usec == self.answered_us and self.answer is not None:
            self._send_sim(self.answer)    # our answer was lost: the same bits again
            return
        if s.time_usec < self.answered_us:
            return
        self._answer(s)

    def _answer(self, s: simlink.VehicleSample) -> None:
        """One lockstep step: commands for state ``s``, sent unless the flight just ended."""
        controls = self.flight.step(s)
        self.answered_us = s.time_usec
        self.answer = self.sim_end.controls(s.time_usec, controls)
        self._mission_progress()
        if self.flight.outcome is not None:
            self._end_flight()
        else:
            self._send_sim(self.answer)

    def _mission_progress(self) -> None:
        f = self.flight
        if f.in_mission and f.seq >= 0 and f.seq != self.missions.current:
            for seq in range(max(self.missions.current, self.reached + 1), f.seq):
                self.send_gcs(self.mav.mission_item_reached_encode(seq))
                self.reached = seq
            self.missions.current = f.seq
            self.tele.send_now(self, mav.MAVLINK_MSG_ID_MISSION_CURRENT)

    # -- flights -------------------------------------------------------------------
    def _position(self) -> tuple:
        return frames.pos_ned_to_enu(*self.sample.pos_ned_m)

    def _start_flight(self, plan, in_mission: bool) -> None:
        dt = 1.0 / self.opt.control_hz
        controller = self.params.make_controller(self.model, dt)
        self.flight = Flight(controller, plan, self.params.limits(), self.sample.time_usec, in_mission)
        self.missions.locked = in_mission
        self.reached = -1
        self.answered_us = -1
        self.answer = None
        self.text(f"flight {self.flights_flown + 1} started: {controller.name}, "
                  f"{'mission' if in_mission else MODE_NAMES[self.sub_mode].lower()}")
        self._answer(self.sample)  # the state we hold: the frozen clock starts again at once

    def _end_flight(self) -> None:
        f = self.flight
        self.flight = None
        self.flights_flown += 1
        self.armed = False
        self.sub_mode = SUB_LOITER
        self.missions.locked = False
        data = f.log_array()   # once: 7 ms for a figure-8
        summary = f.summary(data)
        path = self.opt.log_dir / f"instance{self.opt.instance}" / f"flight-{self.flights_flown:04d}.npy"
        meta = {"controller": f.controller.name, "outcome": summary["outcome"], "gains": _gains_dict(f),
                "control_period_s": f.controller.dt_s, "instance": self.opt.instance}
        flightlog.write(path, data, meta)
        self.last_log = path.resolve()
        severity = mav.MAV_SEVERITY_INFO if summary["completed"] else mav.MAV_SEVERITY_WARNING
        self.text(f"flight {self.flights_flown} ended: {f.outcome.value}", severity)
        tb = self._boot_ms()
        for name, value in (("IAE", summary["iae"]), ("ISE", summary["ise"]), ("ITAE", summary["itae"]),
                            ("ITSE", summary["itse"]), ("FLIGHT_T", summary["flight_time_s"]),
                            ("COMPLETED", float(summary["completed"])), ("CRASHED", float(summary["crashed"])),
                            ("DIVERGED", float(summary["diverged"])), ("FLIGHT_N", float(self.flights_flown))):
            self.send_gcs(self.mav.named_value_float_encode(tb, name.encode(), value))
        self.text(f"FLIGHT LOG {self.last_log}")
        self.tele.send_now(self, mav.MAVLINK_MSG_ID_HEARTBEAT)
        self.tele.send_now(self, mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)

    def _failsafes(self, now: float) -> None:
        if self.armed and now - self.last_sim_s > self.params.values["FS_SIM_TIMEOUT"]:
            if self.flight is not None:
                self.flight.abort(Outcome.SIM_LOST)
                self._end_flight()
            else:
                self.armed = False
            self.text("simulator link lost: motors off, disarmed", mav.MAV_SEVERITY_CRITICAL)
        if self.pending_reset and now > self.pending_reset["deadline"]:
            self._finish_reset(mav.MAV_RESULT_FAILED)
            self.text("reset failed: the simulator did not answer", mav.MAV_SEVERITY_ERROR)
        timeout = self.params.values["FS_GCS_TIMEOUT"]
        if self.flight is not None and self.last_gcs_s > -math.inf and now - self.last_gcs_s > timeout:
            if not self.gcs_lost_reported:
                self.gcs_lost_reported = True
                if self.params.values["FS_GCS_ACTION"] == 1 and self.flight.kind != "land":
                    self._set_mode(SUB_LAND)
                    self.text("GCS link lost: landing", mav.MAV_SEVERITY_WARNING)
                else:
                    self.text("GCS link lost: mission continues", mav.MAV_SEVERITY_WARNING)

    def _boot_ms(self) -> int:
        return int((time.monotonic() - self.boot) * 1000) & 0xFFFFFFFF

    # -- ground-station link ---------------------------------------------------------
    def _on_gcs(self, data: bytes, addr) -> None:
        msgs, _ = simlink.parse_datagram(self.mav, data)
        if not msgs:
            return
        if addr not in self.endpoints:
            self.endpoints.append(addr)
        self.last_gcs_s = time.monotonic()
        self.gcs_lost_reported = False
        for m in msgs:
            target = getattr(m, "target_system", None)
            if target not in (None, 0, self.opt.system_id):
                continue
            now = time.monotonic()
            if self.missions.handle(m, now):
                continue
            k = m.get_type()
            if k == "COMMAND_LONG":
                self._on_command(m.command, (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7), m)
            elif k == "COMMAND_INT":
                self._on_command(m.command, (m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z), m)
            elif k == "PARAM_REQUEST_LIST":
                for i in range(len(PARAMS)):
                    self._param_value(i)
            elif k == "PARAM_REQUEST_READ":
                name = m.param_id
                idx = m.param_index if m.param_index >= 0 else _index(name)
                if idx is not None and 0 <= idx < len(PARAMS):
                    self._param_value(idx)
            elif k == "PARAM_SET":
                self._on_param_set(m)
            elif k == "SET_MODE":
                if m.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and (m.custom_mode >> 16) & 0xFF == AUTO:
                    self._set_mode((m.custom_mode >> 24) & 0xFF)

    def _param_value(self, index: int) -> None:
        spec = PARAMS[index]
        self.send_gcs(self.mav.param_value_encode(spec.name.encode(), self.params.values[spec.name],
                                                  spec.type, len(PARAMS), index))

    def _on_param_set(self, m) -> None:
        idx = _index(m.param_id)
        if idx is None:
            self.text(f"PARAM_SET refused: unknown parameter {m.param_id}", mav.MAV_SEVERITY_WARNING)
            return
        reason = self.params.set(m.param_id, m.param_value)
        if reason:
            self.text(f"PARAM_SET refused: {reason}", mav.MAV_SEVERITY_WARNING)
        self._param_value(idx)  # the new value, or the old one when refused

    # -- commands ------------------------------------------------------------------
    def _ack(self, command: int, result: int, src) -> None:
        self.send_gcs(self.mav.command_ack_encode(command, result, 0, 0, src.get_srcSystem(), src.get_srcComponent()))

    def _on_command(self, cmd: int, p, src) -> None:
        A = mav
        handlers = {A.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm, A.MAV_CMD_MISSION_START: self._cmd_mission_start,
                    A.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff, A.MAV_CMD_NAV_LAND: self._cmd_land,
                    A.MAV_CMD_DO_SET_MODE: self._cmd_set_mode, A.MAV_CMD_DO_SET_STANDARD_MODE: self._cmd_standard_mode,
                    A.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_interval, A.MAV_CMD_REQUEST_MESSAGE: self._cmd_request,
                    A.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: lambda p: self._cmd_request((148,)),
                    A.MAV_CMD_GET_HOME_POSITION: lambda p: self._cmd_request((242,)),
                    A.MAV_CMD_DO_SET_MISSION_CURRENT: self._cmd_set_current,
                    A.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: lambda p: self._cmd_reboot(p, src)}
        handler = handlers.get(cmd)
        if handler is None:
            self._ack(cmd, A.MAV_RESULT_UNSUPPORTED, src)
            return
        result = handler(p)
        after = None
        if isinstance(result, tuple):  # (result, what to send once acknowledged)
            result, after = result
        if result is not None:
            self._ack(cmd, result, src)
        if after is not None:
            after()

    def _prearm(self, force: bool) -> str | None:
        if self.sample is None or time.monotonic() - self.last_sim_s > self.params.values["FS_SIM_TIMEOUT"]:
            return "no simulator link"
        if self.sample.crashed:
            return "the vehicle has crashed: reset it (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)"
        if not self.sample.landed:
            return "the vehicle is not on the ground"
        if self.pending_reset:
            return "a reset is in progress"
        if not force:
            return M.validate_mission(self.missions.items)
        return None

    def _cmd_arm(self, p):
        if p[0] == 1:
            if self.armed:
                return mav.MAV_RESULT_ACCEPTED
            why = self._prearm(force=p[1] == FORCE_ARM_MAGIC)
            if why:
                self.text(f"arming refused: {why}", mav.MAV_SEVERITY_CRITICAL)
                return mav.MAV_RESULT_DENIED
            self.armed = True
            self.text("armed")
            self.tele.send_now(self, mav.MAVLINK_MSG_ID_HEARTBEAT)
            if self.sub_mode == SUB_MISSION:
                self._start_mission(self.missions.current)
            return mav.MAV_RESULT_ACCEPTED
        if p[0] == 0:
            if self.flight is not None:
                in_air = not (self.sample and self.sample.landed)
                if in_air and p[1] != FORCE_ARM_MAGIC:
                    self.text("disarm refused in the air (force with 21196)", mav.MAV_SEVERITY_WARNING)
                    return mav.MAV_RESULT_DENIED
                self.flight.abort(Outcome.DISARMED)
                self._end_flight()
            self.armed = False
            return mav.MAV_RESULT_ACCEPTED
        return mav.MAV_RESULT_DENIED

    def _start_mission(self, first: int) -> None:
        plan = mission_plan(self.missions.items, self.opt.home, self._position(), self.params.speeds(), first)
        self.sub_mode = SUB_MISSION
        self._start_flight(plan, in_mission=True)

    def _cmd_mission_start(self, p):
        if not self.armed:
            return mav.MAV_RESULT_TEMPORARILY_REJECTED
        why = M.validate_mission(self.missions.items)
        if why:
            self.text(f"mission start refused: {why}", mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_DENIED
        if self.flight is not None and self.flight.in_mission:
            return mav.MAV_RESULT_ACCEPTED
        first = int(p[0]) if p[0] and 0 <= p[0] < len(self.missions.items) else 0
        self.missions.current = first
        if self.flight is None:
            self._start_mission(first)
        else:
            self.sub_mode = SUB_MISSION
            here = self.flight.last_ref.pos_m
            self.flight.set_plan(mission_plan(self.missions.items, self.opt.home, here, self.params.speeds(), first),
                                 self.answered_us, in_mission=True)
        return mav.MAV_RESULT_ACCEPTED

    def _cmd_takeoff(self, p):
        if not self.armed or self.flight is not None:
            return mav.MAV_RESULT_TEMPORARILY_REJECTED
        alt = p[6] if math.isfinite(p[6]) and p[6] > 0 else 2.0
        self.sub_mode = SUB_TAKEOFF
        self._start_flight(takeoff_plan(self._position(), alt, self.params.speeds()), in_mission=False)
        return mav.MAV_RESULT_ACCEPTED

    def _cmd_land(self, p):
        return mav.MAV_RESULT_ACCEPTED if self._set_mode(SUB_LAND) else mav.MAV_RESULT_TEMPORARILY_REJECTED

    def _set_mode(self, sub: int) -> bool:
        if sub not in MODE_NAMES:
            return False
        if sub == SUB_MISSION:
            self.sub_mode = SUB_MISSION
            if self.armed:
                return self._cmd_mission_start((0,) * 7) == mav.MAV_RESULT_ACCEPTED
            return True
        if sub == SUB_TAKEOFF:
            self.sub_mode = SUB_TAKEOFF
            return True
        self.sub_mode = sub
        if self.flight is not None:
            here = self.flight.last_ref.pos_m if self.flight.last_ref else self._position()
            plan = hold_plan(here) if sub == SUB_LOITER else land_plan(here, self.params.speeds())
            self.flight.set_plan(plan, self.answered_us, in_mission=False)
            self.missions.locked = False
        self.tele.send_now(self, mav.MAVLINK_MSG_ID_HEARTBEAT)
        return True

    def _cmd_set_mode(self, p):
        base, main, sub = int(p[0]), int(p[1]), int(p[2])
        if base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and main == AUTO and sub in MODE_NAMES:
            return mav.MAV_RESULT_ACCEPTED if self._set_mode(sub) else mav.MAV_RESULT_DENIED
        return mav.MAV_RESULT_DENIED

    def _cmd_standard_mode(self, p):
        sub = STANDARD_MODES.get(int(p[0]))
        if sub is None:
            return mav.MAV_RESULT_UNSUPPORTED
        return mav.MAV_RESULT_ACCEPTED if self._set_mode(sub) else mav.MAV_RESULT_DENIED

    def _cmd_interval(self, p):
        return mav.MAV_RESULT_ACCEPTED if self.tele.set_interval(int(p[0]), p[1]) else mav.MAV_RESULT_DENIED

    def _cmd_request(self, p):
        """The message follows its COMMAND_ACK, as the REQUEST_MESSAGE spec asks."""
        msg_id = int(p[0])
        if not self.tele.can_send(msg_id):
            return mav.MAV_RESULT_DENIED
        return mav.MAV_RESULT_ACCEPTED, lambda: self.tele.send_now(self, msg_id)

    def _cmd_set_current(self, p):
        ok = self.missions.set_current(int(p[0]))
        if ok:
            self.tele.send_now(self, mav.MAVLINK_MSG_ID_MISSION_CURRENT)
        return mav.MAV_RESULT_ACCEPTED if ok else mav.MAV_RESULT_DENIED

    def _cmd_reboot(self, p, src):
        """param1 = 1: reset the simulated vehicle to its initial state (see README)."""
        if int(p[0]) != 1:
            return mav.MAV_RESULT_UNSUPPORTED
        if self.armed:
            return mav.MAV_RESULT_TEMPORARILY_REJECTED
        self.pending_reset = {"deadline": time.monotonic() + 2.0, "src": src}
        self._send_sim(bytes(self.sim_mav.command_long_encode(simlink.SIM_SYSTEM_ID, simlink.SIM_COMPONENT_ID,
                                                              mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0,
                                                              1, 0, 0, 0, 0, 0, 0).pack(self.sim_mav)))
        return None  # acknowledged once the simulator has reset

    def _finish_reset(self, result: int) -> None:
        src = self.pending_reset["src"]
        self.pending_reset = None
        if result == mav.MAV_RESULT_ACCEPTED:
            self.answered_us, self.answer = -1, None
            self.missions.current = 0
            self.sub_mode = SUB_LOITER
            self.text("vehicle reset to its initial state")
        self._ack(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, result, src)


def _index(name: str):
    spec = BY_NAME.get(name)
    return None if spec is None else PARAMS.index(spec)


def _gains_dict(f: Flight) -> dict:
    import dataclasses

    return dataclasses.asdict(f.controller.gains)
