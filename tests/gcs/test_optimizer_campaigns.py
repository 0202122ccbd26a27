"""GIVEN small real campaigns (real sitl + fc pairs over MAVLink) with each optimizer other
than PSO (tests/gcs/test_campaign.py has PSO's) THEN a seed gives one campaign: on one
worker or two, killed and resumed; AND an Optuna campaign with --storage is watched live by
a real optuna-dashboard process over HTTP."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import urllib.request

import pytest

from tests.gcs.campaigns import alive, children, result, trials, tune, wait_for_trials
from tests.gcs.campaigns import free_port as _free_port

BUDGET = ("--particles", "3", "--iterations", "4")   # 12 missions: TPE's 10 random start-up ones and 2 of its own
NAMES = ("cmaes", "optuna-tpe", "optuna-cmaes")


def _get(url: str):
    with urllib.request.urlopen(url, timeout=5) as r:
        return json.loads(r.read())


class Dashboard:
    """``optuna-dashboard sqlite:///FILE`` on a loopback port, answering its HTTP API."""

    def __init__(self, db):
        for _ in range(3):   # another process may take the port between the probe and the bind
            self.url = f"http://127.0.0.1:{_free_port()}"
            self.proc = subprocess.Popen([sys.executable, "-m", "optuna_dashboard._cli", f"sqlite:///{db}",
                                          "--host", "127.0.0.1", "--port", self.url.rsplit(":", 1)[1], "--quiet"],
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            end = time.monotonic() + 60
            while time.monotonic() < end and self.proc.poll() is None:
                try:
                    _get(self.url + "/api/studies")
                    return
                except OSError:
                    time.sleep(0.2)
            self.close()
        raise RuntimeError("optuna-dashboard did not answer")

    def trials(self) -> list:
        studies = _get(self.url + "/api/studies")["study_summaries"]
        if not studies:
            return []
        return _get(self.url + f"/api/studies/{studies[0]['study_id']}")["trials"]

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture(scope="module")
def watched(mission, tmp_path_factory):
    """The one-worker optuna-tpe campaign, recorded in sqlite and polled by the dashboard as it flies:
    (its folder, the trial counts the dashboard showed while it ran, the dashboard's trials at the end).
    Once its first trial is in the storage the campaign is held (SIGSTOP) until the dashboard has
    shown it, at most 30 s, and its trials at the end are read until the dashboard shows all
    twelve, at most 15 s: the dashboard re-reads a study's trials at most every 2 s (its own
    cache), and on a fast machine the twelve missions are flown in about that (session 14: it
    showed 0 throughout; once, 9 of 12 just after the end). Held once the trial log had one, as
    until session 15, it could be held between the log and the storage: the dashboard showed 0
    for the 30 s, then all twelve (the missions three times faster)."""
    import optuna

    tmp = tmp_path_factory.mktemp("watched")
    db = tmp / "study.db"
    optuna.storages.RDBStorage(f"sqlite:///{db}")   # the empty storage, as the campaign's start makes it
    dash = Dashboard(db)                           # (optuna-dashboard 0.21 fails on a file that is not one yet)
    try:
        proc = tune(mission, tmp / "tpe", "--optimizer", "optuna-tpe", *BUDGET, "--workers", "1",
                    "--storage", f"sqlite:///{db}", wait=False)
        seen = []
        stored, end = optuna.storages.RDBStorage(f"sqlite:///{db}"), time.monotonic() + 120
        while time.monotonic() < end and not any(st.n_trials for st in optuna.get_all_study_summaries(
                stored, include_best_trial=False)):
            time.sleep(0.02)
        proc.send_signal(signal.SIGSTOP)
        try:
            end = time.monotonic() + 30
            while time.monotonic() < end and not 0 < (seen or [0])[-1] < 12:
                seen.append(len(dash.trials()))
                time.sleep(0.2)
        finally:
            proc.send_signal(signal.SIGCONT)
        while proc.poll() is None:
            seen.append(len(dash.trials()))
            time.sleep(0.2)
        _, stderr = proc.communicate()
        assert proc.returncode == 0, stderr
        end = time.monotonic() + 15       # the dashboard's cache of the trials (2 s) catches up
        final = dash.trials()
        while time.monotonic() < end and not (len(final) == 12 and all(t["state"] == "Complete" for t in final)):
            time.sleep(0.5)
            final = dash.trials()
    finally:
        dash.close()
    return tmp / "tpe", seen, final


@pytest.fixture(scope="module")
def references(mission, watched, tmp_path_factory):
    """{optimizer: its one-worker campaign} (optuna-tpe's is the watched one, with --storage)."""
    refs = {"optuna-tpe": watched[0]}
    for name in NAMES:
        if name not in refs:
            refs[name] = tmp_path_factory.mktemp("ref") / name
            tune(mission, refs[name], "--optimizer", name, *BUDGET, "--workers", "1")
    return refs


@pytest.mark.parametrize("name", NAMES)
def test_killed_two_worker_campaign_resumes_to_the_one_worker_result(name, mission, references, tmp_path):
    out = tmp_path / name
    # optuna-tpe with a storage too: the study of a killed campaign ends with each candidate once
    store = ("--storage", f"sqlite:///{tmp_path / 'study.db'}") if name == "optuna-tpe" else ()
    proc = tune(mission, out, "--optimizer", name, *BUDGET, "--workers", "2", *store, wait=False, own_pairs=True)
    log = wait_for_trials(out, 4)
    kids = children(proc.pid, "fc") + children(proc.pid, "sitl")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    end = time.monotonic() + 10
    while time.monotonic() < end and [k for k in kids if alive(k)]:
        time.sleep(0.1)
    lines = log.read_text().splitlines(keepends=True)
    assert len(lines) >= 4
    log.write_text("".join(lines[:4]) + lines[3][: len(lines[3]) // 2])   # a fifth cut off mid-write
    stdout, _ = tune(mission, out, "--optimizer", name, *BUDGET, "--workers", "2", *store, "--resume")
    assert "(8 missions flown now)" in stdout
    if store:
        import optuna

        study = optuna.load_study(study_name=out.name, storage=store[1])
        assert sorted((t.user_attrs["batch"], t.user_attrs["candidate"]) for t in study.trials) == \
            sorted(trials(out))
    assert trials(out) == trials(references[name])
    assert result(out) == result(references[name])
    r = result(out)
    assert r["optimizer"]["name"] == name and len(r["convergence"]) == 4
    assert r["best_fitness"] == min(f for _, f in trials(out).values())


def test_optunas_samplers_share_a_random_first_batch_then_part(references):
    """Both Optuna samplers ask their first batch of their RandomSampler(seed) (no trial has
    finished to learn the search space from); from the second on each asks its own."""
    t = {name: trials(out) for name, out in references.items()}
    assert [t["optuna-tpe"][(0, j)][0] for j in range(3)] == [t["optuna-cmaes"][(0, j)][0] for j in range(3)]
    assert t["optuna-tpe"][(3, 2)][0] != t["optuna-cmaes"][(3, 2)][0]
    assert t["cmaes"][(0, 0)][0] != t["optuna-tpe"][(0, 0)][0]


def test_the_dashboard_shows_the_campaign_while_it_flies_and_every_candidate_at_the_end(watched):
    out, seen, final = watched
    assert any(0 < n < 12 for n in seen), seen                      # live: part of the campaign, mid-flight
    assert len(final) == 12 and all(t["state"] == "Complete" for t in final)
    by_key = {(it, j): f for (it, j), (_, f) in trials(out).items()}
    shown = {}
    for t in final:
        attrs = {a["key"]: a["value"] for a in t["user_attrs"]}
        shown[(int(attrs["batch"]), int(attrs["candidate"]))] = t["values"][0]
    assert shown == by_key


def test_a_resumed_campaign_adds_nothing_twice_to_its_study(mission, watched):
    import optuna

    out, _, _ = watched
    db = out.parent / "study.db"
    stdout, _ = tune(mission, out, "--optimizer", "optuna-tpe", *BUDGET, "--workers", "1",
                     "--storage", f"sqlite:///{db}", "--resume")
    assert "(0 missions flown now)" in stdout
    study = optuna.load_study(study_name=out.name, storage=f"sqlite:///{db}")
    assert len(study.trials) == 12
