"""Start and stop a simulator + flight-controller pair as child processes."""
from __future__ import annotations

import fcntl
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from quadlib.simlink import fc_port, gcs_port, sim_port

MAX_INSTANCE = 4000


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


def free_instance(start: int = 0, taken=()) -> int:
    """The first instance ≥ ``start`` whose three UDP ports are free."""
    for i in range(start, MAX_INSTANCE):
        if i not in taken and all(_free(p) for p in ports(i)):
            return i
    raise RuntimeError("no free simulator instance: every port pair up to 4000 is taken")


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
    procs: list = field(default_factory=list)

    @property
    def url(self) -> str:
        return f"udpin:127.0.0.1:{ports(self.instance)[1]}"

    def start(self) -> "Pair":
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        n, e, d = self.start_ned
        sim = [sys.executable, "-m", "sitl", "--instance", str(self.instance), "--start-ned", f"{n},{e},{d}",
               "--speedup", str(self.speedup), *self.sim_args]
        fc = [sys.executable, "-m", "fc", "--instance", str(self.instance), "--controller", self.controller,
              "--log-dir", str(self.log_dir), *self.fc_args]
        for cmd in (sim, fc):
            self.procs.append(subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                               env=env, start_new_session=True))
        time.sleep(0.05)
        for p in self.procs:
            if p.poll() is not None:
                err = p.stderr.read().strip().splitlines()
                self.stop()
                raise RuntimeError(err[-1] if err else f"{p.args[2]} exited with status {p.returncode}")
        return self

    def alive(self) -> bool:
        return bool(self.procs) and all(p.poll() is None for p in self.procs)

    def stop(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            if p.stderr:
                p.stderr.close()
        self.procs.clear()

    def __enter__(self) -> "Pair":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
