"""GIVEN each optimizer behind gcs.optimizers' ask/tell interface THEN it asks what its
library asks for the same tells (run here directly on cma / Optuna / gcs.pso), stays in
its bounds, depends on its seed only (not on numpy's global generator), and a flag it
cannot honour is refused in one line."""
from __future__ import annotations

import numpy as np
import pytest

from gcs import optimizers
from gcs.pso import PSO, PSOConfig
from quadlib.config import ConfigError

LO = np.array([0.5, -1.0, 1.0])    # search coordinates; the last one a log10 range (10 .. 1000)
HI = np.array([25.0, 1.0, 3.0])
NAMES = ("POS_KP", "X_LIN", "POS_FILT_W")
LOG = (False, False, True)
TARGET = np.array([20.0, 0.3, 2.1])


def sphere(X) -> list:
    """A smooth fitness with its minimum inside the box, scaled per axis like a gains space."""
    return [float(np.sum(((x - TARGET) / (HI - LO)) ** 2)) for x in X]


def run(opt, iterations: int) -> list:
    asked = []
    for _ in range(iterations):
        X = opt.ask()
        asked.append(X.copy())
        opt.tell(sphere(X))
    return asked


def test_pso_adapter_asks_the_swarm_of_gcs_pso():
    cfg = PSOConfig(particles=6, iterations=5, seed=3)
    asked = run(optimizers.make(cfg, LO, HI), 5)
    pso = PSO(LO, HI, cfg)
    s = pso.start()
    for X in asked:
        assert np.array_equal(X, s.x)
        pso.tell(s, sphere(s.x))


def test_cmaes_asks_what_cma_itself_asks():
    import cma

    asked = run(optimizers.make(optimizers.config("cmaes", 6, 8, 11), LO, HI), 8)
    rng = np.random.Generator(np.random.PCG64(11))
    es = cma.CMAEvolutionStrategy([0.5, 0.5, 0.5], 0.25,
                                  {"popsize": 6, "bounds": [0, 1], "seed": float("nan"), "verbose": -9,
                                   "verb_log": 0, "randn": lambda *shape: rng.standard_normal(shape)})
    for X in asked:
        u = np.asarray(es.ask())
        assert np.array_equal(X, np.clip(LO + u * (HI - LO), LO, HI))
        es.tell(list(u), sphere(X))
    assert min(sphere(asked[-1])) < 0.25 * min(sphere(asked[0]))   # and it does minimise


@pytest.mark.parametrize("name", ["optuna-tpe", "optuna-cmaes"])
def test_optuna_samplers_ask_what_optuna_itself_asks(name):
    import optuna

    asked = run(optimizers.make(optimizers.config(name, 5, 6, 4), LO, HI, NAMES, LOG), 6)
    if name == "optuna-tpe":
        sampler = optuna.samplers.TPESampler(seed=4)
    else:
        sampler = optuna.samplers.CmaEsSampler(seed=4, popsize=5, n_startup_trials=0)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    dists = {n: optuna.distributions.FloatDistribution(a, b)
             for n, a, b in zip(("POS_KP", "X_LIN", "log10(POS_FILT_W)"), LO, HI)}
    for X in asked:
        trials = [study.ask(dists) for _ in range(5)]
        direct = np.array([[t.params[k] for k in dists] for t in trials])
        assert np.array_equal(X, direct)
        for t, f in zip(trials, sphere(direct)):
            study.tell(t, f)


@pytest.mark.parametrize("name", optimizers.OPTIMIZERS)
def test_candidates_stay_in_bounds_and_repeat_for_a_seed_whatever_the_global_rng(name):
    first = run(optimizers.make(optimizers.config(name, 4, 12, 5), LO, HI, NAMES, LOG), 12)
    opt = optimizers.make(optimizers.config(name, 4, 12, 5), LO, HI, NAMES, LOG)
    again = []
    for k in range(12):
        np.random.seed(1000 + k)          # anything else in the process drawing from numpy's global generator
        np.random.rand(7)
        X = opt.ask()
        again.append(X)
        opt.tell(sphere(X))
    for a, b in zip(first, again):
        assert a.shape == (4, 3) and np.all(a >= LO) and np.all(a <= HI)
        assert np.array_equal(a, b)
    other = run(optimizers.make(optimizers.config(name, 4, 12, 6), LO, HI, NAMES, LOG), 1)
    assert not np.array_equal(other[0], first[0])


@pytest.mark.parametrize("name, kwargs, words", [
    ("cmaes", dict(pso={"inertia": 0.5}), "--inertia: a PSO setting"),
    ("optuna-tpe", dict(pso={"social": 1.0}), "--social: a PSO setting"),
    ("pso", dict(sigma0=0.3), "--sigma0: only --optimizer cmaes"),
    ("optuna-cmaes", dict(sigma0=0.3), "--sigma0: only --optimizer cmaes"),
    ("pso", dict(storage="sqlite:///x.db"), "--storage: an Optuna storage"),
    ("cmaes", dict(storage="sqlite:///x.db"), "--storage: an Optuna storage"),
    ("optuna-tpe", dict(storage="postgres://h/db"), "expected sqlite:///FILE"),
    ("cmaes", dict(sigma0=0.0), "--sigma0: must be in (0, 1]"),
    ("cmaes", dict(sigma0=2.0), "--sigma0: must be in (0, 1]"),
    ("nelder-mead", {}, "expected one of pso, cmaes, optuna-tpe, optuna-cmaes"),
])
def test_a_flag_the_optimizer_cannot_honour_is_refused_in_one_line(name, kwargs, words):
    with pytest.raises(ConfigError, match=None) as exc:
        optimizers.config(name, 10, 50, 0, **kwargs)
    assert words in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("name", ["cmaes", "optuna-cmaes"])
def test_cma_es_needs_a_population_of_two(name):
    with pytest.raises(ConfigError, match="--particles 2 or more"):
        optimizers.config(name, 1, 50, 0)


def test_a_missing_library_names_the_extra_to_install(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "cma", None)     # import cma raises ImportError
    with pytest.raises(ConfigError, match=r"needs the cma package: pip install -e '.\[optimizers\]'"):
        optimizers.config("cmaes", 10, 50, 0)


def test_the_budget_flags_mean_the_same_for_every_optimizer():
    for name in optimizers.OPTIMIZERS:
        cfg = optimizers.config(name, 7, 3, 0)
        assert (cfg.particles, cfg.iterations) == (7, 3)
        opt = optimizers.make(cfg, LO, HI, NAMES, LOG)
        assert sum(len(X) for X in run(opt, 3)) == 21


def test_campaign_json_records_pso_as_before_and_others_by_name():
    assert optimizers.spec(PSOConfig(seed=2)) == {"pso": {"particles": 10, "iterations": 50, "inertia": 0.6,
                                                          "cognitive": 1.8, "social": 1.8,
                                                          "velocity_fraction": 0.2, "seed": 2}}
    assert optimizers.spec(optimizers.config("optuna-tpe", 10, 5, 1, storage="sqlite:///a.db")) == {
        "optimizer": {"name": "optuna-tpe", "particles": 10, "iterations": 5, "seed": 1}}
    assert optimizers.spec(optimizers.config("cmaes", 10, 5, 1)) == {
        "optimizer": {"name": "cmaes", "particles": 10, "iterations": 5, "seed": 1, "sigma0": 0.25}}


def test_the_study_record_adds_each_candidate_once_and_refuses_another_campaigns_study(tmp_path):
    import optuna

    url = f"sqlite:///{tmp_path / 's.db'}"
    cfg = optimizers.config("optuna-tpe", 3, 2, 0, storage=url)
    for _ in range(2):                     # the second time: a resumed campaign replaying the same candidates
        opt = optimizers.make(cfg, LO, HI, NAMES, LOG, ("camp", "abc"))
        for _ in range(2):
            X = opt.ask()
            f = sphere(X)
            for j in range(3):
                opt.scored(j, f[j], {"POS_KP": float(X[j, 0])})
            opt.tell(f)
    study = optuna.load_study(study_name="camp", storage=url)
    assert len(study.trials) == 6
    assert sorted((t.user_attrs["batch"], t.user_attrs["candidate"]) for t in study.trials) == \
        [(b, j) for b in range(2) for j in range(3)]
    assert study.best_value == min(t.value for t in study.trials)
    with pytest.raises(ConfigError, match="belongs to another campaign"):
        optimizers.make(cfg, LO, HI, NAMES, LOG, ("camp", "def"))


@pytest.mark.parametrize("name, seed, words", [
    ("pso", -1, "--seed -1: must be 0 or more"),
    ("cmaes", -3, "--seed -3: must be 0 or more"),
    ("optuna-tpe", 2**32, "--seed 4294967296: must be 0..4294967295 for Optuna"),
])
def test_a_seed_the_library_cannot_take_is_refused(name, seed, words):
    with pytest.raises(ConfigError) as exc:
        optimizers.config(name, 10, 5, seed)
    assert words in str(exc.value)


def test_optuna_cmaes_without_the_cmaes_package_is_refused_before_anything_flies(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "cmaes", None)
    with pytest.raises(ConfigError, match="needs the cmaes package"):
        optimizers.config("optuna-cmaes", 10, 5, 0)


@pytest.mark.parametrize("url", ["sqlite:///", "sqlite:///a.db?mode=ro", "sqlite://a.db"])
def test_a_storage_url_that_names_no_file_is_refused(url):
    with pytest.raises(ConfigError, match="expected sqlite:///FILE"):
        optimizers.config("optuna-tpe", 10, 5, 0, storage=url)


def test_a_storage_that_is_no_database_gets_one_line(tmp_path):
    (tmp_path / "adir").mkdir()
    (tmp_path / "text.db").write_text("not a database\n" * 100)
    for target in ("adir", "text.db", "missing/parent.db"):
        cfg = optimizers.config("optuna-tpe", 3, 2, 0, storage=f"sqlite:///{tmp_path / target}")
        with pytest.raises(ConfigError) as exc:
            optimizers.make(cfg, LO, HI, NAMES, LOG, ("camp", "abc"))
        assert str(exc.value).startswith(f"--storage sqlite:///{tmp_path / target}: ")
        assert "\n" not in str(exc.value), str(exc.value)


def test_a_study_no_campaign_made_is_not_adopted(tmp_path):
    import optuna

    url = f"sqlite:///{tmp_path / 's.db'}"
    other = optuna.create_study(storage=url, study_name="camp", direction="maximize")
    other.add_trial(optuna.trial.create_trial(params={}, distributions={}, value=3.0))
    cfg = optimizers.config("optuna-tpe", 3, 2, 0, storage=url)
    with pytest.raises(ConfigError, match="holds a study 'camp' that no campaign made"):
        optimizers.make(cfg, LO, HI, NAMES, LOG, ("camp", "abc"))
    assert len(optuna.load_study(study_name="camp", storage=url).trials) == 1


def test_candidates_landing_from_many_threads_are_recorded_once(tmp_path):
    import threading

    import optuna

    url = f"sqlite:///{tmp_path / 's.db'}"
    opt = optimizers.make(optimizers.config("optuna-tpe", 4, 1, 0, storage=url), LO, HI, NAMES, LOG, ("c", "d"))
    X = opt.ask()
    f = sphere(X)
    threads = [threading.Thread(target=opt.scored, args=(j % 4, f[j % 4], {})) for j in range(16)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(t.user_attrs["candidate"] for t in optuna.load_study(study_name="c", storage=url).trials) == \
        [0, 1, 2, 3]


def test_a_storage_write_that_fails_is_said_once_and_the_campaign_goes_on(tmp_path, capsys):
    url = f"sqlite:///{tmp_path / 's.db'}"
    opt = optimizers.make(optimizers.config("optuna-tpe", 3, 1, 0, storage=url), LO, HI, NAMES, LOG, ("c", "d"))
    X = opt.ask()

    def broken(*a, **k):
        raise OSError("disk full\nsecond line")

    opt.record.study.add_trial = broken
    for j, f in enumerate(sphere(X)):
        opt.scored(j, f, {})
    opt.tell(sphere(X))
    err = capsys.readouterr().err
    assert err.count("warning: --storage") == 1 and "disk full" in err and "second line" not in err
