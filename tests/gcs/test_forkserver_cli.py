"""GIVEN ``gcs forkserver`` running, as a user starts it, and its export line in the environment
WHEN ``gcs fly`` and ``gcs launch`` start their pairs THEN the pairs are forked from it (its
children, started in a fraction of a new interpreter's time) and fly the plain processes' bits,
and `gcs fly`'s figures, drawn by the server's children, are the plain run's files;
`gcs fly` itself runs in a child of the server, saying what the plain command says, and stops
when its command is killed; Ctrl-C stops the server and its children; a socket path already
there gets one line and status 2."""
from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadlib import forkserver
from quadlib.simlink import gcs_port
from tests.pairs import OWN_CHILDREN_ENV
from tests.paths import ROOT


def children_of(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


@pytest.fixture
def server(tmp_path):
    """(the `gcs forkserver` process, the environment its export line gives)"""
    proc = subprocess.Popen([sys.executable, "-m", "gcs", "forkserver", "--socket", str(tmp_path / "fork.sock")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            env=OWN_CHILDREN_ENV)
    try:
        line = proc.stdout.readline()
        assert line == f"export {forkserver.ENV_VAR}={tmp_path / 'fork.sock'}\n", (line, proc.stderr.read())
        assert "Ctrl-C stops it" in proc.stdout.readline()
        yield proc, {**OWN_CHILDREN_ENV, forkserver.ENV_VAR: str(tmp_path / "fork.sock")}
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)


def fly(out: Path, env: dict) -> dict:
    r = subprocess.run([sys.executable, "-m", "gcs", "fly", "missions/figure8.yaml", "--out", str(out)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT, env=env)
    assert r.returncode == 0, r.stderr
    return json.loads((out / "timing.json").read_text())["phases_s"]


def test_gcs_fly_with_the_export_forks_its_pair_and_flies_the_plain_bits(server, tmp_path):
    _, env = server
    forked = fly(tmp_path / "forked", env)
    plain = fly(tmp_path / "plain", OWN_CHILDREN_ENV)
    for name in ("flight.csv", "path3d.png", "errors.png", "indices.png"):   # the figures drawn by the server's children
        assert (tmp_path / "forked" / name).read_bytes() == (tmp_path / "plain" / name).read_bytes(), name
    a, b = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("forked", "plain"))
    assert [a[k] for k in ("iae", "ise", "itae", "itse")] == [b[k] for k in ("iae", "ise", "itae", "itse")]
    # two interpreters importing numba and scipy (seconds) against two forks (tens of ms)
    assert forked["mission_and_pair_start_s"] < 0.5 * plain["mission_and_pair_start_s"], (forked, plain)


def test_ctrl_c_stops_the_server_and_the_pairs_forked_from_it(server, tmp_path):
    proc, env = server
    launch = subprocess.Popen([sys.executable, "-m", "gcs", "launch", "--speedup", "0", "--log-dir", str(tmp_path)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)
    try:
        first = launch.stdout.readline()
        assert first.startswith("instance "), (first, launch.stderr.read() if launch.poll() is not None else "")
        kids = children_of(proc.pid)
        assert len(kids) == 2 and children_of(launch.pid) == []     # the pair is the server's, not launch's
        instance = int(first.split()[1].rstrip(":"))
        assert f"127.0.0.1:{gcs_port(instance)}" in launch.stdout.readline()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
        assert all(not Path(f"/proc/{k}").exists() or "Z" == Path(f"/proc/{k}/stat").read_text().rsplit(")", 1)[1].split()[0]
                   for k in kids)
        _, err = launch.communicate(timeout=30)
        assert launch.returncode == 1 and "a child process exited; stopping" in err, err
    finally:
        if launch.poll() is None:
            launch.kill()
            launch.wait()
    assert not (tmp_path / "fork.sock").exists()


def test_a_socket_path_already_there_gets_one_line_and_status_2(tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("")
    r = subprocess.run([sys.executable, "-m", "gcs", "forkserver", "--socket", str(taken)], capture_output=True,
                       text=True, timeout=60, cwd=ROOT)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and str(taken) in r.stderr, r.stderr
    assert taken.read_text() == ""


def _comm(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/comm").read_text().strip()
    except OSError:
        return ""


def test_gcs_fly_with_the_export_runs_in_a_child_of_the_server_and_says_what_the_plain_one_says(server, tmp_path):
    """`gcs fly` relays itself to a child of the server (quadlib.forkserver.run_here), which
    has gcs's imports loaded: the command the user started has no child of its own while it
    flies, one of the server's children is `gcs`, and what it prints on stdout and stderr,
    and its exit status, are the plain command's — a flight (wall times aside) and a usage
    error alike."""
    proc, env = server
    cmd = [sys.executable, "-m", "gcs", "fly", "missions/figure8.yaml", "--speedup", "4"]
    relayed = subprocess.Popen([*cmd, "--out", str(tmp_path / "relayed")], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)
    try:
        first = relayed.stdout.readline()            # the pair is up, the figure-8 flies (7 s at 4x)
        assert first.startswith("flying missions/figure8.yaml with smc on instance "), first
        assert children_of(relayed.pid) == []
        assert "gcs" in [_comm(k) for k in children_of(proc.pid)]
        rest, err = relayed.communicate(timeout=120)
    finally:
        if relayed.poll() is None:
            relayed.kill()
            relayed.wait()
    plain = subprocess.run([*cmd, "--out", str(tmp_path / "plain")], capture_output=True, text=True, timeout=300,
                           cwd=ROOT, env=OWN_CHILDREN_ENV)
    assert relayed.returncode == plain.returncode == 0, (err, plain.stderr)

    def said(text):   # the wall time and the instance claimed (the other worker's tests claim too) aside
        text = re.sub(r"in [\d.]+ s of wall time", "in … s of wall time", text)
        return re.sub(r"on instance \d+", "on instance N", text).replace(str(tmp_path / "plain"), "OUT")
    assert said((first + rest).replace(str(tmp_path / "relayed"), str(tmp_path / "plain"))) == said(plain.stdout)
    assert err == plain.stderr
    bad = [sys.executable, "-m", "gcs", "fly", "--speedup", "-1"]
    r = subprocess.run(bad, capture_output=True, text=True, timeout=60, cwd=ROOT, env=env)
    p = subprocess.run(bad, capture_output=True, text=True, timeout=60, cwd=ROOT, env=OWN_CHILDREN_ENV)
    assert (r.returncode, r.stdout, r.stderr) == (p.returncode, p.stdout, p.stderr) and r.returncode == 2, r.stderr


def test_a_relayed_gcs_fly_whose_command_is_killed_stops_with_its_pair(server, tmp_path):
    """SIGKILL leaves the user's command no time to pass anything on: the server's child that
    runs the flight sees it go (lifecycle.LAUNCHER) and stops as on Ctrl-C, its pair with it."""
    proc, env = server
    relayed = subprocess.Popen([sys.executable, "-m", "gcs", "fly", "missions/figure8.yaml", "--speedup", "1",
                                "--out", str(tmp_path / "run")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, cwd=ROOT, env=env)
    first = relayed.stdout.readline()                # flying, in real time (29 s)
    assert first.startswith("flying "), first
    kids = children_of(proc.pid)
    assert sorted(_comm(k) for k in kids) == ["fc", "gcs", "sitl"], [_comm(k) for k in kids]
    relayed.kill()
    relayed.wait()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and [k for k in children_of(proc.pid) if _comm(k)]:
        time.sleep(0.1)
    assert [k for k in children_of(proc.pid) if _comm(k)] == [], [_comm(k) for k in children_of(proc.pid)]
    assert not (tmp_path / "run" / "summary.json").exists()
