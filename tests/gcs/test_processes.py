"""GIVEN pairs started by gcs.processes WHEN they are pinned (the default) or not THEN both
processes of a pinned pair run on one CPU, consecutive instances get different CPUs, and
pinned and unpinned pairs fly the same bits; a CPU that does not exist is refused."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from gcs import fly as flying
from gcs.link import Link
from gcs.missionfile import load
from gcs.processes import Pair, claim_instance, cpu_for
from tests.pairs import FIRST_TEST_INSTANCE


def fly_pair(path, tmp_path, cpu):
    mission = load(path)
    instance, claim = claim_instance(FIRST_TEST_INSTANCE)
    try:
        with Pair(instance, "smc", mission.start_ned, 0.0, tmp_path / "logs", cpu=cpu) as pair:
            pinned = [os.sched_getaffinity(p.pid) for p in pair.procs]
            link = Link(pair.url, timeout_s=20)
            try:
                _, data = flying.fly(link, mission, "smc")
            finally:
                link.close()
        return instance, pinned, data
    finally:
        os.close(claim)


def test_a_pinned_pair_shares_one_cpu_and_flies_the_unpinned_pairs_bits(mission, tmp_path):
    instance, pinned, data = fly_pair(mission, tmp_path, -1)
    assert pinned == [{cpu_for(instance)}] * 2
    _, free, data2 = fly_pair(mission, tmp_path, None)
    assert free == [os.sched_getaffinity(0)] * 2
    assert np.array_equal(data, data2)


def test_consecutive_instances_take_the_cpus_in_turn(monkeypatch):
    cpus = sorted(os.sched_getaffinity(0))
    assert [cpu_for(i) for i in range(2 * len(cpus))] == cpus * 2
    monkeypatch.setenv("QUADTUNE_PIN", "0")
    assert cpu_for(0) is None


@pytest.mark.parametrize("module", ["sitl", "fc"])
def test_a_cpu_this_machine_lacks_is_refused_in_one_line(module, instance):
    r = subprocess.run([sys.executable, "-m", module, "--instance", str(instance), "--cpu", "4096"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and "--cpu 4096 is not one of this machine's CPUs" in r.stderr
    assert r.stderr.count("\n") == 1


def child(*lines: str, n: int = 0) -> subprocess.Popen:
    """A child that writes ``lines`` and then ``n`` numbered lines to stderr, then exits."""
    code = (f"import sys\nfor s in {list(lines)!r}: print(s, file=sys.stderr)\n"
            f"for i in range({n}): print('line', i, file=sys.stderr)")
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_a_childs_lines_are_echoed_with_its_prefix_unless_it_wrote_it():
    import io

    from gcs.processes import _Tail

    out = io.StringIO()
    proc = child("fc: instance 7, smc", "fc: armed", "Traceback (most recent call last):")
    tail = _Tail(proc, "fc: instance", echo=out, prefix="fc: ")
    assert proc.wait(timeout=30) == 0
    tail.drain(5.0)
    assert tail.ready.is_set()
    assert out.getvalue() == "fc: instance 7, smc\nfc: armed\nfc: Traceback (most recent call last):\n"


def test_an_echo_stream_that_blocks_never_blocks_the_child():
    """A terminal paused with Ctrl-S, a pipe nobody reads: the echo's write never returns.
    The child still writes all 5,000 lines and exits; the tail keeps the last ones; what did
    not fit the backlog is counted as dropped: 5,000 = dropped + the lines queued, the one
    held by the blocked write included (none was written)."""
    import threading

    from gcs.processes import ECHO_BACKLOG, _Tail

    release = threading.Event()

    class Stuck:
        def write(self, text):
            release.wait()

        def flush(self):
            pass

    proc = child(n=5000)
    tail = _Tail(proc, "never", echo=Stuck(), prefix="x: ")
    try:
        assert proc.wait(timeout=30) == 0
        assert tail.done.wait(10)
        assert tail.lines[-1] == "line 4999"
        assert tail._echo.qsize() >= ECHO_BACKLOG - 1 and tail.dropped >= 5000 - ECHO_BACKLOG - 1
        assert tail.dropped + tail._echo.unfinished_tasks == 5000
    finally:
        release.set()
