"""GIVEN a real Dask scheduler and two worker processes on loopback WHEN a campaign runs on
them with --scheduler THEN it equals the local campaign bit for bit, survives a worker
killed mid-campaign, a worker running other quadtune code refuses the trial, and a bad
scheduler address gets one line after the README's 10 s and loses nothing. Dask is in the
test extra: without it these tests fail, they are not skipped."""
from __future__ import annotations

import filecmp
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import distributed
import pytest

from tests.gcs.campaigns import children, records, result, robust_args, trials, tune, wait_for_trials
from tests.gcs.campaigns import free_port as _free_port
from tests.pairs import OWN_CHILDREN_ENV
from tests.paths import FIGURE8, ROOT

CONNECT_PROMISE_S = 10.0      # README: "a scheduler that cannot be reached within 10 s gets ..."


class Cluster:
    """``dask scheduler`` and ``dask worker`` processes (no nanny: a killed worker stays dead)."""

    def __init__(self, cwd, workers: int = 2, own_pairs: bool = True):
        """Processes run in ``cwd``, so ``python -m`` imports a quadtune found there first; the
        workers' pairs are their children (``children`` finds them), or with ``own_pairs``
        False forked from this pytest worker's fork server."""
        self.address = f"tcp://127.0.0.1:{_free_port()}"
        port = self.address.rsplit(":", 1)[1]
        quiet = dict(cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                     env=OWN_CHILDREN_ENV if own_pairs else None)
        self.scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                                           "127.0.0.1", "--port", port, "--no-dashboard"], **quiet)
        self.workers = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                                          "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1",
                                          "--no-dashboard", "--name", f"w{k}"], **quiet) for k in range(workers)]
        with distributed.Client(self.address, timeout=60) as client:
            client.wait_for_workers(workers, timeout=60)

    def close(self) -> None:
        for p in [*self.workers, self.scheduler]:
            p.send_signal(signal.SIGTERM)
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("cluster"), own_pairs=False)
    yield c
    c.close()


@pytest.fixture
def fresh_cluster(tmp_path):
    """For a test that kills one of its workers."""
    c = Cluster(tmp_path)
    yield c
    c.close()


def test_a_robust_campaign_on_the_cluster_equals_the_local_one(mission, robust, heavy, cluster, tmp_path):
    """Each scenario's vehicle file travels to the workers as text; the same bits come back."""
    tune(mission, tmp_path / "dask", *robust_args(heavy), "--scheduler", cluster.address)
    assert result(tmp_path / "dask") == result(robust)
    assert {k: r["fitness"] for k, r in records(tmp_path / "dask").items()} == \
        {k: r["fitness"] for k, r in records(robust).items()}


def test_cluster_campaign_equals_the_local_one_bit_for_bit(mission, reference, cluster, tmp_path):
    stdout, _ = tune(mission, tmp_path / "dask", "--scheduler", cluster.address)
    assert "on the Dask cluster" in stdout and "(2 worker threads)" in stdout
    assert result(tmp_path / "dask") == result(reference)
    assert trials(tmp_path / "dask") == trials(reference)
    assert filecmp.cmp(tmp_path / "dask" / "best.yaml", reference / "best.yaml", shallow=False)


def test_a_worker_killed_mid_campaign_has_its_trial_reflown_and_the_result_holds(mission, reference, fresh_cluster,
                                                                                 tmp_path):
    out = tmp_path / "killed"
    proc = tune(mission, out, "--scheduler", fresh_cluster.address, wait=False)
    wait_for_trials(out, 3)
    victim = fresh_cluster.workers[0]
    assert children(victim.pid, "fc"), "the Dask worker flies on a pair of its own"
    victim.send_signal(signal.SIGKILL)
    victim.wait()
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert result(out) == result(reference) and trials(out) == trials(reference)


def test_a_lost_client_resumes_on_the_cluster_without_reflying_finished_trials(mission, reference, cluster,
                                                                               tmp_path):
    out = tmp_path / "lost"
    proc = tune(mission, out, "--scheduler", cluster.address, wait=False)
    log = wait_for_trials(out, 4)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done_before = len(log.read_text().splitlines())
    assert 4 <= done_before < 9
    stdout, _ = tune(mission, out, "--scheduler", cluster.address, "--resume")
    assert result(out) == result(reference) and trials(out) == trials(reference)
    assert f"({9 - done_before} missions flown now)" in stdout


def test_identical_trials_are_each_flown_and_a_trial_that_keeps_failing_stops_with_a_clear_error(cluster):
    from gcs import cluster as dask_cluster
    from gcs import missionfile

    pool = dask_cluster.DaskPool(cluster.address, "pid", missionfile.load(FIGURE8))
    try:
        twins = []
        pool.fly([((0, 0), {}), ((0, 1), {})], 60.0, lambda k, s: twins.append(s))
        assert len(twins) == 2 and twins[0]["iae"] == twins[1]["iae"]
        assert twins[0]["wall_time_s"] != twins[1]["wall_time_s"], "the engine handed back one cached result"
        landed = []
        with pytest.raises(dask_cluster.CampaignError, match=r"trial \(0, 1\) failed on the cluster after retries"):
            pool.fly([((0, 0), {}), ((0, 1), {"NO_SUCH_PARAM": 1.0})], 60.0, lambda k, s: landed.append(k))
        assert landed == [(0, 0)], "the good trial still lands"
    finally:
        pool.close()


def other_checkout(path: Path) -> Path:
    """A copy of this checkout's packages with one comment more: other code, same behaviour."""
    for pkg in ("quadlib", "sitl", "fc", "gcs", "harness"):
        shutil.copytree(ROOT / pkg, path / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    with (path / "gcs" / "cluster.py").open("a") as f:
        f.write("# another build of quadtune\n")
    return path


def test_a_worker_running_other_code_refuses_the_trial_and_nothing_flies(tmp_path):
    from gcs import cluster as dask_cluster
    from gcs import missionfile

    c = Cluster(other_checkout(tmp_path / "other"), workers=1)
    try:
        pool = dask_cluster.DaskPool(c.address, "pid", missionfile.load(FIGURE8))
        landed = []
        try:
            with pytest.raises(dask_cluster.CampaignError,
                               match=r"trial \(0, 0\) failed on the cluster after retries; last: CampaignError: "
                                     r"this Dask worker runs different quadtune code from the client"):
                pool.fly([((0, 0), {})], 60.0, lambda k, s: landed.append(k))
        finally:
            pool.close()
        assert landed == []
        assert children(c.workers[0].pid, "fc") == [] and children(c.workers[0].pid, "sitl") == []
    finally:
        c.close()


def test_bad_scheduler_address_gets_one_line_and_nothing_is_lost(mission, reference, tmp_path):
    out = tmp_path / "kept"
    shutil.copytree(reference, out)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    # what the same command spends before it tries to connect: the interpreter and its imports
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-c", "import gcs.__main__, gcs.campaign, gcs.cluster, distributed"], check=True)
    start_up = time.monotonic() - t0
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "gcs", "tune", "--controller", "pid", "--particles", "3",
                        "--iterations", "3", "--seed", "7", "--mission", str(mission), "--out", str(out),
                        "--resume", "--scheduler", f"tcp://127.0.0.1:{_free_port()}"],
                       capture_output=True, text=True, timeout=120)
    waited = time.monotonic() - t0 - start_up
    assert r.returncode == 1
    assert r.stderr.startswith("gcs: cannot reach the Dask scheduler at tcp://127.0.0.1:") and r.stderr.count("\n") == 1
    # it gives up within the 10 s (and 2 s for the start-up measured beside it to vary)
    assert waited <= CONNECT_PROMISE_S + 2.0, f"gave up after {waited:.1f} s of trying"
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_the_local_path_never_imports_dask():
    code = ("import sys, gcs.__main__, gcs.campaign; "
            "sys.exit(int(any(m.split('.')[0] in ('dask', 'distributed') for m in sys.modules)))")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
