"""Launch a real simulator + flight-controller pair for a test and connect a GCS link."""
from __future__ import annotations

import contextlib
import fcntl
import os
import subprocess
import threading
import time

from gcs.link import Link
from gcs.processes import CLAIMS_DIR, claim_instance
from quadlib import forkserver
from tests.missions import figure8_items, hop_items  # noqa: F401  (re-exported: tests import them from here)

ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
# for a process whose pairs a test finds by their parent pid (a campaign it kills, a Dask worker):
# without the suite's fork server, they are its own children
OWN_CHILDREN_ENV = {k: v for k, v in os.environ.items() if k != forkserver.ENV_VAR}


def spawn(module: str, *args: str):
    """``python -m MODULE ARGS`` (a subprocess.Popen, or forked by the suite's fork server: conftest)."""
    return forkserver.spawn(module, args, ENV)


def stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.terminate()
    try:
        return proc.communicate(timeout=10)[1]
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()[1]


# Tests claim their instances from here up, as gcs does (a lock per instance on this host), so
# the suite passes beside a running campaign (100+), a bench (300+) or a user's `gcs launch` (0).
FIRST_TEST_INSTANCE = 500


@contextlib.contextmanager
def claimed():
    """A free instance, held for the test as ``gcs`` holds one (quadlib ports, lock file)."""
    instance, fd = claim_instance(FIRST_TEST_INSTANCE)
    try:
        yield instance
    finally:
        os.close(fd)


@contextlib.contextmanager
def held(instance: int, timeout_s: float = 120.0):
    """Instance ``instance`` held by this test as gcs holds one (its lock file), waited for up to
    ``timeout_s``: after a gcs command that claimed it exits, a test on the other xdist worker
    (or a campaign) may claim it the moment it is let go and bind its ports. Held, nobody else
    binds them, so a port found busy is one the command left behind."""
    CLAIMS_DIR.mkdir(exist_ok=True)
    fd = os.open(CLAIMS_DIR / f"{instance}.lock", os.O_CREAT | os.O_RDWR, 0o666)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"instance {instance} stayed claimed by another process for {timeout_s:g} s")
                time.sleep(0.05)
        yield instance
    finally:
        os.close(fd)


# `gcs upload` (or any gcs command with --timeout) to a pair(connect=False), which yields as soon as
# its processes are spawned: their FC may take longer than the default 10 s to send its first
# HEARTBEAT on a loaded machine (seen beside a campaign: a failed run)
FIRST_HEARTBEAT = ("--timeout", "60")


@contextlib.contextmanager
def pair(instance: int, tmp_path, sim_args=(), fc_args=(), connect=True, signing_key: bytes | None = None):
    """(link, sim, fc): sitl starting at the figure-8's start (3, 0, 0), fc logging to tmp_path;
    the link signs with ``signing_key`` if given."""
    sim = spawn("sitl", "--instance", str(instance), "--start-ned", "0,3,0", *sim_args)
    fc = spawn("fc", "--instance", str(instance), "--log-dir", str(tmp_path), *fc_args)
    link = None
    try:
        if connect:
            link = Link(f"udpin:127.0.0.1:{14550 + 10 * instance}", timeout_s=20, signing_key=signing_key)
            link.wait_ready()
        yield link, sim, fc
    finally:
        if link is not None:
            link.close()
        fc_err = stop(fc)
        stop(sim)
    # the FC's last line of defence catches what a handler raised and flies on; a test fails on it
    assert "handler_error" not in fc_err, fc_err


@contextlib.contextmanager
def raw_pair(log_dir, sim_args=(), fc_args=()):
    """A claimed pair driven by tests.rawgcs.RawGCS (raw pymavlink, not gcs.link), ready:
    the FC hears its simulator. For module fixtures shared by many tests."""
    from tests.rawgcs import RawGCS

    with claimed() as instance, pair(instance, log_dir, sim_args=sim_args, fc_args=fc_args, connect=False):
        g = RawGCS(instance)
        try:
            g.wait_ready()
            yield g
        finally:
            g.close()


@contextlib.contextmanager
def settled(g):
    """A test's turn on a shared RawGCS pair: disarmed on the ground before and after."""
    g.settle()
    try:
        yield g
    finally:
        g.settle()


@contextlib.contextmanager
def flying_beside(instance: int, tmp_path, items=None, system_id: int = 200):
    """A mission (default the hop) flown at real time (the simulator at --speedup 1) by
    gcs.link in a thread, and beside it a second ground station (tests.rawgcs.RawGCS, on the
    FC's own port, system ``system_id``): yields (second, fc, result) once the vehicle is
    armed; ``result["wait_end"]()`` waits for the flight's end inside the block; after the
    block the flight has ended and result["log"] holds its log."""
    from pymavlink.dialects.v20 import common as mav

    from quadlib import flightlog
    from quadlib import mission as M
    from tests.rawgcs import RawGCS

    with pair(instance, tmp_path, sim_args=("--speedup", "1")) as (link, sim, fc):
        link.reset_vehicle()
        assert link.upload(items or hop_items()) == M.ACCEPTED
        second = RawGCS(instance, system_id=system_id, second=True)
        result = {}
        flight = threading.Thread(target=lambda: result.update(rep=link.fly_mission(timeout_s=120)))
        result["wait_end"] = flight.join
        try:
            second.wait_ready()
            flight.start()
            second.expect("HEARTBEAT", lambda m: m.get_srcComponent() == 1
                          and m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, 5.0, "armed")
            yield second, fc, result
        finally:
            if flight.ident is not None:
                flight.join()
            second.close()
        result["log"] = flightlog.read(result["rep"].log_path)[0]
