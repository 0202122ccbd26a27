"""A fork server: one process that has imported and warmed the simulator's and the flight
controller's code once (and whatever else its PRELOAD names: gcs.processes.PRELOAD adds the
flight figures), and forks a child for each ``python -m MODULE ARGS`` it is asked for.
Each of those processes otherwise pays about 1.6 s of imports (numba, scipy, numpy; the
README's Speed section) before it listens; a forked one listens in milliseconds.

The server, ``python -m quadlib.forkserver SOCKET PRELOAD...`` (PRELOAD: ``module`` to import
or ``module:function`` to call, once), listens on the Unix socket SOCKET in a private
directory. Per connection it reads one request (JSON: module, args, cwd, environment, the
asker's pid; the child's stdin, stdout and stderr as file descriptors alongside), forks, and
answers the child's pid with a pidfd for it; when the child ends it writes the exit status
(as ``subprocess.Popen.returncode``) and closes. A request from another interpreter, another
quadtune tree or one edited since the server started, or with another import-time environment
(``PYTHON*``, ``NUMBA_*``, ``QUADTUNE_*``) is refused with one line (the client keeps it in
``last_refusal`` and starts a new interpreter): what the child has imported would not be
what the asker would run. The child gets the asker's environment, directory, CPUs,
niceness and umask. The server stops when its
stdin closes (whoever started it is gone) or on SIGTERM, after stopping its children.

The preload's objects are frozen (``gc.freeze``) before the first fork: a child's garbage
collections then never walk them, which would write to (and so copy) every page they lie on.

``run_here(module, args)`` runs a command in a child of the server as if it ran in the
asking process (its standard streams, directory, environment, signals and exit status):
`gcs fly` relays itself so (gcs/__main__.py).

``spawn(module, args, env)`` is the client: a child of the server named by
``$QUADTUNE_FORKSERVER`` (or the one given) when it accepts, else a ``subprocess.Popen`` of
``python -m MODULE ARGS``; both have what our callers use of Popen (pid, args, stderr, poll,
wait, send_signal, terminate, kill, communicate)."""
from __future__ import annotations

import gc
import hashlib
import importlib
import json
import os
import runpy
import select
import selectors
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import traceback

from quadlib import lifecycle

ENV_VAR = "QUADTUNE_FORKSERVER"   # a server's socket path: spawn() and the processes it starts use it
READY = "forkserver: ready"       # the server's one stdout line, once imported and listening
_HEADER = struct.Struct("!I")     # a message: its length, then JSON
_MAX_REQUEST = 1 << 20
STOP_GRACE_S = 5.0                # stopping: SIGTERM, this long, then SIGKILL
CODE = os.path.dirname(os.path.dirname(os.path.abspath(lifecycle.__file__)))   # the quadtune tree we run


def _import_env(env: dict) -> dict:
    """The part of an environment that decides what an import does (numba's switches,
    Python's paths and flags, the BLAS kernels and numpy's loops (quadlib.blas), ours read at
    import such as QUADTUNE_SPIN_S); not PYTHONUNBUFFERED (the child's streams are the
    server's, unbuffered) or our own name."""
    return {k: v for k, v in env.items() if k.startswith(("PYTHON", "NUMBA_", "QUADTUNE_", "OPENBLAS_", "NPY_"))
            and k not in ("PYTHONUNBUFFERED", ENV_VAR)}


# ---- the server ----

def _recv_exact(conn: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = conn.recv(n - len(data))
        if not chunk:
            raise ConnectionError("closed")
        data += chunk
    return data


def _send(conn: socket.socket, obj, fds=()) -> None:
    body = json.dumps(obj).encode()
    msg = _HEADER.pack(len(body)) + body
    if fds:
        socket.send_fds(conn, [msg], list(fds))
    else:
        conn.sendall(msg)


def _read_request(conn: socket.socket) -> tuple[dict, list[int]]:
    head, fds, _, _ = socket.recv_fds(conn, _HEADER.size, 3)
    try:
        head += _recv_exact(conn, _HEADER.size - len(head))
        (n,) = _HEADER.unpack(head)
        if n > _MAX_REQUEST:
            raise ValueError(f"request of {n} bytes")
        req = json.loads(_recv_exact(conn, n))
        for fd in fds:
            os.set_inheritable(fd, False)
        if not (isinstance(req, dict) and len(fds) == 3
                and all(isinstance(req.get(k), str) for k in ("module", "cwd", "executable", "code"))
                and all(isinstance(req.get(k), int) for k in ("parent", "nice", "umask"))
                and isinstance(req.get("args"), list) and all(isinstance(a, str) for a in req["args"])
                and isinstance(req.get("cpus"), list) and req["cpus"] and all(type(c) is int for c in req["cpus"])
                and isinstance(req.get("env"), dict)
                and all(isinstance(k, str) and isinstance(v, str) for k, v in req["env"].items())):
            raise ValueError("malformed request")
        return req, fds
    except BaseException:
        for fd in fds:
            os.close(fd)
        raise


def _child(req: dict, fds: list[int], close: list) -> None:
    """In the forked child (SIGTERM and SIGINT still blocked, as the server blocked them for
    the fork): become ``python -m MODULE ARGS`` in its own session, with the asker's
    environment, directory, CPUs, niceness and umask; never returns. ``close``: the server's
    sockets, selector and other children's pidfds."""
    code = 1
    try:
        try:
            for c in close:
                c.close() if hasattr(c, "close") else os.close(c)
            signal.set_wakeup_fd(-1)
            for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGCHLD):
                signal.signal(sig, signal.SIG_DFL)
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM, signal.SIGINT})
            os.setsid()
            try:                                     # `ps -o comm`, top, pgrep: "fc" or "sitl", not "python"
                with open("/proc/self/comm", "w") as comm:
                    comm.write(req["module"][:15])
            except OSError:
                pass
            for target, fd in enumerate(fds):        # under the server's own sys.std* objects
                os.dup2(fd, target)
                os.close(fd)
            os.chdir(req["cwd"])
            os.environ.clear()
            os.environ.update(req["env"])
            os.sched_setaffinity(0, req["cpus"])
            if req["nice"] > os.nice(0):
                os.nice(req["nice"] - os.nice(0))
            os.umask(req["umask"])
            sys.path[0] = req["cwd"]                 # as `python -m` puts it
            lifecycle.LAUNCHER = req["parent"]       # --exit-with-parent watches the asker, not us
            sys.argv = [req["module"], *req["args"]]
            runpy.run_module(req["module"], run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            if not isinstance(exc.code, (int, type(None))):
                print(exc.code, file=sys.stderr)
        except BaseException:
            traceback.print_exc()
        finally:
            lifecycle.exit_now(code)
    finally:
        os._exit(code)                               # whatever the flush above did: never back into the server


def code_version() -> str:
    """The quadtune tree a child would run: its path and each source file's size and mtime
    (fc, sitl, quadlib: what a pair imports; gcs: its figures, gcs.processes.PRELOAD), so an
    edit after the server started is seen."""
    h = hashlib.sha256(CODE.encode())
    for package in ("fc", "sitl", "quadlib", "gcs"):
        for root, dirs, files in os.walk(os.path.join(CODE, package)):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            for name in sorted(f for f in files if f.endswith(".py")):
                st = os.stat(os.path.join(root, name))
                h.update(f"{root}/{name}:{st.st_size}:{st.st_mtime_ns}\n".encode())
    return h.hexdigest()


def _refusal(req: dict, mine: dict) -> str | None:
    if req["executable"] != mine["executable"]:
        return f"interpreter {req['executable']!r} is not the server's {mine['executable']!r}"
    if req["code"] != mine["code"]:
        return f"the quadtune tree at {CODE} changed since the server started (or is another one)"
    theirs = _import_env(req["env"])
    if theirs != mine["env"]:
        keys = {k for k in {*theirs, *mine["env"]} if theirs.get(k) != mine["env"].get(k)}
        return f"environment differs in {', '.join(sorted(keys))}"
    return None


def serve(path: str, preload: list[str], watch_stdin: bool = True, announce=None) -> int:
    """Serve on ``path`` until SIGTERM or SIGINT (or, with ``watch_stdin``, until stdin closes);
    ``announce(line)`` once listening (default: READY on stdout)."""
    for spec in preload:
        name, _, fn = spec.partition(":")
        module = importlib.import_module(name)
        if fn:
            getattr(module, fn)()
    gc.collect()  # the preload's garbage (the figures' warm-up) not kept for ever
    gc.freeze()   # what the preload made is never scanned by a child's collections: no copy of every page it touched
    if threading.active_count() != 1:   # forking a process with threads copies their locks, held
        print(f"forkserver: {threading.active_count()} threads after the preload; not serving", file=sys.stderr)
        return 1
    mine = {"executable": sys.executable, "env": _import_env(os.environ), "code": code_version()}
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    old = os.umask(0o177)                           # ours alone from the start: a request runs code as us
    try:
        listener.bind(path)
    finally:
        os.umask(old)
    listener.listen(64)
    wake_r, wake_w = socket.socketpair()
    wake_w.setblocking(False)
    signal.set_wakeup_fd(wake_w.fileno())
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: None)         # the wake-up socket says it
    sel = selectors.DefaultSelector()
    sel.register(listener, selectors.EVENT_READ, "accept")
    if watch_stdin:
        sel.register(sys.stdin, selectors.EVENT_READ, "stop")
    sel.register(wake_r, selectors.EVENT_READ, "stop")
    children: dict[int, tuple[int, socket.socket]] = {}   # pidfd -> (pid, the asker's connection)

    def reap(pidfd: int) -> None:
        pid, conn = children.pop(pidfd)
        sel.unregister(pidfd)
        _, status = os.waitpid(pid, 0)
        try:
            _send(conn, {"returncode": os.waitstatus_to_exitcode(status)})
        except OSError:
            pass                                        # the asker is gone
        conn.close()
        os.close(pidfd)

    def answer(conn: socket.socket) -> None:
        """One request: refused (one line why), or a child forked and its pid and pidfd sent."""
        try:
            req, fds = _read_request(conn)
        except Exception as exc:                    # malformed, cut short, too deep, too slow: refused
            _send(conn, {"refused": f"bad request: {type(exc).__name__}: {str(exc)[:200]}"})
            return
        try:
            why = _refusal(req, mine)
            if why:
                _send(conn, {"refused": why})
                return
            sys.stdout.flush()
            sys.stderr.flush()
            blocked = {signal.SIGTERM, signal.SIGINT}  # until the child has its own handlers
            signal.pthread_sigmask(signal.SIG_BLOCK, blocked)
            try:
                pid = os.fork()
                if pid == 0:
                    _child(req, fds, [sel, listener, wake_r, wake_w, *children,
                                      *(c for _, c in children.values()), conn])
            finally:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, blocked)
        finally:
            for fd in fds:
                os.close(fd)
        try:
            pidfd = os.pidfd_open(pid)
        except OSError as exc:                      # cannot watch it: it does not run unwatched
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            _send(conn, {"refused": f"pidfd_open: {exc}"})
            return
        try:
            _send(conn, {"pid": pid}, [pidfd])
        except OSError:                             # the asker gave up meanwhile: no child it does not know of
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            os.close(pidfd)
            return
        children[pidfd] = (pid, conn)
        sel.register(pidfd, selectors.EVENT_READ, "child")

    (announce or (lambda line: print(line, flush=True)))(READY)
    stopping = False
    while not stopping:
        for key, _ in sel.select():
            if key.data == "stop":
                stopping = True
            elif key.data == "child":
                reap(key.fd)
            else:
                try:
                    conn, _ = listener.accept()
                except OSError:                     # out of file descriptors, say: the next one may do
                    time.sleep(0.05)
                    continue
                conn.settimeout(5.0)
                try:
                    answer(conn)
                except OSError:                     # the asker went away mid-answer
                    pass
                finally:
                    if not any(c is conn for _, c in children.values()):
                        conn.close()
    for key in list(sel.get_map().values()):        # from here on only the children's ends matter
        if key.data != "child":
            sel.unregister(key.fileobj)
    for pidfd in list(children):
        signal.pidfd_send_signal(pidfd, signal.SIGTERM)
    end = time.monotonic() + STOP_GRACE_S
    while children:
        ready = sel.select(timeout=max(0.0, end - time.monotonic()) if end != float("inf") else None)
        for key, _ in ready:
            reap(key.fd)
        if not ready and time.monotonic() >= end:
            for pidfd in list(children):
                signal.pidfd_send_signal(pidfd, signal.SIGKILL)
            end = float("inf")
    listener.close()
    os.unlink(path)
    return 0


# ---- the client ----

class Child:
    """A process forked by the server: what our callers use of subprocess.Popen."""

    def __init__(self, conn: socket.socket, pid: int, pidfd: int, args: list[str], stderr):
        self._conn, self._pidfd = conn, pidfd
        self.pid, self.args, self.stderr = pid, args, stderr
        self.returncode: int | None = None
        self._reader: threading.Thread | None = None
        self._err = ""

    def _status(self, timeout_s: float | None) -> bool:
        """Whether the child has ended (its status then in returncode), waiting up to ``timeout_s``."""
        if self.returncode is not None:
            return True
        if self._conn is not None:
            if not select.select([self._conn], [], [], timeout_s)[0]:
                return False
            try:
                self.returncode = int(_recv_message(self._conn)["returncode"])
            except (OSError, ConnectionError, KeyError, ValueError, TypeError):
                pass                   # the server died before it could tell: the child may live on
            self._conn.close()
            self._conn = None
        if self.returncode is None:    # its pidfd is readable once it has ended; its status is lost
            if not select.select([self._pidfd], [], [], timeout_s)[0]:
                return False
            self.returncode = 255
        os.close(self._pidfd)
        return True

    def poll(self) -> int | None:
        self._status(0)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if not self._status(timeout):
            raise subprocess.TimeoutExpired(self.args, timeout)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            try:
                signal.pidfd_send_signal(self._pidfd, sig)
            except ProcessLookupError:
                pass

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)

    def communicate(self, timeout: float | None = None) -> tuple[None, str]:
        """(None, all of stderr), once the child has ended; TimeoutExpired after ``timeout``
        (call again to go on waiting, as with Popen)."""
        if self._reader is None:
            def read():
                self._err = self.stderr.read()
                self.stderr.close()
            self._reader = threading.Thread(target=read, daemon=True)
            self._reader.start()
        end = None if timeout is None else time.monotonic() + timeout
        self._reader.join(timeout)
        if self._reader.is_alive():
            raise subprocess.TimeoutExpired(self.args, timeout)
        self.wait(None if end is None else max(0.0, end - time.monotonic()))
        return None, self._err


def _recv_message(conn: socket.socket) -> dict:
    (n,) = _HEADER.unpack(_recv_exact(conn, _HEADER.size))
    return json.loads(_recv_exact(conn, n))


ASK_TIMEOUT_S = 10.0               # a server that has not answered a request by then is given up
last_refusal: str | None = None   # why the last request was refused, if one was
last_sent = False                  # whether that request had reached the server (it may have forked)


def _ask(path: str, module: str, args: list[str], env: dict, stdio: tuple | None = None):
    """A Child of the server at ``path``, or None if there is none, it is not ours, or it
    refuses (why in ``last_refusal``). ``stdio``: the child's stdin, stdout and stderr, these
    three descriptors of ours (its ``stderr`` attribute then None); default /dev/null, /dev/null
    and a pipe to us."""
    global last_refusal, last_sent
    last_sent = False
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    conn.settimeout(ASK_TIMEOUT_S)
    if stdio is None:
        err_r, err_w = os.pipe()
        devnull = os.open(os.devnull, os.O_RDWR)
        given = [devnull, devnull, err_w]
    else:
        err_r = err_w = devnull = -1
        given = list(stdio)
    fds: list[int] = []
    umask = os.umask(0)
    os.umask(umask)
    try:
        conn.connect(path)
        uid = struct.unpack("3i", conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, 12))[1]
        if uid != os.getuid():
            raise ConnectionError(f"{path} is served by uid {uid}, not ours")
        _send(conn, {"module": module, "args": list(args), "env": dict(env), "cwd": os.getcwd(),
                     "parent": os.getpid(), "executable": sys.executable, "code": code_version(),
                     "cpus": sorted(os.sched_getaffinity(0)), "nice": os.nice(0), "umask": umask},
              given)
        last_sent = True
        head, fds, _, _ = socket.recv_fds(conn, _HEADER.size, 1)
        for fd in fds:
            os.set_inheritable(fd, False)
        head += _recv_exact(conn, _HEADER.size - len(head))
        (n,) = _HEADER.unpack(head)
        answer = json.loads(_recv_exact(conn, n))
        if not isinstance(answer, dict):
            raise ValueError(f"answer {answer!r}")
    except (OSError, ConnectionError, ValueError) as exc:
        last_refusal = f"{path}: {exc}"
        for fd in fds:
            os.close(fd)
        conn.close()
        if err_r >= 0:
            os.close(err_r)
        return None
    finally:
        if stdio is None:
            os.close(err_w)
            os.close(devnull)
    if not isinstance(answer.get("pid"), int) or len(fds) != 1:   # refused: the usual way
        last_sent = False                                          # and nothing forked
        last_refusal = str(answer.get("refused", answer))
        for fd in fds:
            os.close(fd)
        conn.close()
        if err_r >= 0:
            os.close(err_r)
        return None
    conn.settimeout(None)
    return Child(conn, int(answer["pid"]), fds[0], [sys.executable, "-m", module, *args],
                 None if err_r < 0 else open(err_r, "r", encoding="utf-8", errors="replace"))


def spawn(module: str, args, env: dict, server: str | None = None, fallback: bool = True):
    """``python -m MODULE ARGS`` with stdout to /dev/null and stderr a text pipe: forked by the
    server at ``server`` (default ``$QUADTUNE_FORKSERVER``) when one accepts, else a new
    interpreter (subprocess.Popen), or None if not ``fallback``."""
    path = server or os.environ.get(ENV_VAR)
    child = _ask(path, module, list(args), env) if path else None
    if child is not None or not fallback:
        return child
    return subprocess.Popen([sys.executable, "-m", module, *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)


RELAYED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)   # what run_here passes on to the child


def run_here(module: str, args, server: str | None = None) -> int | None:
    """``python -m MODULE ARGS`` forked by the server at ``server`` (default
    ``$QUADTUNE_FORKSERVER``) in our place: on our stdin, stdout and stderr, in our directory
    and environment, each of RELAYED sent to us passed on to it (it runs in a session of its
    own, where a terminal's Ctrl-C does not reach it; those that come while we ask wait until
    it runs), and its exit status ours (128 + N for a signal N, as a shell says it). None,
    with nothing run, if there is no server, it refuses, or one of our three streams is
    closed: the caller runs it itself. 1, with one line on stderr, if the request reached the
    server and its answer did not come back: a child may be running it, and running it here
    too would run it twice. The child learns of our death through ``lifecycle.LAUNCHER``
    (``lifecycle.exit_with_parent``). Not relayed: job control (Ctrl-Z stops us, not it) and
    our resource limits (it has the server's)."""
    path = server or os.environ.get(ENV_VAR)
    if not path:
        return None
    try:
        for fd in (0, 1, 2):
            os.fstat(fd)
    except OSError:                 # a closed stream: the connection would take its number
        return None
    child = None

    def forward(sig, _frame):       # not child.send_signal: its poll would read the status under our wait
        if child is not None:
            try:
                signal.pidfd_send_signal(child._pidfd, sig)
            except OSError:         # it has ended meanwhile
                pass
    signal.pthread_sigmask(signal.SIG_BLOCK, RELAYED)
    try:
        child = _ask(path, module, list(args), dict(os.environ), stdio=(0, 1, 2))
        if child is None:
            if last_sent:
                print(f"{module}: the fork server at {path} took the request and did not answer ({last_refusal})",
                      file=sys.stderr)
                return 1
            return None
        before = {sig: signal.signal(sig, forward) for sig in RELAYED}
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, RELAYED)   # one that came meanwhile: passed on now
    try:
        code = child.wait()
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)
    return code if code >= 0 else 128 - code


def private_socket(prefix: str = "quadtune-fork-") -> str:
    """A socket path in a new directory only we can enter; remove_private() takes both away."""
    return os.path.join(tempfile.mkdtemp(prefix=prefix), "socket")


def remove_private(path: str) -> None:
    shutil.rmtree(os.path.dirname(path), ignore_errors=True)


class Server:
    """A server of our own, started on construction (it imports while we go on) and stopped
    by ``stop`` (or when this process ends: its stdin closes)."""

    def __init__(self, preload: list[str], env: dict | None = None, path: str | None = None):
        """``path``: the socket (its directory the caller's); default a private_socket()."""
        self._private = path is None
        self.path = path or private_socket()
        self.proc = subprocess.Popen([sys.executable, "-m", "quadlib.forkserver", self.path, *preload],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     env=env, start_new_session=True)
        self._ready: bool | None = None

    def ready(self, timeout_s: float = 120.0) -> bool:
        """True once it listens (False if it died or took longer, and from then on)."""
        if self._ready is None:
            if self.proc.poll() is None and select.select([self.proc.stdout], [], [], timeout_s)[0]:
                self._ready = self.proc.stdout.readline().strip() == READY
            else:
                self._ready = False
        return self._ready and self.proc.poll() is None

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=STOP_GRACE_S + 5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._private:
            remove_private(self.path)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print("usage: python -m quadlib.forkserver SOCKET [MODULE[:FUNCTION]]...", file=sys.stderr)
        sys.exit(2)
    sys.exit(serve(sys.argv[1], sys.argv[2:]))
