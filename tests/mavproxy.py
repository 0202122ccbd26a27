"""MAVProxy 1.8 (PyPI ``MAVProxy``) driven through its prompt, as a user types: a real
third-party ground station for the tests. ``session`` starts ``mavproxy.py`` on a UDP
port, types each command after its pause, stops it and returns everything it printed."""
from __future__ import annotations

import subprocess
import time

MODULES = "signing,cmdlong,arm,mode"   # MAVProxy loads many modules by default; these keep it quick


def session(port: int, commands: list[tuple[float, str]], cwd, modules: str = MODULES, seconds: float = 40.0,
            master: str | None = None) -> str:
    """MAVProxy's output after typing ``commands`` ((pause s, line) each) at its prompt.
    It listens on ``udpin:127.0.0.1:PORT`` (or ``master``), writes its logs in ``cwd``."""
    proc = subprocess.Popen(["mavproxy.py", f"--master={master or f'udpin:127.0.0.1:{port}'}", "--nowait",
                             f"--default-modules={modules}"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=cwd)
    try:
        for pause, line in commands:
            time.sleep(pause)
            proc.stdin.write(line + "\n")
            proc.stdin.flush()
    finally:
        proc.terminate()     # MAVProxy does not stop at the end of its input
        try:
            return proc.communicate(timeout=seconds)[0]
        except subprocess.TimeoutExpired:
            proc.kill()
            return proc.communicate()[0]


def timed_lines(port: int, until: str, cwd, modules: str = MODULES, timeout_s: float = 30.0,
                master: str | None = None) -> list[tuple[float, str]]:
    """[(wall seconds since ``mavproxy.py`` was started, line)] of what it prints, until a line
    containing ``until`` (included) or ``timeout_s``; then it is stopped."""
    import selectors

    t0 = time.monotonic()
    proc = subprocess.Popen(["mavproxy.py", f"--master={master or f'udpin:127.0.0.1:{port}'}", "--nowait",
                             f"--default-modules={modules}"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=cwd)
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
        proc.terminate()
        try:
            proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
    return lines
