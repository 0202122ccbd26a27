"""A ground station's MAVLink link to one flight controller (pymavlink over UDP).

Only MAVLink crosses here: parameters, the mission protocol with its timeouts and
retries, commands with their COMMAND_ACKs, and the end-of-flight report (STATUSTEXT +
NAMED_VALUE_FLOAT). Wall-clock timeouts only; the vehicle's simulated time is its own.
"""
from __future__ import annotations

import itertools
import math
import os
import time
from dataclasses import dataclass, field

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from quadlib import mission as M
from quadlib import modes, signing
from quadlib.params import BY_NAME, from_wire, to_wire

MISSION_TIMEOUT_S = 1.5
MISSION_RETRIES = 5
FC_SILENCE_S = 3.0   # no HEARTBEAT for this long (it beats at 1 Hz): the flight controller is dead or hung


class LinkError(RuntimeError):
    """The flight controller did not do what was asked; the message says what and why."""


@dataclass
class FlightReport:
    values: dict = field(default_factory=dict)
    outcome_text: str = ""
    log_path: str | None = None


class Link:
    def __init__(self, url: str, timeout_s: float = 10.0, system_id: int = 255, signing_key: bytes | None = None,
                 conn=None):
        """Connect and wait for the flight controller's HEARTBEAT; with ``signing_key``
        (quadlib.signing.read_key) everything sent is signed with it. ``conn``: the socket
        already opened by listen(url, system_id) (link_after)."""
        self.url = url
        self.conn = conn if conn is not None else listen(url, system_id)
        self.me = (system_id, 190)
        self.texts: list[str] = []
        self._chunks: dict = {}
        self._last_hb_sent = 0.0
        self.quiet = False   # True: send no heartbeats (to play a lost ground station)
        self._healthy_at = -1e9
        self.heartbeat_at = None   # monotonic time of the FC's last HEARTBEAT
        self._listened_at = 0.0    # when recv last returned
        # say who we are first: on udpout to the FC's own port it hears of us only this way
        self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
        hb = self.wait(lambda m: m.get_type() == "HEARTBEAT" and m.autopilot != mav.MAV_AUTOPILOT_INVALID
                       and m.get_srcComponent() == mav.MAV_COMP_ID_AUTOPILOT1, timeout_s)
        if hb is None:
            raise LinkError(f"no flight-controller heartbeat on {url} within {timeout_s:g} s")
        self.target = (hb.get_srcSystem(), hb.get_srcComponent())
        if signing_key is not None:   # only now: pymavlink replaces its codec when it first hears MAVLink 2
            signing.enable(self.conn.mav, signing_key, link_id=_next_link_id())
        self.heartbeat = hb
        self.heartbeat_at = time.monotonic()

    def close(self) -> None:
        self.conn.close()

    @property
    def mode(self) -> str:
        """The flight controller's mode from its last HEARTBEAT ('AUTO.MISSION')."""
        return modes.name(self.heartbeat.custom_mode)

    # -- receiving ------------------------------------------------------------------
    def recv(self, timeout_s: float):
        """The next message, or None after ``timeout_s``; LinkError once the flight controller
        has sent no HEARTBEAT for FC_SILENCE_S (it died or hangs), whatever is being waited for."""
        start = time.monotonic()
        if self.heartbeat_at is not None and start - self._listened_at > 0.5:
            self.heartbeat_at = start   # we were not listening: silence counts from now on
        msg = self.conn.recv_match(blocking=True, timeout=timeout_s)
        self._listened_at = now = time.monotonic()
        if (self.heartbeat_at is not None and now - self.heartbeat_at > FC_SILENCE_S
                and not (msg is not None and msg.get_type() == "HEARTBEAT")):
            raise LinkError(f"the flight controller on {self.url} went silent (no HEARTBEAT for "
                            f"{now - self.heartbeat_at:.1f} s): it died or hangs")
        if msg is None:
            return None
        if self.conn.mav.signing.secret_key is not None and not msg.get_signed():
            return None   # with a key, what is not signed with it may be anybody's: not believed
        if msg.get_type() == "STATUSTEXT":
            self._on_text(msg)
        elif msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == mav.MAV_COMP_ID_AUTOPILOT1:
            self.heartbeat = msg
            self.heartbeat_at = time.monotonic()
        elif msg.get_type() == "SYS_STATUS":
            self._healthy_at = (time.monotonic() if msg.onboard_control_sensors_health
                                & mav.MAV_SYS_STATUS_SENSOR_3D_GYRO else -1e9)
        now = time.monotonic()
        if not self.quiet and now - self._last_hb_sent > 1.0:
            self._last_hb_sent = now
            self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
        return msg

    def _on_text(self, msg) -> None:
        ident = getattr(msg, "id", 0)
        if not ident:
            self.texts.append(msg.text)
            return
        parts = self._chunks.setdefault(ident, {})
        parts[msg.chunk_seq] = msg.text
        if len(msg.text) < 50:
            self.texts.append("".join(parts[i] for i in sorted(parts)))
            del self._chunks[ident]

    def _for_me(self, msg) -> bool:
        """An answer addressed to this ground station (or to nobody in particular): the FC
        answers every ground station on one socket, refusals of another one's writes too."""
        target = (getattr(msg, "target_system", 0), getattr(msg, "target_component", 0))
        return target[0] in (0, self.me[0]) and target[1] in (0, self.me[1])

    def wait(self, pred, timeout_s: float):
        end = time.monotonic() + timeout_s
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return None
            msg = self.recv(min(left, 0.2))
            if msg is not None and pred(msg):
                return msg

    # -- commands -------------------------------------------------------------------
    def command(self, cmd: int, *params: float, timeout_s: float = 3.0, retries: int = 3) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        for attempt in range(retries):
            self.conn.mav.command_long_send(*self.target, cmd, attempt, *p)
            ack = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd and self._for_me(m),
                            timeout_s)
            if ack is not None:
                return ack.result
        raise LinkError(f"no COMMAND_ACK for command {cmd} after {retries} tries")

    def require(self, cmd: int, *params: float, what: str, timeout_s: float = 3.0) -> None:
        result = self.command(cmd, *params, timeout_s=timeout_s)
        if result != mav.MAV_RESULT_ACCEPTED:
            name = mav.enums["MAV_RESULT"][result].name if result in mav.enums["MAV_RESULT"] else result
            why = self.texts[-1] if self.texts else ""
            raise LinkError(f"{what} refused ({name}, in {self.mode}){': ' + why if why else ''}")

    # -- parameters -----------------------------------------------------------------
    def set_param(self, name: str, value: float, timeout_s: float = 1.0, retries: int = 5) -> float:
        """PARAM_SET and check the echo; returns the value the FC holds. An INT32 parameter
        travels bytewise, as the FC (and PX4) encode it."""
        ptype = BY_NAME[name].type if name in BY_NAME else mav.MAV_PARAM_TYPE_REAL32
        if ptype == mav.MAV_PARAM_TYPE_INT32 and not (math.isfinite(value) and value == int(value)):
            raise LinkError(f"parameter {name} is an integer: {value!r} is not one")
        for _ in range(retries):
            self.conn.mav.param_set_send(*self.target, name.encode(), to_wire(ptype, value), ptype)
            echo = self.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name, timeout_s)
            if echo is not None:
                held = from_wire(echo.param_type, echo.param_value)
                if held != _f32(value):
                    why = self.texts[-1] if self.texts else ""
                    raise LinkError(f"parameter {name} = {value!r} refused (still {held!r}): {why}")
                return held
        raise LinkError(f"no PARAM_VALUE echo for {name} after {retries} tries")

    def params(self, timeout_s: float = 5.0) -> dict:
        """{name: value} of every parameter, each decoded by the type its PARAM_VALUE states."""
        self.conn.mav.param_request_list_send(*self.target)
        got: dict = {}
        count = None
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and (count is None or len(got) < count):
            m = self.wait(lambda m: m.get_type() == "PARAM_VALUE", 0.5)
            if m is not None:
                count = m.param_count
                got[m.param_index] = (m.param_id, from_wire(m.param_type, m.param_value))
        return {name: value for _, (name, value) in sorted(got.items())}

    # -- missions -------------------------------------------------------------------
    def upload(self, items: list[M.Item]) -> int:
        """Mission upload per the protocol; returns the MISSION_ACK result (0 = accepted)."""
        self.conn.mav.mission_count_send(*self.target, len(items), 0)
        retries = 0
        while True:
            m = self.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
                          and self._for_me(m), MISSION_TIMEOUT_S)
            if m is None:
                retries += 1
                if retries > MISSION_RETRIES:
                    raise LinkError("mission upload timed out: the flight controller stopped asking for items")
                self.conn.mav.mission_count_send(*self.target, len(items), 0)
                continue
            if m.get_type() == "MISSION_ACK":
                return m.type
            it = items[m.seq]
            args = (*self.target, m.seq, it.frame, it.command, int(m.seq == 0), it.autocontinue,
                    it.param1, it.param2, it.param3, it.param4)
            if m.get_type() == "MISSION_REQUEST_INT":
                self.conn.mav.mission_item_int_send(*args, *it.wire_int(), it.z, 0)
            else:
                self.conn.mav.mission_item_send(*args, *it.wire_float(), it.z, 0)

    def download(self, as_int: bool = True) -> list[M.Item]:
        self.conn.mav.mission_request_list_send(*self.target, 0)
        m = self.wait(lambda m: m.get_type() == "MISSION_COUNT", MISSION_TIMEOUT_S)
        if m is None:
            raise LinkError("no MISSION_COUNT in answer to MISSION_REQUEST_LIST")
        items = []
        for seq in range(m.count):
            kind = "MISSION_ITEM_INT" if as_int else "MISSION_ITEM"
            for _ in range(MISSION_RETRIES):
                if as_int:
                    self.conn.mav.mission_request_int_send(*self.target, seq, 0)
                else:
                    self.conn.mav.mission_request_send(*self.target, seq, 0)
                it = self.wait(lambda x: x.get_type() == kind and x.seq == seq, MISSION_TIMEOUT_S)
                if it is not None:
                    items.append(M.Item.from_message(it))
                    break
            else:
                raise LinkError(f"mission item {seq} never came")
        self.conn.mav.mission_ack_send(*self.target, 0, 0)
        return items

    # -- flights --------------------------------------------------------------------
    def wait_ready(self, timeout_s: float = 30.0) -> None:
        """Until SYS_STATUS reports healthy sensors: the FC hears its simulator."""
        if time.monotonic() - self._healthy_at < 1.5:
            return
        ok = self.wait(lambda x: x.get_type() == "SYS_STATUS" and time.monotonic() - self._healthy_at < 1.5,
                       timeout_s)
        if ok is None:
            raise LinkError(f"the flight controller reported no healthy simulator link within {timeout_s:g} s")

    def reset_vehicle(self) -> None:
        self.wait_ready()
        self.require(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, what="vehicle reset", timeout_s=5.0)

    def fly_mission(self, timeout_s: float = 600.0) -> FlightReport:
        """Arm, start the uploaded mission, wait for the end-of-flight report."""
        self.texts.clear()
        self.wait_ready()
        self.require(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arming")
        try:
            self.require(mav.MAV_CMD_MISSION_START, 0, 0, what="mission start")
        except LinkError:   # armed with nothing to fly: disarm, or the next reset is refused until auto-disarm
            self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
            raise
        return self.wait_report(timeout_s)

    def wait_report(self, timeout_s: float) -> FlightReport:
        rep = FlightReport()
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            m = self.recv(0.2)
            if m is None:
                continue
            if m.get_type() == "NAMED_VALUE_FLOAT":
                rep.values[m.name] = m.value
            for t in self.texts:
                if " ended: " in t and t.startswith("flight "):
                    rep.outcome_text = t.split(" ended: ", 1)[1]
                elif t.startswith("FLIGHT LOG "):
                    rep.log_path = t[len("FLIGHT LOG "):]
            if rep.log_path and "FLIGHT_N" in rep.values:
                return rep
        raise LinkError(f"the flight did not end within {timeout_s:g} s of wall time")


def listen(url: str, system_id: int = 255):
    """The pymavlink connection a Link on ``url`` uses, opened now (on udpin: bound at once)."""
    return mavutil.mavlink_connection(url, source_system=system_id, source_component=190, dialect="common",
                                      autoreconnect=False)


def link_after(start, url: str, **kwargs) -> Link:
    """``start()`` (which starts the flight controller) with the socket of a Link on ``url``
    already bound, then that Link (Link's own arguments in ``kwargs``): the FC's first
    HEARTBEAT, sent as it starts, is heard instead of its second, a second later. The socket
    is closed if ``start`` or the connection fails."""
    conn = listen(url, kwargs.get("system_id", 255))
    try:
        start()
        return Link(url, conn=conn, **kwargs)
    except BaseException:
        conn.close()
        raise


_link_ids = itertools.count(os.getpid())


def _next_link_id() -> int:
    """A signing link id of its own for each Link (pid-based): two ground-station processes
    signing for one FC are two streams, so neither's messages look replayed to it."""
    return next(_link_ids) % 256


def _f32(v: float) -> float:
    from quadlib.simlink import f32
    return f32(v) if math.isfinite(v) else v
