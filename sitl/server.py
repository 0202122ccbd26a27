"""The simulator's lockstep MAVLink loop: the thin I/O shell around sitl.world.

Simulated time advances only when the flight controller answers the current state
(HIL_ACTUATOR_CONTROLS stamped with that state's time): one answer, one control period.
Older stamps are duplicates and ignored; a silence longer than ``resend_s`` of wall time
re-sends the current state, so a datagram lost either way costs time, never bits.
Pacing (``speedup``) only delays sends; it never changes what is computed.
"""
from __future__ import annotations

import errno
import math
import os
import random
import select
import socket
import sys
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np

from quadlib import fastlink, simlink, udp
from quadlib.jit import COMPILED
from quadlib.spin import SPIN_S, block_in_recv, recv_blocking, recv_spinning
from sitl import kernel, telemetry
from sitl.world import Contact, SimVehicle

HEARTBEAT_PERIOD_S = 1.0
DRIVER_HOLD_S = 0.5   # after its last controls, the peer that flies the vehicle keeps it this long
SERVE_S = 0.05        # the compiled loop comes back to the interpreter at least this often (signals)


@dataclass
class ServerOptions:
    control_hz: float = simlink.CONTROL_HZ
    speedup: float = 0.0          # 0: as fast as the loop allows; 1: real time
    resend_s: float = 0.010
    loss: float = 0.0             # injected datagram loss, each direction, for tests
    loss_seed: int = 0
    spin_s: float = SPIN_S        # 0 when pinned to the flight controller's CPU (quadlib.spin)


class LockstepServer:
    def __init__(self, vehicle: SimVehicle, sock: socket.socket, options: ServerOptions, log=sys.stderr):
        if not (options.control_hz > 0 and math.isfinite(options.control_hz)):
            raise ValueError(f"control rate must be a positive number of Hz, got {options.control_hz!r}")
        self.vehicle, self.sock, self.opt, self.log = vehicle, sock, options, log
        self.period_us = round(1e6 / options.control_hz)
        self.mav = simlink.new_mavlink(simlink.SIM_SYSTEM_ID, simlink.SIM_COMPONENT_ID)
        # refusals to a stranger count their own sequence: the driver's frames keep theirs unbroken
        self._stranger_mav = simlink.new_mavlink(simlink.SIM_SYSTEM_ID, simlink.SIM_COMPONENT_ID)
        self.counts: Counter = Counter()
        self._warned: set = set()
        self._loss = random.Random(options.loss_seed)
        self.peer = None
        self.driver, self._driven_at = None, 0.0   # who sends the controls, and when it last did
        self.running = True
        # the compiled period (sitl.kernel.lockstep_step) serves every clean step in flight;
        # noise and injected loss draw random numbers, so they keep the Python path
        self._compiled = COMPILED and not options.loss and not telemetry.noisy(vehicle)
        self._steps = vehicle.steps(self.period_us * 1e-6)
        self._tx = np.zeros(512, np.uint8)
        # blocking and unpaced, the loop itself is compiled while the vehicle flies in still
        # air (sitl.kernel.lockstep_serve): its buffers, and the driver's address as it takes it
        self._serving = self._compiled and udp.AVAILABLE and options.speedup <= 0
        self._rx, self._src, self._srclen = np.zeros(65536, np.uint8), np.zeros(16, np.uint8), np.zeros(1, np.uint32)
        self._clock = np.zeros(2, np.int64)
        self._driver_key, self._driver_addr = None, None
        self._reset_time()

    def _reset_time(self) -> None:
        self.vehicle.reset()
        self.noise = telemetry.noise_generator(self.vehicle)
        self.t_us = 0
        self._last_state = None
        self._wall0 = None
        self._crash_reported = False

    # --- sending -------------------------------------------------------------------
    def _send(self, data: bytes) -> None:
        if self.peer is None:
            return
        if self.opt.loss and self._loss.random() < self.opt.loss:
            self.counts["dropped_out"] += 1
            return
        try:
            self.sock.sendto(data, self.peer)
        except OSError as exc:
            self.warn("send", f"cannot send to {self.peer}: {exc.strerror}")

    def _send_state(self, encoded: bytes | None = None) -> None:
        """The current state to the peer, the same bytes until time moves: ``encoded`` when
        the compiled period wrote it, else sampled and encoded here."""
        if self._last_state is None:
            if encoded is not None:
                self._last_state = encoded
            else:
                s = telemetry.sample(self.vehicle, self.t_us, self.noise)
                if s.crashed and not self._crash_reported:   # told before the state, numbered before it too
                    self._crash_reported = True
                    speed = getattr(self.vehicle, "impact_speed_m_s", float("nan"))
                    self._statustext(2, f"SIM: crash at t={self.t_us / 1e6:.3f}s, impact {speed:.1f} m/s")
                self._last_state = simlink.encode_sample(self.mav, s)
            self._pace()
        self._send(self._last_state)

    def _next_period(self) -> None:
        self.t_us += self.period_us
        self._last_state = None
        self.counts["steps"] += 1

    def _pace(self) -> None:
        if self.opt.speedup <= 0:
            return
        now = time.monotonic()
        period_wall = self.period_us * 1e-6 / self.opt.speedup
        if self._wall0 is None or self._wall0 + self.t_us * 1e-6 / self.opt.speedup < now - period_wall:
            # the first state, or time stood still (no flight: the FC does not answer while
            # disarmed; or a peer slower than the pace): pace from here, never catch up
            self._wall0 = now - self.t_us * 1e-6 / self.opt.speedup
        delay = self._wall0 + self.t_us * 1e-6 / self.opt.speedup - now
        if delay > 0:
            time.sleep(delay)

    def _resend(self) -> None:
        """Nothing came within the resend timeout: the last state again, to a peer that may
        have missed it (every loop of run's, the compiled one included)."""
        if self.peer is not None:
            self.counts["resent"] += 1
            self._send_state()

    def _statustext(self, severity: int, text: str) -> None:
        self._send(simlink.packed(self.mav, self.mav.statustext_encode(severity, text.encode()[:50])))

    def _heartbeat(self) -> None:
        from pymavlink.dialects.v20 import common as m

        self._send(simlink.packed(self.mav, self.mav.heartbeat_encode(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_INVALID,
                                                                      0, 0, m.MAV_STATE_ACTIVE)))

    def warn(self, kind: str, text: str) -> None:
        self.counts[kind] += 1
        if kind not in self._warned:
            self._warned.add(kind)
            print(f"sitl: warning: {text} (further ones are only counted)", file=self.log, flush=True)

    # --- receiving -----------------------------------------------------------------
    def _driving(self, addr) -> None:
        self.peer = self.driver = addr
        self._driven_at = time.monotonic()

    def _foreign(self, addr) -> bool:
        """True while another peer drives the vehicle (its controls within DRIVER_HOLD_S):
        then nobody else may step, reset or retarget it."""
        return (self.driver is not None and addr != self.driver
                and time.monotonic() - self._driven_at < DRIVER_HOLD_S)

    def _refuse_foreign(self, data: bytes, addr) -> None:
        self.warn("foreign", f"ignored {addr[0]}:{addr[1]}: {self.driver[0]}:{self.driver[1]} is flying the vehicle")
        msgs, _ = simlink.parse_datagram(self.mav, data)
        for msg in msgs:
            if msg.get_type() == "COMMAND_LONG":
                from pymavlink.dialects.v20 import common as m
                try:
                    mav = self._stranger_mav
                    self.sock.sendto(simlink.packed(mav, mav.command_ack_encode(msg.command, m.MAV_RESULT_DENIED)), addr)
                except OSError:
                    pass

    def handle_datagram(self, data: bytes, addr) -> None:
        if self._foreign(addr):
            self._refuse_foreign(data, addr)
            return
        if self._compiled and self.vehicle.in_still_air_flight and self._step_compiled(data, addr):
            return
        if self.opt.loss and self._loss.random() < self.opt.loss:
            self.counts["dropped_in"] += 1
            return
        fast = fastlink.split(data)
        if fast is not None:  # the hot path: actuator controls, no pymavlink
            for msgid, f in fast:
                if msgid == fastlink.HIL_CONTROLS.id:
                    self._driving(addr)
                    self._on_controls(f[0], f[2:6])
                else:
                    self.warn("unknown", f"ignored unexpected message id {msgid}")
            return
        msgs, bad = simlink.parse_datagram(self.mav, data)
        if bad:
            self.warn("malformed", f"ignored a malformed datagram from {addr[0]}:{addr[1]}")
        for msg in msgs:
            kind = msg.get_type()
            if kind in ("HIL_ACTUATOR_CONTROLS", "HEARTBEAT", "COMMAND_LONG"):
                self.peer = addr  # answer whoever drives us (no one else may while one does)
            if kind == "HIL_ACTUATOR_CONTROLS":
                self._driving(addr)
                self._on_controls(msg.time_usec, msg.controls[:4])
            elif kind == "COMMAND_LONG":
                self._on_command(msg)
            elif kind == "HEARTBEAT":
                if self._last_state is None or self.t_us == 0:
                    self._send_state()
            else:
                self.warn("unknown", f"ignored unexpected {kind} message")

    def _step_compiled(self, data: bytes, addr) -> bool:
        """_on_controls for a clean in-flight step, in one compiled call; False leaves the
        datagram to the Python path (nothing has changed then)."""
        v, (n, h) = self.vehicle, self._steps
        k, wind = v.kernel_constants
        code, size = kernel.lockstep_step(data, self.t_us, self.period_us, v.x, k, wind, h, n, self._tx,
                                          self.mav.seq, self.mav.srcSystem, self.mav.srcComponent)
        if code == kernel.DUPLICATE:
            self._driving(addr)
            self.counts["duplicate"] += 1
            return True
        if code != kernel.STEPPED:
            return False
        self._driving(addr)
        self._next_period()
        self.mav.seq = (self.mav.seq + 2) % 256     # the two frames it wrote
        self._send_state(self._tx[:size].tobytes())
        return True

    def _serve(self, until_s: float):
        """Serve the driver's steps in the compiled loop (sitl.kernel.lockstep_serve) until
        a datagram it leaves to handle_datagram — returned as (data, addr) —, a timeout or
        a socket error (handled here as run handles them: None), or ``until_s``."""
        if self._driver_key != self.driver:
            self._driver_key, self._driver_addr = self.driver, udp.sockaddr(*self.driver)
        v, (n, h) = self.vehicle, self._steps
        k, wind = v.kernel_constants
        why, value, steps, t_us, seq, size, last = kernel.lockstep_serve(
            self.sock.fileno(), self._rx, self._src, self._srclen, self._driver_addr, self.t_us, self.period_us,
            v.x, k, wind, h, n, self._tx, self.mav.seq, self.mav.srcSystem, self.mav.srcComponent, self._clock, until_s)
        if steps:   # what _step_compiled, _next_period and _send_state did for each
            self.t_us, self.mav.seq = t_us, seq
            self.counts["steps"] += steps
            self._last_state = self._tx[:size].tobytes()
            self.peer, self._driven_at = self.driver, last
        if why == kernel.LEFT:
            return self._rx[:value].tobytes(), udp.address(self._src)
        if why == kernel.SEND_FAILED:
            self.warn("send", f"cannot send to {self.peer}: {os.strerror(value)}")
        elif why == kernel.RECV_FAILED and value in (errno.EAGAIN, errno.EWOULDBLOCK):   # the resend timeout
            self._resend()
        elif why == kernel.RECV_FAILED and value != errno.EINTR:   # a signal: back to run, which sees it
            self.counts["socket_error"] += 1
        return None

    def _on_controls(self, time_usec: int, controls) -> None:
        if time_usec < self.t_us:
            self.counts["duplicate"] += 1
            return
        if time_usec > self.t_us:
            self.warn("future", f"ignored controls stamped {time_usec} us, ahead of simulated time {self.t_us} us")
            return
        controls = list(controls)
        for i, c in enumerate(controls):
            if not math.isfinite(c):
                self.warn("nonfinite", "non-finite rotor command treated as 0")
                controls[i] = 0.0
            elif c < 0.0 or c > 1.0:
                self.warn("clamped", f"rotor command {c!r} outside [0, 1] clamped")
        if self.vehicle.contact is not Contact.CRASHED:
            self.vehicle.advance(telemetry.rotor_command(self.vehicle, controls), self.period_us * 1e-6)
        self._next_period()
        self._send_state()

    def _on_command(self, msg) -> None:
        from pymavlink.dialects.v20 import common as m

        if msg.target_component not in (0, simlink.SIM_COMPONENT_ID):
            return
        if msg.command == m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and msg.param1 == 1:
            self._reset_time()
            result = m.MAV_RESULT_ACCEPTED
        else:
            result = m.MAV_RESULT_UNSUPPORTED
        self._send(simlink.packed(self.mav, self.mav.command_ack_encode(msg.command, result)))
        if result == m.MAV_RESULT_ACCEPTED:
            self._send_state()

    # --- the loop ------------------------------------------------------------------
    def run(self, max_wall_s: float | None = None) -> None:
        """Serve until ``running`` is cleared (signal) or ``max_wall_s`` passes."""
        blocking = self.opt.spin_s <= 0.0   # pinned beside the FC: wait in recvfrom (quadlib.spin)
        if blocking:
            block_in_recv(self.sock, self.opt.resend_s)
        else:
            self.sock.setblocking(False)
        start = time.monotonic()
        next_hb = start
        while self.running:
            now = time.monotonic()
            if max_wall_s is not None and now - start > max_wall_s:
                break
            if now >= next_hb:
                self._heartbeat()
                next_hb = now + HEARTBEAT_PERIOD_S
            if blocking and self._serving and self.driver is not None and self.vehicle.in_still_air_flight:
                until = min(next_hb, now + SERVE_S, math.inf if max_wall_s is None else start + max_wall_s)
                got = self._serve(until)
                if got is not None:
                    self.handle_datagram(*got)
                continue
            if blocking:
                try:
                    got = recv_blocking(self.sock)
                except OSError:   # e.g. ICMP port unreachable from a peer that went away
                    self.counts["socket_error"] += 1
                    continue
                if got is None:
                    self._resend()
                    continue
                self.handle_datagram(*got)
                continue
            got = recv_spinning(self.sock, self.opt.spin_s) if self.peer is not None else None
            if got is None:
                if not select.select([self.sock], [], [], self.opt.resend_s)[0]:
                    self._resend()
                    continue
                try:
                    got = self.sock.recvfrom(65536)
                except BlockingIOError:
                    continue
                except OSError:  # e.g. ICMP port unreachable from a peer that went away
                    self.counts["socket_error"] += 1
                    continue
            self.handle_datagram(*got)
