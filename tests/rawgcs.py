"""A small ground station on raw pymavlink, for tests that must not go through the
project's own client (``gcs.link.Link``): a protocol misreading shared by the FC and its
own client cannot hide here. Written against pymavlink and the MAVLink specs only (no
``gcs``, ``fc`` or ``quadlib`` imports), so what it sends and expects is what a third-party
ground station sends and expects.

What it does: listen where the FC sends (``udpin:127.0.0.1:14550+10·I``, as QGroundControl
and MAVProxy do), keep a 1 Hz HEARTBEAT going from a thread (so the FC's GCS-lost failsafe
never fires), wait for a message by type and predicate with a deadline, send COMMAND_LONG /
COMMAND_INT and return the COMMAND_ACK result, run the mavlink.io mission protocol
(upload with MISSION_ITEM_INT or the legacy MISSION_ITEM, download with either), and
collect STATUSTEXT (chunks reassembled) and NAMED_VALUE_FLOAT.
"""
from __future__ import annotations

import struct
import threading
import time
from typing import NamedTuple

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

GCS_SYSTEM_ID = 245                 # not 255, the id the project's own client uses
GCS_COMPONENT_ID = mav.MAV_COMP_ID_MISSIONPLANNER
PX4_AUTO = 4                        # PX4 main mode AUTO; sub modes below
SUB_TAKEOFF, SUB_LOITER, SUB_MISSION, SUB_LAND = 2, 3, 4, 6
FORCE = 21196                       # COMPONENT_ARM_DISARM param2: force (PX4's magic number)
INT32_MAX = 2**31 - 1               # COMMAND_INT x/y "not set"


def px4_mode(sub: int) -> int:
    """PX4 custom_mode of AUTO + ``sub``: main << 16 | sub << 24."""
    return PX4_AUTO << 16 | sub << 24


class Item(NamedTuple):
    """One mission item as it goes on the wire: x, y are what MISSION_ITEM_INT carries
    (ints: 1e-7 degrees, or metres × 1e4 in local frames) or, for a legacy upload, what
    MISSION_ITEM carries (floats: degrees or metres)."""

    command: int
    frame: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0
    y: float = 0
    z: float = 0.0
    autocontinue: int = 1


def f32(v: float) -> float:
    """The float32 a MAVLink float field carries."""
    return struct.unpack("<f", struct.pack("<f", v))[0]


def f32_bytes(v: float) -> bytes:
    return struct.pack("<f", v)


def param_value(msg) -> float:
    """A PARAM_VALUE's value, decoded as PX4 encodes it (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE):
    an INT32's four bytes stand in the float field (little-endian, as MAVLink packs it)."""
    if msg.param_type == mav.MAV_PARAM_TYPE_INT32:
        return float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
    return msg.param_value


def item_wire(msg) -> tuple:
    """A MISSION_ITEM(_INT)'s fields with every float as its four wire bytes (so NaN and
    -0.0 compare as the bytes they are)."""
    fl = lambda v: f32_bytes(v) if isinstance(v, float) else v   # noqa: E731
    return (msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, fl(msg.param1), fl(msg.param2),
            fl(msg.param3), fl(msg.param4), fl(msg.x), fl(msg.y), fl(msg.z), getattr(msg, "mission_type", 0))


class RawGCS:
    def __init__(self, instance: int, timeout_s: float = 30.0, system_id: int = GCS_SYSTEM_ID,
                 signing_key: bytes | None = None, second: bool = False):
        """``signing_key``: sign everything sent with it (pymavlink's ``setup_signing``; what
        arrives is read whether its signature checks or not). ``second``: another ground
        station beside the one on udpin 14550+10·I — it talks first, to the FC's own port
        (udpout 18570+10·I), and the FC answers whoever talks to it, as PX4 does."""
        url = (f"udpout:127.0.0.1:{18570 + 10 * instance}" if second
               else f"udpin:127.0.0.1:{14550 + 10 * instance}")
        self.conn = mavutil.mavlink_connection(url, source_system=system_id, source_component=GCS_COMPONENT_ID,
                                               dialect="common", autoreconnect=False)
        self.me = system_id
        if second:
            self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
        self.texts: list[str] = []
        self.values: dict[str, float] = {}
        self.heartbeat = None
        self.last_ack = None
        self._chunks: dict = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        hb = self.wait("HEARTBEAT", lambda m: m.get_srcComponent() == mav.MAV_COMP_ID_AUTOPILOT1
                       and m.autopilot == mav.MAV_AUTOPILOT_PX4, timeout_s)
        if hb is None:
            self.conn.close()
            raise AssertionError(f"no PX4 autopilot HEARTBEAT on udp {14550 + 10 * instance} within {timeout_s} s")
        self.target = (hb.get_srcSystem(), hb.get_srcComponent())
        # pymavlink switched to MAVLink 2 on the FC's first frame: from here on we send v2 too
        if signing_key is not None:   # after that switch, which replaces pymavlink's codec
            self.conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=lambda mav, i: True)
        self._beat = threading.Thread(target=self._heartbeats, daemon=True)
        self._beat.start()

    def close(self) -> None:
        self._stop.set()
        self._beat.join(timeout=2)
        self.conn.close()

    # -- sending ----------------------------------------------------------------------
    def send(self, name: str, *args) -> None:
        """``conn.mav.<name>_send(*args)`` under the lock the heartbeat thread shares."""
        with self._lock:
            getattr(self.conn.mav, f"{name}_send")(*args)

    def _heartbeats(self) -> None:
        while True:
            try:
                self.send("heartbeat", mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
            except OSError:
                return
            if self._stop.wait(1.0):
                return

    # -- receiving --------------------------------------------------------------------
    def recv(self, timeout_s: float):
        msg = self.conn.recv_match(blocking=True, timeout=timeout_s)
        if msg is None:
            return None
        kind = msg.get_type()
        if kind == "STATUSTEXT":
            self._on_text(msg)
        elif kind == "NAMED_VALUE_FLOAT":
            self.values[msg.name] = msg.value
        elif kind == "HEARTBEAT" and msg.get_srcComponent() == mav.MAV_COMP_ID_AUTOPILOT1:
            self.heartbeat = msg
        return msg

    def _on_text(self, msg) -> None:
        ident = getattr(msg, "id", 0)
        if not ident:
            self.texts.append(msg.text)
            return
        parts = self._chunks.setdefault(ident, {})
        parts[msg.chunk_seq] = msg.text
        if len(msg.text) < 50:   # the last chunk (MAVLink STATUSTEXT: chunks of 50 characters)
            self.texts.append("".join(parts[i] for i in sorted(parts)))
            del self._chunks[ident]

    def wait(self, kinds, pred=None, timeout_s: float = 10.0):
        """The first message of type ``kinds`` (a name or a tuple of names) for which
        ``pred`` holds, or None after ``timeout_s`` of wall time."""
        kinds = (kinds,) if isinstance(kinds, str) else tuple(kinds)
        end = time.monotonic() + timeout_s
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return None
            m = self.recv(min(left, 0.25))
            if m is not None and m.get_type() in kinds and (pred is None or pred(m)):
                return m

    def expect(self, kinds, pred=None, timeout_s: float = 10.0, what: str = ""):
        m = self.wait(kinds, pred, timeout_s)
        if m is None:
            raise AssertionError(f"no {kinds} {what} within {timeout_s} s of wall time")
        return m

    def collect(self, until, timeout_s: float, kinds=None) -> list:
        """[(monotonic time, message)] of every message (of ``kinds``, if given) until
        ``until(message)`` holds (that one included)."""
        got = []
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            m = self.recv(0.25)
            if m is None:
                continue
            if kinds is None or m.get_type() in kinds:
                got.append((time.monotonic(), m))
            if until(m):
                return got
        raise AssertionError(f"collect: the end condition did not come within {timeout_s} s")

    # -- commands -----------------------------------------------------------------------
    def command_long(self, cmd: int, *params: float, timeout_s: float = 5.0):
        """Send one COMMAND_LONG; its COMMAND_ACK result, or None if none came."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        self.send("command_long", *self.target, cmd, 0, *p)
        self.last_ack = ack = self.wait("COMMAND_ACK", lambda m: m.command == cmd and self._for_me(m), timeout_s)
        return None if ack is None else ack.result

    def _for_me(self, m) -> bool:
        """An answer addressed to us or to no one in particular (the FC answers on one socket)."""
        return getattr(m, "target_system", 0) in (0, self.me)

    def command_int(self, cmd: int, frame: int = mav.MAV_FRAME_GLOBAL, p1=0.0, p2=0.0, p3=0.0, p4=0.0,
                    x: int = 0, y: int = 0, z: float = 0.0, timeout_s: float = 5.0):
        """Send one COMMAND_INT; its COMMAND_ACK result, or None if none came."""
        self.send("command_int", *self.target, frame, cmd, 0, 0, float(p1), float(p2), float(p3), float(p4),
                  int(x), int(y), float(z))
        self.last_ack = ack = self.wait("COMMAND_ACK", lambda m: m.command == cmd and self._for_me(m), timeout_s)
        return None if ack is None else ack.result

    def fresh_heartbeat(self, timeout_s: float = 5.0):
        """The next HEARTBEAT of the autopilot (sent after everything we sent so far was seen)."""
        return self.expect("HEARTBEAT", lambda m: m.get_srcComponent() == mav.MAV_COMP_ID_AUTOPILOT1,
                           timeout_s, "from the autopilot")

    def heartbeat_now(self):
        """A HEARTBEAT that reflects everything sent before it (REQUEST_MESSAGE)."""
        return self.request(mav.MAVLINK_MSG_ID_HEARTBEAT, "HEARTBEAT")

    def armed(self) -> bool:
        return bool(self.heartbeat_now().base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)

    def request(self, msg_id: int, kind: str, timeout_s: float = 5.0, tries: int = 3):
        """MAV_CMD_REQUEST_MESSAGE: the message, which reflects everything sent before it
        (the FC handles a link's messages in order). Sent again when no COMMAND_ACK comes, as
        ground stations do: a flooded UDP port may drop it."""
        result = None
        for _ in range(tries):
            result = self.command_long(mav.MAV_CMD_REQUEST_MESSAGE, msg_id, timeout_s=2.0)
            if result is not None:
                break
        assert result == mav.MAV_RESULT_ACCEPTED, result
        return self.expect(kind, None, timeout_s, "after REQUEST_MESSAGE")

    def wait_ready(self, timeout_s: float = 30.0) -> None:
        """Until SYS_STATUS reports healthy gyro: the FC hears its simulator."""
        self.expect("SYS_STATUS", lambda m: m.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_3D_GYRO,
                    timeout_s, "with a healthy simulator link")

    def set_param(self, name: str, value: float, param_type: int = mav.MAV_PARAM_TYPE_REAL32,
                  timeout_s: float = 3.0) -> float:
        """PARAM_SET (an INT32 sent bytewise, as PX4 wants it); the value the PARAM_VALUE echo holds."""
        carried = struct.unpack("<f", struct.pack("<i", int(value)))[0] if param_type == mav.MAV_PARAM_TYPE_INT32 \
            else float(value)
        self.send("param_set", *self.target, name.encode(), carried, param_type)
        return param_value(self.expect("PARAM_VALUE", lambda m: m.param_id == name, timeout_s, f"echo of {name}"))

    def reset(self) -> None:
        """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN param1 = 1: the vehicle back to its initial state."""
        result = self.command_long(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, timeout_s=10.0)
        assert result == mav.MAV_RESULT_ACCEPTED, f"reset refused: {result}"

    def settle(self, timeout_s: float = 60.0) -> None:
        """Leave the vehicle disarmed on the ground, reset, in HOLD: what every test starts from."""
        if self.armed():
            if self.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0) != mav.MAV_RESULT_ACCEPTED:
                assert self.command_long(mav.MAV_CMD_NAV_LAND) == mav.MAV_RESULT_ACCEPTED
                self.expect("HEARTBEAT", lambda m: m.get_srcComponent() == 1
                            and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, timeout_s, "disarmed after landing")
        self.reset()
        self.mark()

    # -- flights ------------------------------------------------------------------------
    def mark(self) -> None:
        """Forget the texts and values seen so far (call before starting a flight)."""
        self.texts.clear()
        self.values.clear()

    def wait_flight_end(self, timeout_s: float = 60.0) -> tuple[str, str]:
        """(outcome sentence, flight log path) of the first flight to end since ``mark()``,
        from its STATUSTEXTs ``flight N ended: …`` and ``FLIGHT LOG <path>`` (the README's
        end-of-flight report)."""
        end = time.monotonic() + timeout_s
        outcome = path = None
        while time.monotonic() < end:
            for t in self.texts:
                if outcome is None and t.startswith("flight ") and " ended: " in t:
                    outcome = t.split(" ended: ", 1)[1]
                elif path is None and t.startswith("FLIGHT LOG "):
                    path = t[len("FLIGHT LOG "):]
            if outcome is not None and path is not None:
                return outcome, path
            self.recv(0.25)
        raise AssertionError(f"the flight did not end within {timeout_s} s of wall time (texts: {self.texts})")

    # -- missions (mavlink.io mission protocol) -----------------------------------------------
    def upload(self, items: list[Item], legacy: bool = False, timeout_s: float = 3.0) -> tuple[int, list[int]]:
        """(MISSION_ACK type, the seqs the FC requested in order). Each request is answered
        once, with MISSION_ITEM_INT or (``legacy``) the float MISSION_ITEM."""
        self.send("mission_count", *self.target, len(items), mav.MAV_MISSION_TYPE_MISSION)
        requested = []
        while True:
            m = self.expect(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), self._for_me, timeout_s,
                            "during upload")
            if m.get_type() == "MISSION_ACK":
                return m.type, requested
            requested.append(m.seq)
            self.send_item(m.seq, items[m.seq], legacy)

    def send_item(self, seq: int, it: Item, legacy: bool = False) -> None:
        args = (*self.target, seq, it.frame, it.command, int(seq == 0), it.autocontinue,
                float(it.param1), float(it.param2), float(it.param3), float(it.param4))
        if legacy:
            self.send("mission_item", *args, float(it.x), float(it.y), float(it.z), mav.MAV_MISSION_TYPE_MISSION)
        else:
            self.send("mission_item_int", *args, int(it.x), int(it.y), float(it.z), mav.MAV_MISSION_TYPE_MISSION)

    def download(self, legacy: bool = False, timeout_s: float = 3.0) -> list:
        """The mission's items as received (MISSION_ITEM_INT, or MISSION_ITEM if ``legacy``)."""
        self.send("mission_request_list", *self.target, mav.MAV_MISSION_TYPE_MISSION)
        count = self.expect("MISSION_COUNT", None, timeout_s, "after MISSION_REQUEST_LIST").count
        kind = "MISSION_ITEM" if legacy else "MISSION_ITEM_INT"
        out = []
        for seq in range(count):
            self.send("mission_request" if legacy else "mission_request_int", *self.target, seq,
                      mav.MAV_MISSION_TYPE_MISSION)
            out.append(self.expect(kind, lambda m: m.seq == seq, timeout_s, f"seq {seq}"))
        self.send("mission_ack", *self.target, mav.MAV_MISSION_ACCEPTED, mav.MAV_MISSION_TYPE_MISSION)
        return out
