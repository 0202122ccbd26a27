"""The flight-controller process's I/O shell: sockets, MAVLink in and out, scheduling.

It only moves bytes and time. Each simulator datagram becomes a sample for the vehicle
state machine (fc.state_machine), which answers it in lockstep while a flight is active;
ground-station messages go to the mission server, the parameter server, the command
table and the read-only MAVFTP server of the flight logs (fc.mission_server, fc.param_store,
fc.commands, fc.ftp); telemetry (fc.telemetry),
failsafes and mission timeouts run on the wall clock, once per CHORES_S in flight. Those
parts hold the logic and none of them touches a socket or reads the clock.

Simulated time advances only while a flight is active, so every flight starts from the
same instant whatever the wall clock did: that is what makes flights repeat bit for bit.
Send and receive errors are counted, the first of each kind reported on stderr, the counts
printed at exit (``counts``), as the simulator does.
"""
from __future__ import annotations

import dataclasses
import errno
import os
import select
import socket
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fc import compiled_step as kernel
from fc import executor, lockstep
from fc.authority import Authority
from fc.commands import CommandTable
from fc.control import ControlModel
from fc.flight import Flight
from fc.ftp import FtpServer, log_folder
from fc.mission_server import MissionServer
from fc.param_store import ParamServer, ParamStore
from fc.state_machine import VehicleStateMachine
from fc.telemetry import Telemetry, TextChunks
from quadlib import flightlog, simlink, udp, wire
from quadlib import mission as M
from quadlib.spin import SPIN_S, block_in_recv, recv_blocking, recv_spinning
from quadlib.vehicle import VehicleParams

SIM_HEARTBEAT_S = 0.5
MAX_PEERS = 16        # ground stations learned by their datagrams, beside the fixed endpoints
PEER_SILENCE_S = 10.0  # a learned ground station silent this long is no longer sent telemetry
CHORES_S = 0.001   # telemetry, mission protocol, failsafes and the GCS socket: 1 kHz is plenty
LINKS = {"sim": "simulator", "gcs": "ground stations"}


@dataclass
class Options:
    instance: int = 0
    system_id: int = 1
    outs: list = field(default_factory=list)      # extra (host, port) GCS endpoints
    home: M.Home = field(default_factory=M.Home)
    log_dir: Path = Path("runs/fc")
    gcs_default: bool = True                       # send to 127.0.0.1:14550+10I
    control_hz: float = simlink.CONTROL_HZ         # must match the simulator's
    listen: str = "127.0.0.1"                      # the address the GCS socket binds (loopback unless asked)
    spin_s: float = SPIN_S                         # 0 when pinned to the simulator's CPU (quadlib.spin)
    signing_key: bytes | None = None               # MAVLink 2 signing: obey only writes signed with it


def warm_up() -> None:
    """Compile (or load from numba's cache) what the loop runs compiled — the control step,
    the path spline, the lockstep frames — so a flight never waits on the compiler."""
    kernel.warm_up()
    lockstep.warm_up()
    executor.warm_up()
    wire.warm_up()
    udp.warm_up()


def parse_endpoint(url: str) -> tuple[str, int]:
    """'udp:HOST:PORT', 'udpout:HOST:PORT' or 'HOST:PORT' → (host, port)."""
    parts = url.split(":")
    if parts[0] in ("udp", "udpout"):
        parts = parts[1:]
    if len(parts) != 2 or not parts[1].isdigit() or not 0 < int(parts[1]) < 65536:
        raise ValueError(f"bad endpoint {url!r}: expected udp:HOST:PORT")
    return parts[0], int(parts[1])


class InstanceBusy(RuntimeError):
    """The instance's ports are taken: the process says so and exits."""


class Autopilot:
    """The process: two UDP sockets and the loop around the parts that hold the logic."""

    def __init__(self, model_params: VehicleParams, store: ParamStore, opt: Options, log=sys.stderr):
        self.opt, self.log = opt, log
        self.running = True
        self.counts: Counter = Counter()    # send and receive errors, by kind
        self._warned: set = set()
        self.mav = mav.MAVLink(None, srcSystem=opt.system_id, srcComponent=mav.MAV_COMP_ID_AUTOPILOT1)
        self.mav.robust_parsing = True
        self.sim_mav = simlink.new_mavlink(opt.system_id, simlink.FC_COMPONENT_ID)
        self.sim_end = wire.FcEnd(self.sim_mav)   # the hot path's frames, compiled
        # the compiled loop's buffers (fc.lockstep.serve_leg): datagram, sender, its
        # length, the clock, the last state answered
        self._serve_buffers = (np.zeros(65536, np.uint8), np.zeros(udp.SOCKADDR_BYTES, np.uint8),
                               np.zeros(1, np.uint32), np.zeros(2, np.int64), np.zeros(15))
        self._open_sockets()
        self.text_chunks = TextChunks()
        self.missions = MissionServer(self.mav, self.send_gcs, opt.home, self.text)
        self.param_server = ParamServer(store, self.mav, self.send_gcs, self.text)
        self.vehicle = VehicleStateMachine(
            store, self.missions, ControlModel.from_params(model_params), 1.0 / opt.control_hz, opt.home,
            encode_controls=self.sim_end.controls, send_sim=self._send_sim, reset_sim=self._reset_sim,
            text=self.text, publish=self._publish, item_reached=self._item_reached,
            flight_ended=self._report_flight, ack=self._ack)
        self.tele = Telemetry(self.mav, self.send_gcs, self.vehicle, self.missions, opt.home, opt.instance)
        self.commands = CommandTable(self.vehicle, self.missions, self.tele, self._ack, self.text)
        self.ftp = FtpServer(self.mav, self.send_gcs, log_folder(opt.log_dir, opt.instance))   # the flight logs, read-only
        self.services = (self.missions, self.param_server, self.commands, self.ftp)   # each: handle(msg, now) -> bool
        self.authority = Authority(self.mav, self.vehicle, ack=self._ack, param_echo=self.param_server.echo,
                                   mission_ack=self.missions.ack, text=self.text, key=opt.signing_key)
        self.last_log: Path | None = None

    # -- sockets -------------------------------------------------------------------
    def _open_sockets(self) -> None:
        self.sim_addr = ("127.0.0.1", simlink.sim_port(self.opt.instance))
        self._sim_sockaddr = udp.sockaddr(*self.sim_addr)
        self.sim_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sim_sock.bind(("127.0.0.1", 0))
        self.sim_sock.setblocking(False)
        self.gcs_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        port = simlink.fc_port(self.opt.instance)
        try:
            self.gcs_sock.bind((self.opt.listen, port))
        except OSError as exc:   # a second FC on this instance must not start on some other port
            self.sim_sock.close()
            self.gcs_sock.close()
            raise InstanceBusy(f"instance {self.opt.instance}: cannot listen on udp {self.opt.listen}:{port} "
                               f"({exc.strerror or exc}): is another flight controller running on it?") from None
        self.gcs_sock.setblocking(False)
        self.endpoints: list[tuple] = list(self.opt.outs)   # fixed: sent to whatever they say
        if self.opt.gcs_default:
            self.endpoints.insert(0, ("127.0.0.1", simlink.gcs_port(self.opt.instance)))
        self.peers: dict[tuple, float] = {}   # learned: address → when last heard (bounded, forgotten when silent)

    def warn(self, kind: str, text: str) -> None:
        """Count an error of ``kind``; the first of each kind is told on stderr."""
        self.counts[kind] += 1
        if kind not in self._warned:
            self._warned.add(kind)
            print(f"fc: warning: {text} (further ones are only counted)", file=self.log, flush=True)

    def send_gcs(self, msg) -> None:
        data = simlink.packed(self.mav, msg)
        for ep in (*self.endpoints, *self.peers):
            try:
                self.gcs_sock.sendto(data, ep)
            except OSError as exc:   # UDP telemetry is fire-and-forget, but not silently
                self.warn("send_gcs", f"cannot send to ground station {ep[0]}:{ep[1]}: {exc.strerror or exc}")

    def _send_sim(self, data: bytes) -> None:
        try:
            self.sim_sock.sendto(data, self.sim_addr)
        except OSError as exc:
            self.warn("send_sim", f"cannot send to the simulator {self.sim_addr[1]}: {exc.strerror or exc}")

    def _reset_sim(self) -> None:
        self._send_sim(simlink.packed(self.sim_mav, self.sim_mav.command_long_encode(
            simlink.SIM_SYSTEM_ID, simlink.SIM_COMPONENT_ID, mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0, 1, 0, 0, 0, 0, 0, 0)))

    def text(self, message: str, severity: int = mav.MAV_SEVERITY_INFO) -> None:
        """STATUSTEXT to the GCS (chunked past 50 characters) and a line on stderr."""
        print(f"fc: {message}", file=self.log, flush=True)
        for text, ident, seq in self.text_chunks.split(message):
            self.send_gcs(self.mav.statustext_encode(severity, text, ident, seq))

    def _publish(self, msg_id: int) -> None:
        self.tele.send_now(msg_id)

    def _item_reached(self, seq: int) -> None:
        self.send_gcs(self.mav.mission_item_reached_encode(seq))

    def _ack(self, command: int, result: int, src) -> None:
        self.send_gcs(self.mav.command_ack_encode(command, result, 0, 0, src.get_srcSystem(), src.get_srcComponent()))

    def _report_flight(self, f: Flight, number: int) -> None:
        """The end of flight ``number``: its log file, STATUSTEXTs and NAMED_VALUE_FLOATs (README)."""
        data = f.log_array()   # once: 7 ms for a figure-8
        summary = f.summary(data)
        path = log_folder(self.opt.log_dir, self.opt.instance) / f"flight-{number:04d}.npy"
        meta = {"controller": f.controller.name, "outcome": summary["outcome"],
                "gains": dataclasses.asdict(f.controller.gains), "control_period_s": f.controller.dt_s,
                "instance": self.opt.instance}
        flightlog.write(path, data, meta)
        self.last_log = path.resolve()
        self.text(f"flight {number} ended: {f.outcome.value}", f.outcome.severity(f.kind))
        tb = self.tele.boot_ms()
        for name, value in (("IAE", summary["iae"]), ("ISE", summary["ise"]), ("ITAE", summary["itae"]),
                            ("ITSE", summary["itse"]), ("FLIGHT_T", summary["flight_time_s"]),
                            ("COMPLETED", float(summary["completed"])), ("CRASHED", float(summary["crashed"])),
                            ("DIVERGED", float(summary["diverged"])), ("FLIGHT_N", float(number))):
            self.send_gcs(self.mav.named_value_float_encode(tb, name.encode(), value))
        self.text(f"FLIGHT LOG {self.last_log}")

    # -- the loop ------------------------------------------------------------------
    def run(self) -> None:
        vehicle, sim_sock = self.vehicle, self.sim_sock
        blocking = self.opt.spin_s <= 0.0   # pinned beside the simulator: wait in recvfrom (quadlib.spin)
        if blocking:
            block_in_recv(sim_sock, CHORES_S)
        serving = blocking and udp.AVAILABLE   # then path legs are flown in the compiled loop (_serve)
        next_sim_hb = next_chores = 0.0
        while self.running:
            now = time.monotonic()
            if vehicle.flight is None or now >= next_chores:   # in flight: once per CHORES_S, not per step
                if now >= next_sim_hb:
                    self._send_sim(simlink.packed(self.sim_mav, self.sim_mav.heartbeat_encode(
                        mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0)))
                    next_sim_hb = now + SIM_HEARTBEAT_S
                self.tele.run_due(now)
                self._forget_silent_peers(now)
                self.missions.poll(now)
                vehicle.tick(now)
                self._drain(self.gcs_sock, self._on_gcs, "gcs")
                next_chores = now + CHORES_S
            if vehicle.flight is not None:  # lockstep: the next state is due within microseconds
                served = self._serve(next_chores) if serving else None
                if served:
                    continue
                if served is None:
                    try:
                        got = recv_blocking(sim_sock) if blocking else recv_spinning(sim_sock, self.opt.spin_s)
                    except OSError as exc:
                        self._recv_error("sim", exc)
                        got = None
                    if got is not None:
                        self._on_sim(*got)
                        continue
            wait = max(0.0, min(self.tele.next_due() - now, 0.02))
            ready, _, _ = select.select([sim_sock, self.gcs_sock], [], [], wait)
            if sim_sock in ready:
                self._drain(sim_sock, self._on_sim, "sim")
            if self.gcs_sock in ready:
                self._drain(self.gcs_sock, self._on_gcs, "gcs")

    def _serve(self, until_s: float) -> bool | None:
        """The simulator's datagrams answered in the compiled loop until ``until_s``
        (VehicleStateMachine.serve), a datagram it leaves going to _on_sim as recv would
        have given it: True when something was received; False when nothing was (a timeout,
        a socket error: told as _recv_error tells it); None when the loop cannot take the
        flight now (the interpreter's recv then)."""
        r = self.vehicle.serve(self.sim_end, self.sim_sock.fileno(), self._serve_buffers, self._sim_sockaddr, until_s)
        if r is None:
            return None
        why, value = r
        if why == udp.LEFT:
            rx, src = self._serve_buffers[:2]
            self._on_sim(rx[:value].tobytes(), udp.address(src))
        elif why == udp.SEND_FAILED:
            self.warn("send_sim", f"cannot send to the simulator {self.sim_addr[1]}: {os.strerror(value)}")
        elif why == udp.RECV_FAILED:
            if value not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EINTR):
                self._recv_error("sim", OSError(value, os.strerror(value)))
            return False
        return True

    def _drain(self, sock, handler, link: str) -> None:
        """Up to 64 waiting datagrams of ``link`` ('sim' or 'gcs') to ``handler``."""
        for _ in range(64):
            try:
                data, addr = sock.recvfrom(65536, socket.MSG_DONTWAIT)
            except BlockingIOError:
                return
            except OSError as exc:
                self._recv_error(link, exc)
                return
            handler(data, addr)

    def _recv_error(self, link: str, exc: OSError) -> None:
        if isinstance(exc, ConnectionRefusedError):   # an ICMP port unreachable for something we sent
            self.warn(f"refused_{link}", f"a datagram to the {LINKS[link]} was refused (nobody listening there)")
        else:
            self.warn(f"recv_{link}", f"cannot receive from the {LINKS[link]}: {exc.strerror or exc}")

    # -- simulator link --------------------------------------------------------------
    def _on_sim(self, data: bytes, addr) -> None:
        end, now = self.sim_end, time.monotonic()
        # the hot path: ODOMETRY + EXTENDED_SYS_STATE answered in one compiled call, or read
        found, stamp, answered = self.vehicle.on_frame(data, end, now)
        if answered:
            return
        if found == 1:
            if not self.vehicle.on_state(stamp, end.state, now):
                self.vehicle.on_sample(end.sample(stamp), now)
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
            elif k == "COMMAND_ACK" and m.command == mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
                self.vehicle.on_sim_reset_ack(m.result)
            elif k == "STATUSTEXT":
                self.text(m.text, m.severity)
        if odo is not None:
            sample = simlink.decode_sample(odo, ext.landed_state if ext else mav.MAV_LANDED_STATE_UNDEFINED)
            self.vehicle.on_sample(sample, time.monotonic())

    # -- ground-station link ---------------------------------------------------------
    def _on_gcs(self, data: bytes, addr) -> None:
        msgs, _ = simlink.parse_datagram(self.mav, data)
        if not msgs:
            return
        now = time.monotonic()
        trusted = self.authority.heard_from_trusted(msgs, addr)
        if addr not in self.endpoints:   # with a key, an unsigned sender never pushes a signed one out
            self._learn_peer(addr, now, displace=trusted or not self.authority.signed)
        if trusted:
            self.vehicle.on_gcs_heard(now)
        for m in msgs:
            target = getattr(m, "target_system", None)
            if target not in (None, 0, self.opt.system_id) or m.get_srcSystem() == self.opt.system_id:
                continue   # not ours, or claims to come from us: our own signed frames sent back
            try:
                if not self.authority.admit(m, addr, now):
                    continue
                was_armed = self.vehicle.armed
                for service in self.services:
                    if service.handle(m, now):
                        break
                self.authority.after(m, addr, now, was_armed)
            except Exception as exc:  # noqa: BLE001 — the last line of defence: one datagram never ends a flight
                self.warn("handler_error", f"a {m.get_type()} from {addr[0]}:{addr[1]} raised "
                                           f"{type(exc).__name__}: {exc}; it was dropped")

    def _learn_peer(self, addr, now: float, displace: bool = True) -> None:
        """Telemetry goes to whoever talks to us, as PX4 does, but to at most MAX_PEERS of them,
        the most recently heard (the dict is kept in the order they were last heard); a new
        peer that may not ``displace`` others is taken only while there is room."""
        if not displace and addr not in self.peers and len(self.peers) >= MAX_PEERS:
            return
        self.peers.pop(addr, None)
        self.peers[addr] = now
        while len(self.peers) > MAX_PEERS:
            del self.peers[next(iter(self.peers))]

    def _forget_silent_peers(self, now: float) -> None:
        while self.peers and next(iter(self.peers.values())) < now - PEER_SILENCE_S:
            del self.peers[next(iter(self.peers))]
