"""MAVProxy 1.8 (PyPI ``MAVProxy``) driven through its prompt, as a user types: a real
third-party ground station for the tests. ``session`` starts ``mavproxy.py`` on a UDP
port, types each command after its pause, stops it and returns everything it printed;
``timed_session`` returns each printed line with the moment it came (MAVProxy unbuffered)."""
from __future__ import annotations

import os
import re
import subprocess
import threading
import time

MODULES = "signing,cmdlong,arm,mode"   # MAVProxy loads many modules by default; these keep it quick


def _start(port: int, cwd, modules: str, master: str | None, unbuffered: bool = False) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"} if unbuffered else None
    return subprocess.Popen(["mavproxy.py", f"--master={master or f'udpin:127.0.0.1:{port}'}", "--nowait",
                             f"--default-modules={modules}"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=cwd, env=env)


def _stop(proc: subprocess.Popen, timeout_s: float, drain: bool) -> str:
    """Stop MAVProxy (it does not stop at the end of its input): SIGTERM, then SIGKILL after
    ``timeout_s``; what it printed since, if ``drain`` (else another reader has its output)."""
    proc.terminate()
    try:
        out = proc.communicate(timeout=timeout_s)[0] if drain else proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out = proc.communicate()[0] if drain else proc.wait()
    return out if drain else ""


ONLINE = r"online system \d+"   # what MAVProxy prints once it has heard the vehicle's HEARTBEAT


def session(port: int, commands: list[tuple[float, str]], cwd, modules: str = MODULES, seconds: float = 40.0,
            master: str | None = None) -> str:
    """MAVProxy's output after typing ``commands`` ((pause s, or a regular expression to wait
    for as in timed_session; line) each) at its prompt.
    It listens on ``udpin:127.0.0.1:PORT`` (or ``master``), writes its logs in ``cwd``. The
    first pause counts from MAVProxy's "online system" (it has heard the vehicle: a command
    typed before goes nowhere; it takes seconds to start, more on a loaded machine), or from
    ``seconds`` after its start if it never prints it."""
    lines = timed_session(port, commands, cwd, modules, master, ready=ONLINE, ready_s=seconds)
    return "\n".join(text for _, text in lines) + "\n"


def timed_lines(port: int, until: str, cwd, modules: str = MODULES, timeout_s: float = 30.0,
                master: str | None = None) -> list[tuple[float, str]]:
    """[(wall seconds since ``mavproxy.py`` was started, line)] of what it prints, until a line
    containing ``until`` (included) or ``timeout_s``; then it is stopped."""
    import selectors

    t0 = time.monotonic()
    proc = _start(port, cwd, modules, master, unbuffered=True)
    lines: list[tuple[float, str]] = []
    try:
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        while time.monotonic() - t0 < timeout_s:
            if not sel.select(timeout=0.1):
                continue
            line = proc.stdout.readline()
            if not line:
                break
            lines.append((time.monotonic() - t0, line.rstrip("\n")))
            if until in line:
                break
    finally:
        _stop(proc, 10.0, drain=True)
    return lines


def timed_session(port: int, commands: list[tuple[float | str, str]], cwd, modules: str = MODULES,
                  master: str | None = None, wait_s: float = 120.0, ready: str | None = None,
                  ready_s: float = 40.0) -> list[tuple[float, str]]:
    """As ``session``, but [(monotonic s when printed, line)]: MAVProxy's output read as it
    comes (unbuffered). A command's pause may instead be a regular expression: the line is
    typed once MAVProxy has printed a line matching it (AssertionError after ``wait_s``).
    ``ready``: a regular expression to wait for (at most ``ready_s``) before the first pause."""
    proc = _start(port, cwd, modules, master, unbuffered=True)
    lines: list[tuple[float, str]] = []

    def read():
        for line in proc.stdout:
            lines.append((time.monotonic(), line.rstrip("\n")))
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    def printed(pattern: str, within_s: float) -> bool:
        end = time.monotonic() + within_s
        while not any(re.search(pattern, text) for _, text in list(lines)):
            if time.monotonic() > end:
                return False
            time.sleep(0.05)
        return True
    try:
        if ready:
            printed(ready, ready_s)
        for pause, line in commands:
            if isinstance(pause, str):
                if not printed(pause, wait_s):
                    raise AssertionError(f"MAVProxy printed no line matching {pause!r} within {wait_s} s:\n"
                                         + "\n".join(text for _, text in lines))
            else:
                time.sleep(pause)
            proc.stdin.write(line + "\n")
            proc.stdin.flush()
    finally:
        _stop(proc, 5.0, drain=False)   # the reader thread drains it
        reader.join(timeout=5)
    return lines
