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
