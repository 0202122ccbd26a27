"""Start and stop a simulator + flight-controller pair as child processes."""
from __future__ import annotations

import collections
import fcntl
import os
import queue
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from quadlib import forkserver
from quadlib.simlink import fc_port, gcs_port, sim_port

MAX_INSTANCE = 4000
# where each kind of pair claims its instances from (the first free one from here up):
# `gcs launch` and `gcs fly` 0, a local campaign's workers 100 (gcs.campaign), the tests 500
# (tests/pairs.py), the bench 300 (harness/bench.py); each has --instance to choose another
FIRST_FLY_INSTANCE = 0
FIRST_CAMPAIGN_INSTANCE = 100
READY_TIMEOUT_S = 300.0
# what a fork server imports and warms for the pairs it forks (quadlib.forkserver; its children
# then start in milliseconds): the simulator's and the flight controller's code and kernels,
# matplotlib with the flight figures, which `gcs fly` asks it to draw (gcs.fly.write_outputs),
# and what `gcs fly` itself imports, which it runs in a child of the server (gcs/__main__.py)
PRELOAD = ("sitl.server", "sitl.kernel:warm_up", "fc.autopilot:warm_up", "gcs.plots:warm_up", "gcs.optimizers",
           "gcs.fly")


def ports(instance: int) -> tuple[int, int, int]:
    """(simulator, ground-station, FC-listen) UDP ports of one instance."""
    return sim_port(instance), gcs_port(instance), fc_port(instance)


def _free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


def free_instance(start: int = 0) -> int:
    """The first instance ≥ ``start`` whose three UDP ports are free."""
    for i in range(start, MAX_INSTANCE):
        if all(_free(p) for p in ports(i)):
            return i
    raise RuntimeError("no free simulator instance: every port pair up to 4000 is taken")


def cpu_for(instance: int) -> int | None:
    """The CPU a pair on ``instance`` runs on: this machine's CPUs in turn, so pairs on
    consecutive instances get different ones. A pair's two processes share it and block on
    their sockets instead of spinning (quadlib.spin says why). QUADTUNE_PIN=0 in the
    environment leaves pairs unpinned and spinning."""
    if os.environ.get("QUADTUNE_PIN", "1") == "0":
        return None
    cpus = sorted(os.sched_getaffinity(0))
    return cpus[instance % len(cpus)]


CLAIMS_DIR = Path(tempfile.gettempdir()) / "quadtune-instances"


def claim_instance(start: int = 0) -> tuple[int, int]:
    """(instance, lock fd): a free instance held by an exclusive lock on this host until the
    fd is closed (or the process dies), so pairs started by separate processes — campaign
    workers, Dask workers — never pick the same ports."""
    CLAIMS_DIR.mkdir(exist_ok=True)
    for i in range(start, MAX_INSTANCE):
        fd = os.open(CLAIMS_DIR / f"{i}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        if all(_free(p) for p in ports(i)):
            return i, fd
        os.close(fd)
    raise RuntimeError("no free simulator instance: every port pair up to 4000 is taken")


ECHO_BACKLOG = 1000   # lines waiting for a slow echo stream before further ones are dropped


class _Tail:
    """Drains a child's stderr (a full pipe would block the child) and keeps its last lines;
    with ``echo`` (a text stream) also copies each line there, prefixed ``prefix`` unless the
    child already wrote it. The copy goes through a queue and a thread of its own, so a
    stream that blocks (a terminal paused with Ctrl-S, a pipe nobody reads) holds up only
    that thread: past ECHO_BACKLOG lines behind, lines are dropped and counted, never the child."""

    def __init__(self, proc: subprocess.Popen, banner: str, keep: int = 20, echo=None, prefix: str = ""):
        self.lines: collections.deque = collections.deque(maxlen=keep)
        self.ready, self.done = threading.Event(), threading.Event()
        self.dropped = 0
        self._echo = None
        if echo is not None:
            self._echo = queue.Queue(maxsize=ECHO_BACKLOG)
            threading.Thread(target=self._write, args=(echo, prefix), daemon=True).start()
        threading.Thread(target=self._read, args=(proc.stderr, banner), daemon=True).start()

    def _read(self, stream, banner: str) -> None:
        try:
            for line in stream:
                line = line.rstrip()
                self.lines.append(line)
                if line.startswith(banner):
                    self.ready.set()
                if self._echo is not None:
                    try:
                        self._echo.put_nowait(line)
                    except queue.Full:
                        self.dropped += 1
        finally:
            stream.close()
            self.done.set()

    def _write(self, stream, prefix: str) -> None:
        while True:
            line = self._echo.get()
            try:
                stream.write((line if line.startswith(prefix) else prefix + line) + "\n")
                stream.flush()
            except (OSError, ValueError):   # the stream was closed: stop echoing, keep draining
                return
            finally:
                self._echo.task_done()

    def drain(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for the child's last lines to reach the echo stream."""
        end = time.monotonic() + timeout_s
        self.done.wait(timeout_s)
        while self._echo is not None and self._echo.unfinished_tasks and time.monotonic() < end:
            time.sleep(0.01)

    def last(self) -> str:
        return self.lines[-1] if self.lines else ""


@dataclass
class Pair:
    """``python -m sitl`` + ``python -m fc`` on one instance; a context manager."""

    instance: int
    controller: str = "smc"
    start_ned: tuple = (0.0, 0.0, 0.0)
    speedup: float = 0.0
    log_dir: Path = Path("runs/fc")
    sim_args: tuple = ()
    fc_args: tuple = ()
    cpu: int | None = -1                # -1: cpu_for(instance); None: not pinned
    echo: object = None                 # a text stream: each child's stderr lines copied there as they come
    procs: list = field(default_factory=list)
    stderr: list = field(default_factory=list)

    @property
    def url(self) -> str:
        return f"udpin:127.0.0.1:{ports(self.instance)[1]}"

    def start(self, ready_timeout_s: float = READY_TIMEOUT_S) -> "Pair":
        """Start both and return once each has said it is listening (the first run of a
        fresh install compiles the numba kernels before that: tens of seconds)."""
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        cpu = cpu_for(self.instance) if self.cpu == -1 else self.cpu
        pin = () if cpu is None else ("--cpu", str(cpu))
        n, e, d = self.start_ned
        sim = [sys.executable, "-m", "sitl", "--instance", str(self.instance), "--start-ned", f"{n},{e},{d}",
               "--speedup", str(self.speedup), *pin, *self.sim_args]
        fc = [sys.executable, "-m", "fc", "--instance", str(self.instance), "--controller", self.controller,
              "--log-dir", str(self.log_dir), *pin, *self.fc_args]
        # each one's listening line (sitl/__main__.py, fc/__main__.py); a refusal such as
        # "fc: instance 3: cannot listen on ..." starts alike and must not count as ready
        for cmd, prefix, banner in ((sim, "sitl: ", f"sitl: instance {self.instance} on "),
                                    (fc, "fc: ", f"fc: instance {self.instance}, ")):
            proc = forkserver.spawn(cmd[2], cmd[3:], env)   # forked by $QUADTUNE_FORKSERVER's server if set
            self.procs.append(proc)
            self.stderr.append(_Tail(proc, banner, echo=self.echo, prefix=prefix))
        deadline = time.monotonic() + ready_timeout_s
        for proc, tail in zip(self.procs, self.stderr):
            while not tail.ready.wait(0.05):
                if proc.poll() is not None or time.monotonic() > deadline:
                    tail.done.wait(1.0)
                    why = tail.last() or (f"{proc.args[2]} exited with status {proc.returncode}"
                                          if proc.poll() is not None else
                                          f"{proc.args[2]} not listening after {ready_timeout_s:g} s")
                    self.stop()
                    raise RuntimeError(why)
        return self

    def alive(self) -> bool:
        return bool(self.procs) and all(p.poll() is None for p in self.procs)

    @property
    def forked(self) -> bool:
        """Both forked by a fork server (not new interpreters): one that took our code."""
        return bool(self.procs) and all(isinstance(p, forkserver.Child) for p in self.procs)

    def terminate(self) -> None:
        """Ask both to stop (SIGTERM) without waiting; stop() then waits (asking again is
        harmless: their handler only ends the loop)."""
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)

    def stop(self) -> None:
        self.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for t in self.stderr:
            t.drain(1.0)
        self.procs.clear()
        self.stderr.clear()

    def __enter__(self) -> "Pair":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
