"""GIVEN the fork server (quadlib.forkserver; the suite runs one per worker, tests/conftest.py)
THEN a simulator and flight controller forked from it are what ``python -m`` would start: they
listen, fly the figure-8 to the in-process harness's bits (tests/fc/test_autopilot_flights.py
does so on every pair), end with the status subprocess would report, and follow their asker
out with --exit-with-parent; a request it must not serve (another import environment) gets a
plain process, and a malformed one a refusal while the server goes on serving."""
from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs.processes import PRELOAD
from quadlib import forkserver
from tests.pairs import ENV, pair, spawn, stop


def parent_of(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def server_pid() -> int:
    """The suite's server: our child serving $QUADTUNE_FORKSERVER (its forks share its cmdline,
    but they are its children, not ours)."""
    path = os.environ[forkserver.ENV_VAR].encode()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmd = (entry / "cmdline").read_bytes().split(b"\0")
                if cmd[1:4] == [b"-m", b"quadlib.forkserver", path] and parent_of(int(entry.name)) == os.getpid():
                    return int(entry.name)
            except (OSError, IndexError):
                continue
    raise AssertionError(f"no child of ours serves {path.decode()}")


def test_a_forked_pair_is_the_servers_child_answers_mavlink_and_stops_as_popen_says(tmp_path, instance):
    with pair(instance, tmp_path) as (link, sim, fc):
        assert isinstance(fc, forkserver.Child) and isinstance(sim, forkserver.Child)
        assert parent_of(fc.pid) == parent_of(sim.pid) == server_pid()
        assert [Path(f"/proc/{p.pid}/comm").read_text() for p in (fc, sim)] == ["fc\n", "sitl\n"]   # as ps shows them
        hb = link.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
        assert hb is not None and hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
        assert fc.poll() is None
    # tests.pairs.pair stopped both with SIGTERM: their handlers end the loop, exit 0, and say so
    assert fc.returncode == 0 and sim.returncode == 0


def test_a_killed_child_reports_the_signal_as_subprocess_does(tmp_path, instance):
    fc = spawn("fc", "--instance", str(instance), "--log-dir", str(tmp_path))
    assert fc.stderr.readline().startswith(f"fc: instance {instance}, ")
    with pytest.raises(subprocess.TimeoutExpired):
        fc.wait(timeout=0.2)
    fc.kill()
    assert fc.wait(timeout=10) == -signal.SIGKILL
    fc.kill()                                   # ended and reaped: nothing to signal, no error
    assert stop(fc) == ""


def test_another_import_environment_gets_a_plain_python(tmp_path, instance):
    env = {**ENV, "NUMBA_OPT": "1"}           # numba read it at import: a fork would not honour it
    fc = forkserver.spawn("fc", ["--instance", str(instance), "--log-dir", str(tmp_path)], env)
    try:
        assert isinstance(fc, subprocess.Popen) and parent_of(fc.pid) == os.getpid()
        assert forkserver.last_refusal == "environment differs in NUMBA_OPT"
        assert fc.stderr.readline().startswith(f"fc: instance {instance}, ")
    finally:
        err = stop(fc)
    assert "fc: stopped after 0 flights" in err


@pytest.mark.parametrize("send", [b"\xff\xff\xff\xff", b"\x00\x00\x00\x05nope!", b"\x00\x00"],
                         ids=["huge", "no-fds", "cut-short"])
def test_a_malformed_request_is_refused_and_the_server_goes_on(send, tmp_path, instance):
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(15)
        s.connect(os.environ[forkserver.ENV_VAR])
        s.sendall(send)
        s.shutdown(socket.SHUT_WR)
        answer = s.recv(4096)
    assert b'"refused": "bad request' in answer, answer
    fc = spawn("fc", "--instance", str(instance), "--log-dir", str(tmp_path))
    try:
        assert isinstance(fc, forkserver.Child) and fc.stderr.readline().startswith(f"fc: instance {instance}, ")
    finally:
        stop(fc)


LAUNCHER = """
import sys, time
from quadlib import forkserver
fc = forkserver.spawn("fc", ["--instance", sys.argv[1], "--log-dir", sys.argv[2], "--exit-with-parent"],
                      dict(__import__("os").environ))
print(type(fc).__name__, fc.pid, forkserver.last_refusal, flush=True)
print(fc.stderr.readline(), end="", flush=True)
time.sleep(600)
"""


def test_exit_with_parent_follows_the_process_that_asked_not_the_server(tmp_path, instance):
    launcher = subprocess.Popen([sys.executable, "-c", LAUNCHER, str(instance), str(tmp_path)],
                                stdout=subprocess.PIPE, text=True, env=ENV)
    try:
        kind, pid, why = launcher.stdout.readline().split(maxsplit=2)
        assert kind == "Child" and parent_of(int(pid)) == server_pid(), why
        assert launcher.stdout.readline().startswith(f"fc: instance {instance}, ")
    finally:
        launcher.kill()
        launcher.wait()
    end = time.monotonic() + 10
    while time.monotonic() < end and Path(f"/proc/{pid}").exists():
        time.sleep(0.05)
    assert not Path(f"/proc/{pid}").exists(), "the FC outlived the ground station that launched it"


@contextlib.contextmanager
def own_server_with_an_fc(tmp_path, instance):
    """(a server of the test's own, an FC forked from it and listening); the server stopped after."""
    server = forkserver.Server(list(PRELOAD), env=ENV)
    try:
        assert server.ready()
        fc = forkserver.spawn("fc", ["--instance", str(instance), "--log-dir", str(tmp_path)], ENV, server.path)
        assert isinstance(fc, forkserver.Child) and parent_of(fc.pid) == server.proc.pid
        assert fc.stderr.readline().startswith(f"fc: instance {instance}, ")
        yield server, fc
    finally:
        server.stop()


def test_a_stopped_server_stops_its_children_first(tmp_path, instance):
    with own_server_with_an_fc(tmp_path, instance) as (server, fc):
        pass
    assert server.proc.returncode == 0
    assert fc.wait(timeout=1) == 0 and "fc: stopped after 0 flights" in stop(fc)   # SIGTERM'd, in its own way
    assert not Path(server.path).parent.exists()


def test_no_server_or_a_stale_socket_path_gives_a_plain_python(tmp_path, instance):
    fc = forkserver.spawn("fc", ["--instance", str(instance), "--log-dir", str(tmp_path)], ENV,
                          str(tmp_path / "no-such-socket"))
    try:
        assert isinstance(fc, subprocess.Popen)
        assert fc.stderr.readline().startswith(f"fc: instance {instance}, ")
    finally:
        stop(fc)
    assert json.dumps(fc.args[1:3]) == '["-m", "fc"]'
    assert "no-such-socket" in forkserver.last_refusal


def test_an_edited_tree_gets_a_plain_python_until_the_server_is_restarted(tmp_path, instance):
    edited = Path(forkserver.CODE) / "fc" / "telemetry.py"
    st = edited.stat()
    os.utime(edited, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))   # as an editor saving it leaves it
    try:
        fc = forkserver.spawn("fc", ["--instance", str(instance), "--log-dir", str(tmp_path)], ENV)
    finally:
        os.utime(edited, ns=(st.st_atime_ns, st.st_mtime_ns))
    try:
        assert isinstance(fc, subprocess.Popen), "a fork would fly the code as it was when the server started"
        assert "changed since the server started" in forkserver.last_refusal
    finally:
        stop(fc)


def test_a_child_deaf_to_sigterm_is_killed_when_the_server_stops(tmp_path, instance):
    with own_server_with_an_fc(tmp_path, instance) as (server, fc):
        os.kill(fc.pid, signal.SIGSTOP)            # a stopped process takes no SIGTERM
        t0 = time.monotonic()
    assert server.proc.returncode == 0
    assert forkserver.STOP_GRACE_S <= time.monotonic() - t0 < forkserver.STOP_GRACE_S + 5
    assert fc.wait(timeout=1) == -signal.SIGKILL


def test_a_dead_server_leaves_its_child_running_and_waitable(tmp_path, instance):
    with own_server_with_an_fc(tmp_path, instance) as (server, fc):
        server.proc.kill()
        server.proc.wait()
        assert fc.poll() is None                   # its status can no longer come, but it runs
        with pytest.raises(subprocess.TimeoutExpired):
            fc.wait(timeout=0.3)
        fc.terminate()                             # still reachable by its pidfd
        assert fc.wait(timeout=10) == 255          # ended; its status went with the server


RUN_HERE = """
import json, os, sys
from quadlib import forkserver
if sys.argv[1] == "closed":
    os.close(0)
forkserver.ASK_TIMEOUT_S = 1.0
code = forkserver.run_here("quadlib.params", [], server=sys.argv[2])
print(json.dumps({"code": code, "sent": forkserver.last_sent}), file=sys.stderr if sys.argv[1] == "closed" else sys.stdout)
"""


@pytest.mark.parametrize("case", ["no answer", "closed"])
def test_run_here_never_runs_a_command_twice_nor_hands_its_connection_over_as_a_stream(tmp_path, case):
    """run_here hands the child our three streams. A server that took the request and did not
    answer may have forked it: 1 and one line, not None (the caller would run it a second
    time). A closed stdin would give the connection its number, and the child the
    connection as its stdin: None before anything is asked."""
    import threading

    path = str(tmp_path / "mute.sock")
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(1)
    took = []

    def mute():                        # reads the request, answers nothing
        listener.settimeout(10)
        try:
            conn, _ = listener.accept()
        except OSError:
            return
        took.append(conn.recv(1 << 20))
        time.sleep(3)
        conn.close()
    t = threading.Thread(target=mute, daemon=True)
    t.start()
    r = subprocess.run([sys.executable, "-c", RUN_HERE, case, path], capture_output=True, text=True, timeout=60)
    t.join(5)
    listener.close()
    if case == "closed":
        assert json.loads(r.stderr) == {"code": None, "sent": False} and took == []
    else:
        assert json.loads(r.stdout) == {"code": 1, "sent": True}, r.stderr
        assert took and r.stderr.count("\n") == 1 and "took the request and did not answer" in r.stderr, r.stderr
