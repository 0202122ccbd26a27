"""The mission microservice (mavlink.io mission protocol) on the FC side.

Upload: MISSION_COUNT → MISSION_REQUEST_INT per item (re-sent after ITEM_TIMEOUT_S, at
most RETRIES times) → MISSION_ACK. Items arrive as MISSION_ITEM_INT or the legacy
MISSION_ITEM. The new mission replaces the old one only when the last item is accepted;
a refused item, a timeout or a cancel leaves the old mission in place. Download:
MISSION_REQUEST_LIST → MISSION_COUNT → items on request. Only the plain mission type is
stored: fence and rally lists read as empty and uploads of them are refused.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from quadlib import mission as M

ITEM_TIMEOUT_S = 0.5
RETRIES = 5
MISSION_TYPE_MISSION, MISSION_TYPE_ALL = 0, 255


@dataclass
class Upload:
    count: int
    peer: tuple          # (system, component) of the uploader
    items: list = field(default_factory=list)
    last_request_s: float = 0.0
    retries: int = 0


class MissionServer:
    def __init__(self, mav, send, home: M.Home, log=lambda text: None):
        self.mav, self.send, self.home, self.log = mav, send, home, log
        self.items: list[M.Item] = []
        self.current = 0
        self.upload: Upload | None = None
        self.locked = False    # True while a mission is being flown
        self.version = 0       # bumps on every change
        self.completed = False  # flown to touchdown; until the mission changes, restarts or its current item is set

    # -- helpers -------------------------------------------------------------------
    def ack(self, peer, result: int, mission_type: int = 0) -> None:
        self.send(self.mav.mission_ack_encode(peer[0], peer[1], result, mission_type))

    def _request(self, now: float) -> None:
        up = self.upload
        up.last_request_s = now
        self.send(self.mav.mission_request_int_encode(up.peer[0], up.peer[1], len(up.items), 0))

    # -- messages ------------------------------------------------------------------
    def handle(self, msg, now: float) -> bool:
        """Process a mission-protocol message; False if it is not one."""
        kind = msg.get_type()
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = getattr(msg, "mission_type", 0)
        if kind == "MISSION_COUNT":
            self._on_count(msg, peer, mtype, now)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._on_item(msg, peer, now)
        elif kind == "MISSION_REQUEST_LIST":
            count = len(self.items) if mtype == MISSION_TYPE_MISSION else 0
            self.send(self.mav.mission_count_encode(peer[0], peer[1], count, mtype))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._on_request(msg, peer, kind == "MISSION_REQUEST_INT")
        elif kind == "MISSION_CLEAR_ALL":
            if mtype not in (MISSION_TYPE_MISSION, MISSION_TYPE_ALL):
                self.ack(peer, M.ACCEPTED, mtype)
            elif self.locked:
                self.ack(peer, M.DENIED, mtype)
                self.log("mission clear refused: a mission is being flown")
            else:
                self._replace([])
                self.ack(peer, M.ACCEPTED, mtype)
        elif kind == "MISSION_SET_CURRENT":
            self.set_current(msg.seq)
        elif kind == "MISSION_ACK":
            if self.upload is not None and msg.type == M.OPERATION_CANCELLED and peer == self.upload.peer:
                self.upload = None
        else:
            return False
        return True

    def _on_count(self, msg, peer, mtype, now):
        if mtype != MISSION_TYPE_MISSION:
            self.ack(peer, M.ACCEPTED if msg.count == 0 else M.UNSUPPORTED, mtype)
            return
        if self.locked:
            self.ack(peer, M.DENIED)
            self.log("mission upload refused: a mission is being flown")
            return
        if msg.count > M.MAX_ITEMS:
            self.ack(peer, M.NO_SPACE)
            return
        if msg.count == 0:
            self._replace([])
            self.ack(peer, M.ACCEPTED)
            return
        self.upload = Upload(msg.count, peer)
        self._request(now)

    def _on_item(self, msg, peer, now):
        up = self.upload
        if up is None or msg.get_srcSystem() != up.peer[0]:
            return
        expected = len(up.items)
        if getattr(msg, "mission_type", MISSION_TYPE_MISSION) != MISSION_TYPE_MISSION:
            self.upload = None   # an item of a fence or rally list inside a mission upload
            self.ack(peer, M.INVALID)
            self.log(f"mission item {msg.seq} refused: mission_type {msg.mission_type} inside a mission upload; "
                     f"old mission kept")
            return
        if msg.seq != expected:
            self._request(now)  # a duplicate or one ahead: ask again for the one we need
            return
        item = M.Item.from_message(msg)
        bad = M.validate_item(item, self.home)
        if bad is not None:
            self.upload = None
            self.ack(peer, bad[0])
            self.log(f"mission item {msg.seq} refused: {bad[1]}; old mission kept")
            return
        up.items.append(item)
        up.retries = 0
        if len(up.items) == up.count:
            self.upload = None
            self._replace(up.items)
            self.ack(peer, M.ACCEPTED)
            self.log(f"mission of {len(self.items)} items accepted")
        else:
            self._request(now)

    def _on_request(self, msg, peer, as_int: bool):
        if getattr(msg, "mission_type", 0) != MISSION_TYPE_MISSION or not 0 <= msg.seq < len(self.items):
            self.ack(peer, M.INVALID_SEQUENCE, getattr(msg, "mission_type", 0))
            return
        it = self.items[msg.seq]
        args = (peer[0], peer[1], msg.seq, it.frame, it.command, int(msg.seq == self.current), it.autocontinue,
                it.param1, it.param2, it.param3, it.param4)
        if as_int:
            self.send(self.mav.mission_item_int_encode(*args, *it.wire_int(), it.z, 0))
        else:
            self.send(self.mav.mission_item_encode(*args, *it.wire_float(), it.z, 0))

    def _replace(self, items) -> None:
        self.items = list(items)
        self.current = 0
        self.completed = False
        self.version += 1

    def set_current(self, seq: int) -> bool:
        if not 0 <= seq < max(len(self.items), 1):
            return False
        self.current = seq
        self.completed = False
        return True

    def poll(self, now: float) -> None:
        """Re-request a missing item, or give up and keep the old mission."""
        up = self.upload
        if up is None or now - up.last_request_s < ITEM_TIMEOUT_S:
            return
        if up.retries >= RETRIES:
            self.upload = None
            self.ack(up.peer, M.OPERATION_CANCELLED)
            self.log(f"mission upload timed out at item {len(up.items)}; old mission kept")
            return
        up.retries += 1
        self._request(now)
