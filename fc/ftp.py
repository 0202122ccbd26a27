"""A read-only MAVLink FTP server (mavlink.io "File Transfer Protocol", FILE_TRANSFER_PROTOCOL
= 110) over the flight controller's flight-log folder, so a ground station lists and fetches
the flight logs over the link it already has.

Served: ListDirectory, OpenFileRO, ReadFile, BurstReadFile, TerminateSession, ResetSessions,
CalcFileCRC32. Every write (create, write, remove, mkdir, rmdir, truncate, rename, open for
writing) is refused with ERR_FileProtected, any other opcode with ERR_UnknownCommand. Paths
are relative to the folder ("/" is the folder); one that leaves it (``..``, a symlink out)
or names a virtual file (``@PARAM/param.pck``, which MAVProxy asks for first) is
ERR_FileNotFound, so a client falls back to the parameter protocol at once.

Sessions are the client's choice (the byte in its request, as ArduPilot and MAVProxy use it),
held per ground station (system, component), at most MAX_SESSIONS; one idle for SESSION_IDLE_S
gives its place to a new open. No sockets and no clock: ``handle(msg, now)`` answers through
``send(msg)``.
"""
from __future__ import annotations

import errno
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

# opcodes
TERMINATE_SESSION, RESET_SESSIONS, LIST_DIRECTORY, OPEN_FILE_RO, READ_FILE = 1, 2, 3, 4, 5
CREATE_FILE, WRITE_FILE, REMOVE_FILE, CREATE_DIRECTORY, REMOVE_DIRECTORY = 6, 7, 8, 9, 10
OPEN_FILE_WO, TRUNCATE_FILE, RENAME, CALC_FILE_CRC32, BURST_READ_FILE = 11, 12, 13, 14, 15
ACK, NAK = 128, 129
WRITE_OPCODES = frozenset({CREATE_FILE, WRITE_FILE, REMOVE_FILE, CREATE_DIRECTORY, REMOVE_DIRECTORY,
                           OPEN_FILE_WO, TRUNCATE_FILE, RENAME})
# NAK error codes
ERR_FAIL, ERR_FAIL_ERRNO, ERR_INVALID_DATA_SIZE, ERR_INVALID_SESSION = 1, 2, 3, 4
ERR_NO_SESSIONS_AVAILABLE, ERR_EOF, ERR_UNKNOWN_COMMAND, ERR_FILE_PROTECTED, ERR_FILE_NOT_FOUND = 5, 6, 7, 9, 10

HEADER = struct.Struct("<HBBBBBBI")   # seq, session, opcode, size, req_opcode, burst_complete, padding, offset
MAX_DATA = 239                        # the 251-byte payload less the 12-byte header
MAX_SESSIONS = 4
SESSION_IDLE_S = 10.0
BURST_PACKETS = 32                    # one burst: at most this many packets, then burst_complete


@dataclass
class Session:
    path: Path
    size: int
    last_used_s: float


class FtpServer:
    """``root`` is the folder served (it need not exist yet: it then lists empty);
    ``send(msg)`` sends a pymavlink message to the ground stations."""

    def __init__(self, mav, send, root: Path):
        self.mav, self.send = mav, send
        self.root = Path(root)
        self.sessions: dict[tuple, Session] = {}    # (system, component, session byte) → open file

    # -- the wire --------------------------------------------------------------------
    def handle(self, msg, now: float) -> bool:
        if msg.get_type() != "FILE_TRANSFER_PROTOCOL":
            return False
        raw = bytes(msg.payload)
        if len(raw) < HEADER.size:
            raw = raw + bytes(HEADER.size - len(raw))
        seq, session, opcode, size, _, _, _, offset = HEADER.unpack_from(raw)
        data = raw[HEADER.size:]
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if opcode in (ACK, NAK):
            return True            # a reply is never answered: two servers must not talk forever
        req = Request(seq, session, opcode, size, offset, data, peer)
        if size > MAX_DATA:
            self._nak(req, ERR_INVALID_DATA_SIZE)
        elif opcode in WRITE_OPCODES:
            self._nak(req, ERR_FILE_PROTECTED)
        else:
            handler = {LIST_DIRECTORY: self._list, OPEN_FILE_RO: self._open, READ_FILE: self._read,
                       BURST_READ_FILE: self._burst, TERMINATE_SESSION: self._terminate,
                       RESET_SESSIONS: self._reset, CALC_FILE_CRC32: self._crc}.get(opcode)
            if handler is None:
                self._nak(req, ERR_UNKNOWN_COMMAND)
                return True
            try:
                handler(req, now)
            except OSError as exc:       # the folder changed under us, a name too long for the OS…
                self._nak(req, ERR_FAIL_ERRNO, exc.errno or 0)
        return True

    def _reply(self, req, opcode: int, data: bytes = b"", offset: int = 0, burst_complete: int = 0) -> None:
        header = HEADER.pack((req.seq + 1) & 0xFFFF, req.session, opcode, len(data), req.opcode, burst_complete, 0,
                             offset)
        payload = header + data
        self.send(self.mav.file_transfer_protocol_encode(0, req.peer[0], req.peer[1],
                                                         list(payload + bytes(251 - len(payload)))))

    def _ack(self, req, data: bytes = b"", offset: int = 0, burst_complete: int = 0) -> None:
        self._reply(req, ACK, data, offset, burst_complete)

    def _nak(self, req, code: int, err: int | None = None) -> None:
        self._reply(req, NAK, bytes([code]) if err is None else bytes([code, err & 0xFF]))

    # -- paths -----------------------------------------------------------------------
    def resolve(self, data: bytes, size: int) -> Path | None:
        """The file or folder a request names, inside the served folder, or None."""
        raw = data[:size].split(b"\0", 1)[0]
        try:
            name = raw.decode("ascii")
        except UnicodeDecodeError:
            return None
        parts = [p for p in name.split("/") if p not in ("", ".")]
        if any(p == ".." or p.startswith("@") or "\\" in p for p in parts):
            return None
        try:
            root = self.root.resolve()
            target = root.joinpath(*parts).resolve()
        except (OSError, RuntimeError):   # a symlink loop
            return None
        if target != root and root not in target.parents:
            return None          # a symlink out of the folder
        return target

    # -- operations ------------------------------------------------------------------
    def _list(self, req, now):
        target = self.resolve(req.data, req.size)
        root_asked = target is not None and target == self.root.resolve()
        if target is None or not (target.is_dir() or (root_asked and not target.exists())):
            self._nak(req, ERR_FILE_NOT_FOUND)
            return
        entries = []
        if target.is_dir():
            root = self.root.resolve()
            for child in sorted(target.iterdir()):
                try:
                    real = child.resolve()
                except (OSError, RuntimeError):
                    continue
                if not child.name.isascii() or "\t" in child.name or (real != root and root not in real.parents):
                    continue         # what cannot be named on the wire, or points out, is not listed
                if child.is_dir():
                    entries.append(f"D{child.name}".encode())
                elif child.is_file():
                    entries.append(f"F{child.name}\t{child.stat().st_size}".encode())
        if req.offset >= len(entries):
            self._nak(req, ERR_EOF)
            return
        out = b""
        for entry in entries[req.offset:]:
            if len(out) + len(entry) + 1 > MAX_DATA:
                break
            out += entry + b"\0"
        if not out:
            self._nak(req, ERR_FAIL)   # one name longer than a packet
            return
        self._ack(req, out, req.offset)

    def _open(self, req, now):
        key = (*req.peer, req.session)
        target = self.resolve(req.data, req.size)
        if target is None or not target.exists():
            self._nak(req, ERR_FILE_NOT_FOUND)
            return
        if not target.is_file():
            self._nak(req, ERR_FAIL_ERRNO, errno.EISDIR)
            return
        size = target.stat().st_size
        if size > 0xFFFFFFFF:
            self._nak(req, ERR_FAIL_ERRNO, errno.EFBIG)
            return
        held = self.sessions.get(key)
        if held is not None and held.path != target:
            self._nak(req, ERR_FAIL)      # that session has another file open
            return
        if held is None:
            idle = [k for k, s in self.sessions.items() if now - s.last_used_s > SESSION_IDLE_S]
            for k in idle:
                del self.sessions[k]
            if len(self.sessions) >= MAX_SESSIONS:
                self._nak(req, ERR_NO_SESSIONS_AVAILABLE)
                return
        self.sessions[key] = Session(target, size, now)
        self._ack(req, struct.pack("<I", size))

    def _session(self, req, now) -> Session | None:
        s = self.sessions.get((*req.peer, req.session))
        if s is None:
            self._nak(req, ERR_INVALID_SESSION)
            return None
        s.last_used_s = now
        return s

    def _chunk(self, s: Session, offset: int, n: int) -> bytes | None:
        try:
            with open(s.path, "rb") as f:
                f.seek(offset)
                return f.read(n)
        except OSError:
            return None

    def _read(self, req, now):
        s = self._session(req, now)
        if s is None:
            return
        if req.size == 0:
            self._nak(req, ERR_INVALID_DATA_SIZE)
            return
        if req.offset >= s.size:
            self._nak(req, ERR_EOF)
            return
        data = self._chunk(s, req.offset, req.size)
        if data is None:
            self._nak(req, ERR_FAIL)
            return
        self._ack(req, data, req.offset)

    def _burst(self, req, now):
        s = self._session(req, now)
        if s is None:
            return
        packet = req.size or MAX_DATA
        if req.offset >= s.size:
            self._nak(req, ERR_EOF)
            return
        offset = req.offset
        end = min(s.size, offset + packet * BURST_PACKETS)
        data = self._chunk(s, offset, end - offset)
        if data is None:
            self._nak(req, ERR_FAIL)
            return
        end = offset + len(data)
        while offset < end:
            piece = data[offset - req.offset:offset - req.offset + packet]
            last = offset + len(piece) >= end
            self._ack(req, piece, offset, burst_complete=int(last))
            offset += len(piece)

    def _terminate(self, req, now):
        if self.sessions.pop((*req.peer, req.session), None) is None:
            self._nak(req, ERR_INVALID_SESSION)
        else:
            self._ack(req)

    def _reset(self, req, now):
        for key in [k for k in self.sessions if k[:2] == req.peer]:
            del self.sessions[key]
        self._ack(req)

    def _crc(self, req, now):
        target = self.resolve(req.data, req.size)
        if target is None or not target.is_file():
            self._nak(req, ERR_FILE_NOT_FOUND)
            return
        try:
            crc = file_crc32(target)
        except OSError as exc:
            self._nak(req, ERR_FAIL_ERRNO, exc.errno or 0)
            return
        self._ack(req, struct.pack("<I", crc))


@dataclass(frozen=True)
class Request:
    seq: int
    session: int
    opcode: int
    size: int
    offset: int
    data: bytes
    peer: tuple


def file_crc32(path: Path) -> int:
    """CRC-32 as PX4 and ArduPilot send it: the reflected 0xEDB88320 table from a zero
    seed, no final inversion (zlib's inversions cancelled)."""
    crc = 0xFFFFFFFF
    with open(path, "rb") as f:
        while chunk := f.read(65536):
            crc = zlib.crc32(chunk, crc)
    return crc ^ 0xFFFFFFFF


def log_folder(log_dir: Path, instance: int) -> Path:
    """The folder the FC writes its flight logs in, and the one it serves."""
    return Path(log_dir) / f"instance{instance}"

