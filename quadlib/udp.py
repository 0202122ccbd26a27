"""UDP receive and send, and the monotonic clock, callable from compiled code (numba), so a
lockstep loop can run one period after another without coming back to the interpreter.

The calls are libc's own (``recvfrom``, ``sendto``, ``clock_gettime``, ``__errno_location``),
declared by name in the compiled code and bound when numba links it, so the functions that
use them are cached like any other kernel (a ctypes function pointer would bake an address
into the code and keep numba from caching it). Linux, IPv4: an address is the 16 bytes of a
``struct sockaddr_in``, kept in a uint8 array (``sockaddr``, ``address`` convert). A failed
call returns minus its errno. The socket is the caller's (``socket.fileno()``): blocking with
a timeout (quadlib.spin.block_in_recv), a receive that times out returns ``-EAGAIN``.

Measured in session 15 (two processes pinned to one CPU, a state-sized datagram and a
controls-sized answer): a round trip between two such loops 15.2–16.4 µs, between two Python
loops (``socket.recvfrom``/``sendto``) 19.4–20.0 µs."""
from __future__ import annotations

import contextlib
import errno
import socket
import struct

import numpy as np

from quadlib.jit import COMPILED, njit

SOCKADDR_BYTES = 16   # struct sockaddr_in
_EINTR = errno.EINTR
# why a compiled lockstep loop (sitl.kernel.lockstep_serve, fc.lockstep.serve_leg) came
# back: a datagram it leaves to the interpreter; a failed receive (a timeout is EAGAIN) or
# send, with the errno; its time is up; a step taken whose bookkeeping is the interpreter's
# (the FC's: an ending, another mission item); no room left (the FC's log)
LEFT, RECV_FAILED, SEND_FAILED, DUE, TAIL, FULL = range(6)

if COMPILED:
    from numba import config as _config

# the calls exist only compiled: with numba missing or NUMBA_DISABLE_JIT=1 the loops that use
# them are not run (their callers keep their Python loops)
AVAILABLE = COMPILED and not _config.DISABLE_JIT

if AVAILABLE:
    from llvmlite import ir
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic

    _I32, _I64, _PTR = ir.IntType(32), ir.IntType(64), ir.IntType(8).as_pointer()

    def _libc(builder, name, ret, args):
        return cgutils.get_or_insert_function(builder.module, ir.FunctionType(ret, args), name)

    def _data(context, builder, ty, value):
        return builder.bitcast(context.make_array(ty)(context, builder, value).data, _PTR)

    @intrinsic
    def _recvfrom(typingctx, fd, buf, size, addr, addrlen):
        def codegen(context, builder, sig, args):
            fd_, buf_, size_, addr_, len_ = args
            fn = _libc(builder, "recvfrom", _I64, [_I32, _PTR, _I64, _I32, _PTR, _PTR])
            return builder.call(fn, [builder.trunc(fd_, _I32), _data(context, builder, sig.args[1], buf_), size_,
                                     _I32(0), _data(context, builder, sig.args[3], addr_),
                                     _data(context, builder, sig.args[4], len_)])
        return types.int64(types.int64, buf, types.int64, addr, addrlen), codegen

    @intrinsic
    def _sendto(typingctx, fd, buf, size, addr):
        def codegen(context, builder, sig, args):
            fd_, buf_, size_, addr_ = args
            fn = _libc(builder, "sendto", _I64, [_I32, _PTR, _I64, _I32, _PTR, _I32])
            return builder.call(fn, [builder.trunc(fd_, _I32), _data(context, builder, sig.args[1], buf_), size_,
                                     _I32(0), _data(context, builder, sig.args[3], addr_), _I32(SOCKADDR_BYTES)])
        return types.int64(types.int64, buf, types.int64, addr), codegen

    @intrinsic
    def _errno(typingctx):
        def codegen(context, builder, sig, args):
            where = builder.call(_libc(builder, "__errno_location", _I32.as_pointer(), []), [])
            return builder.sext(builder.load(where), _I64)
        return types.int64(), codegen

    @intrinsic
    def _clock_monotonic(typingctx, ts):
        def codegen(context, builder, sig, args):
            fn = _libc(builder, "clock_gettime", _I32, [_I32, _PTR])
            return builder.sext(builder.call(fn, [_I32(1), _data(context, builder, sig.args[0], args[0])]), _I64)
        return types.int64(ts), codegen

    @njit(cache=True)
    def recv(fd, buf, addr, addrlen):
        """One datagram into ``buf`` (its size, or minus errno), its sender's address into
        ``addr`` (16 bytes; ``addrlen``, one uint32, gets its length)."""
        addrlen[0] = addr.size
        got = _recvfrom(fd, buf, buf.size, addr, addrlen)
        return got if got >= 0 else -_errno()

    @njit(cache=True)
    def send(fd, buf, size, addr):
        """``buf[:size]`` to ``addr`` (16 bytes): the bytes sent, or minus errno; a send a
        signal interrupted is tried again, as CPython's sendto does (PEP 475). A receive is
        not: its caller goes back to the interpreter, whose signal handlers then run."""
        while True:
            sent = _sendto(fd, buf, size, addr)
            if sent >= 0:
                return sent
            e = _errno()
            if e != _EINTR:
                return -e

    @njit(cache=True)
    def same(a, b):
        """Whether two addresses (16 bytes each) are one."""
        for j in range(SOCKADDR_BYTES):
            if a[j] != b[j]:
                return False
        return True

    @njit(cache=True)
    def monotonic(ts):
        """Seconds on CLOCK_MONOTONIC, as time.monotonic() reads them (``ts``: two int64)."""
        _clock_monotonic(ts)
        return ts[0] + ts[1] * 1e-9


def sockaddr(host: str, port: int) -> np.ndarray:
    """The 16 bytes of a struct sockaddr_in for (host, port), as ``send`` takes them."""
    raw = struct.pack("=H", socket.AF_INET) + struct.pack("!H", port) + socket.inet_aton(host) + bytes(8)
    return np.frombuffer(raw, np.uint8).copy()


def address(addr: np.ndarray) -> tuple[str, int]:
    """(host, port) of the 16 bytes ``recv`` wrote, as socket.recvfrom gives them."""
    raw = addr.tobytes()
    return socket.inet_ntoa(raw[4:8]), struct.unpack("!H", raw[2:4])[0]


@contextlib.contextmanager
def looped(datagram: bytes | None = None):
    """A non-blocking UDP socket on a free loopback port, ``datagram`` (if given) waiting in
    it, sent from itself: a compiled loop's warm-up receives it from an address it does not
    serve and hands it back at once."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
        if datagram is not None:
            s.sendto(datagram, s.getsockname())
        yield s


def warm_up() -> None:
    """Compile (or load from numba's cache) the calls."""
    if not AVAILABLE:
        return
    with looped() as s:
        buf, addr = np.zeros(64, np.uint8), sockaddr(*s.getsockname())
        send(s.fileno(), buf, 1, addr)
        recv(s.fileno(), buf, addr, np.zeros(1, np.uint32))
        same(addr, addr)
    monotonic(np.zeros(2, np.int64))
