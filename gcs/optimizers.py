"""The campaign's optimizers behind one ask/tell interface: PSO (the paper's, the default),
CMA-ES on the `cma` package, and Optuna's TPE and CMA-ES samplers.

An optimizer is asked for a batch of ``particles`` candidates (an (n, d) array in the
search coordinates of gcs.campaign.Space, inside its bounds), then told their fitness in
the same order; ``iterations`` batches make a campaign. That is all the campaign sees, so
the trial log, resume, workers, Dask and retries are the same for every optimizer. A batch
is asked whole before any of it flies, so a seed gives the same candidates for any number
of workers; resume replays the asks and tells from the trial log, so each optimizer must
be a pure function of its seed and the fitness values told (each draws only from its own
seeded generator, never from numpy's global one).

Library settings, stated (everything not named is the library's default):

- ``cmaes`` (`cma`): searches u in [0, 1]^d, each parameter's search range mapped onto
  [0, 1], with the library's bounds handling (``bounds=[0, 1]``: cma's BoundTransform, so
  every asked point is feasible); x0 the middle of the box; sigma0 = ``--sigma0`` of the
  range (0.25: cma's advice of about a quarter of the domain); popsize λ = ``--particles``;
  N(0, 1) numbers from a PCG64 generator seeded with ``--seed`` (cma's ``randn`` option:
  cma's own ``seed`` would seed numpy's global generator, and treats 0 as "from the
  clock"). Its stopping rules are not obeyed: a campaign spends its whole budget.
- ``optuna-tpe``: TPESampler(seed, multivariate, constant_liar), Optuna 5's defaults
  written out (4.x had neither on): the first 10 candidates are random (n_startup_trials);
  a batch's later candidates see its earlier ones as running.
- ``optuna-cmaes``: CmaEsSampler(seed, popsize = ``--particles``, n_startup_trials = 0),
  so each batch after the first is one CMA generation; x0 the middle and sigma0 a sixth of
  the range (its defaults). Its first batch is random (its RandomSampler, seeded): Optuna's
  relative samplers learn the search space from finished trials, and none has finished
  while the first batch is asked. (TPE's 10 random start-up candidates make that so for it
  anyway.) It does not warn about that independent sampling (warn_independent_sampling off).

Both Optuna samplers search the same coordinates as PSO (a log-scaled parameter is a
FloatDistribution of its log10, named ``log10(NAME)``) and run on an in-memory study, the
one the asks and tells replay into on resume. With ``storage`` (``sqlite:///FILE``) every
finished candidate is also recorded in that Optuna storage as it lands (a COMPLETE trial
with the candidate's coordinates, its fitness and, as user attributes, its batch, index
and the float32 values flown), so ``optuna-dashboard sqlite:///FILE`` shows the campaign
live and ``optuna.load_study`` reads it afterwards; a resumed campaign adds only what the
storage does not hold yet.
"""
from __future__ import annotations

import hashlib
import json
import sys
import threading
from dataclasses import asdict, dataclass, field
from importlib import metadata

import numpy as np

from gcs.pso import PSO, PSOConfig
from quadlib.config import ConfigError

OPTIMIZERS = ("pso", "cmaes", "optuna-tpe", "optuna-cmaes")
# the modules each needs (import name, distribution); the first names the library recorded in result.json
EXTRA = {"cmaes": (("cma", "cma"),), "optuna-tpe": (("optuna", "optuna"),),
         "optuna-cmaes": (("optuna", "optuna"), ("cmaes", "cmaes"))}
OPTUNA_SEED_MAX = 2**32 - 1   # Optuna's samplers take numpy's legacy seeds


@dataclass(frozen=True)
class CmaesConfig:
    particles: int = 10          # λ, candidates per batch (one generation)
    iterations: int = 50         # generations
    seed: int = 0
    sigma0: float = 0.25         # initial step, as a fraction of each parameter's search range

    def __post_init__(self):
        if self.particles < 2:
            raise ConfigError("--optimizer cmaes: needs --particles 2 or more (CMA-ES's population)")
        if not 0.0 < self.sigma0 <= 1.0:
            raise ConfigError("--sigma0: must be in (0, 1], a fraction of each parameter's search range")


@dataclass(frozen=True)
class OptunaConfig:
    sampler: str = "tpe"         # "tpe" or "cmaes"
    particles: int = 10          # candidates asked per batch
    iterations: int = 50         # batches
    seed: int = 0
    storage: str | None = field(default=None, compare=False)   # where the study is recorded; not its identity

    def __post_init__(self):
        if self.sampler not in ("tpe", "cmaes"):
            raise ConfigError(f"optuna sampler {self.sampler!r}: expected tpe or cmaes")
        if self.sampler == "cmaes" and self.particles < 2:
            raise ConfigError("--optimizer optuna-cmaes: needs --particles 2 or more (CMA-ES's population)")


def name_of(cfg) -> str:
    if isinstance(cfg, PSOConfig):
        return "pso"
    return "cmaes" if isinstance(cfg, CmaesConfig) else f"optuna-{cfg.sampler}"


def spec(cfg) -> dict:
    """What campaign.json records of the optimizer: PSO's as it always was (old campaigns resume)."""
    if isinstance(cfg, PSOConfig):
        return {"pso": asdict(cfg)}
    d = asdict(cfg)
    d.pop("storage", None)
    d.pop("sampler", None)
    return {"optimizer": {"name": name_of(cfg), **d}}


def library(cfg) -> str:
    """The library and version a campaign's candidates come from (result.json)."""
    if isinstance(cfg, PSOConfig):
        return "gcs.pso (eq 43-44)"
    dist = EXTRA[name_of(cfg)][0][1]
    return f"{dist} {metadata.version(dist)}"


def config(name: str, particles: int, iterations: int, seed: int, *, pso: dict | None = None,
           sigma0: float | None = None, storage: str | None = None):
    """The config of ``--optimizer name``; flags it cannot honour are refused in one line
    (``pso``: PSO's own settings given on the command line, ``sigma0`` and ``storage`` as given)."""
    if name not in OPTIMIZERS:
        raise ConfigError(f"--optimizer {name!r}: expected one of {', '.join(OPTIMIZERS)}")
    pso = {k: v for k, v in (pso or {}).items() if v is not None}
    if name != "pso" and pso:
        flag = "--" + next(iter(pso)).replace("_", "-")
        raise ConfigError(f"{flag}: a PSO setting (eq 43); --optimizer {name} has none")
    if sigma0 is not None and name != "cmaes":
        raise ConfigError(f"--sigma0: only --optimizer cmaes takes it (not {name})")
    if storage is not None and not name.startswith("optuna-"):
        raise ConfigError(f"--storage: an Optuna storage, for --optimizer optuna-tpe or optuna-cmaes (not {name})")
    if storage is not None and (not storage.startswith("sqlite:///") or len(storage) == len("sqlite:///")
                                or "?" in storage):
        raise ConfigError(f"--storage {storage!r}: expected sqlite:///FILE")
    if seed < 0 or (name.startswith("optuna-") and seed > OPTUNA_SEED_MAX):
        top = f"..{OPTUNA_SEED_MAX} for Optuna" if name.startswith("optuna-") else " or more"
        raise ConfigError(f"--seed {seed}: must be 0{top}")
    for module, dist in EXTRA.get(name, ()):
        try:
            __import__(module)
        except ImportError:
            raise ConfigError(f"--optimizer {name}: needs the {dist} package: pip install -e '.[optimizers]'") from None
    if name == "pso":
        try:
            return PSOConfig(particles=particles, iterations=iterations, seed=seed, **pso)
        except ValueError as exc:
            raise ConfigError(f"--optimizer pso: {exc}") from None
    if name == "cmaes":
        return CmaesConfig(particles, iterations, seed, 0.25 if sigma0 is None else sigma0)
    return OptunaConfig(name.removeprefix("optuna-"), particles, iterations, seed, storage)


class PSOOptimizer:
    """gcs.pso's swarm: ask = the particles' positions, tell = Algorithm 1's update."""

    def __init__(self, cfg: PSOConfig, lower, upper):
        self.pso = PSO(lower, upper, cfg)
        self.swarm = self.pso.start()

    def ask(self) -> np.ndarray:
        return self.swarm.x.copy()

    def tell(self, fitness) -> None:
        self.pso.tell(self.swarm, fitness)


class CmaesOptimizer:
    def __init__(self, cfg: CmaesConfig, lower, upper):
        import cma

        self.lo, self.hi = np.asarray(lower, float), np.asarray(upper, float)
        rng = np.random.Generator(np.random.PCG64(cfg.seed))
        self.es = cma.CMAEvolutionStrategy(self.lo.size * [0.5], cfg.sigma0, cma_options(cfg, rng))
        self._u = None

    def ask(self) -> np.ndarray:
        self._u = self.es.ask()
        return np.clip(self.lo + np.asarray(self._u) * (self.hi - self.lo), self.lo, self.hi)

    def tell(self, fitness) -> None:
        self.es.tell(self._u, [float(f) for f in fitness])


def cma_options(cfg: CmaesConfig, rng: np.random.Generator) -> dict:
    """cma's options for a campaign (also what a direct run of cma needs to repeat one)."""
    return {"popsize": cfg.particles, "bounds": [0.0, 1.0], "seed": float("nan"),
            "randn": lambda *shape: rng.standard_normal(shape),
            "verbose": -9, "verb_log": 0, "verb_disp": 0, "maxiter": float("inf"), "maxfevals": float("inf"),
            "tolfun": 0.0, "tolfunhist": 0.0, "tolx": 0.0, "tolstagnation": float("inf"),
            "tolflatfitness": float("inf")}


def optuna_distributions(names, log, lower, upper) -> dict:
    import optuna

    return {(f"log10({n})" if g else n): optuna.distributions.FloatDistribution(float(a), float(b))
            for n, g, a, b in zip(names, log, lower, upper)}


def optuna_sampler(cfg: OptunaConfig):
    import optuna

    if cfg.sampler == "tpe":   # Optuna 5's defaults, stated: 4.x had neither
        return optuna.samplers.TPESampler(seed=cfg.seed, multivariate=True, constant_liar=True)
    return optuna.samplers.CmaEsSampler(seed=cfg.seed, popsize=cfg.particles, n_startup_trials=0,
                                        warn_independent_sampling=False)


class OptunaOptimizer:
    def __init__(self, cfg: OptunaConfig, lower, upper, names, log, campaign_id: tuple = ("", "")):
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.cfg = cfg
        self.dists = optuna_distributions(names, log, lower, upper)
        self.keys = list(self.dists)
        self.study = optuna.create_study(direction="minimize", sampler=optuna_sampler(cfg))
        self.trials: list = []
        self.batch = -1
        self.record = StudyRecord(cfg.storage, campaign_id, self.dists) if cfg.storage else None

    def ask(self) -> np.ndarray:
        self.batch += 1
        self.trials = [self.study.ask(self.dists) for _ in range(self.cfg.particles)]
        return np.array([[t.params[k] for k in self.keys] for t in self.trials], float)

    def tell(self, fitness) -> None:
        for t, f in zip(self.trials, fitness):
            self.study.tell(t, float(f))

    def scored(self, j: int, fitness: float, flown: dict) -> None:
        if self.record:
            self.record.add(self.batch, j, self.trials[j].params, fitness, flown)


def _first_line(exc: Exception) -> str:
    """The first line of a storage error (SQLAlchemy's carry the SQL and a link after it)."""
    text = str(getattr(exc, "orig", None) or exc)
    return text.splitlines()[0] if text else type(exc).__name__


class StudyRecord:
    """The campaign as an Optuna study in ``storage``, one COMPLETE trial per finished
    candidate. ``campaign_id``: (study name, digest of the campaign's settings); a study of
    that name from another campaign, or not made by a campaign and not empty, is refused.
    Candidates land from the pool's threads, so adding is locked; the storage is a side
    channel, so a write that fails (a locked or full disk) is said once and the campaign
    goes on (its trial log is the record)."""

    def __init__(self, storage: str, campaign_id: tuple, dists: dict):
        import optuna

        self.optuna, self.dists, self.storage = optuna, dists, storage
        name, digest = campaign_id
        try:
            self.study = optuna.create_study(storage=storage, study_name=name, direction="minimize",
                                             load_if_exists=True)
            held = self.study.user_attrs.get("campaign")
            if held is None and (self.study.get_trials() or self.study.direction.name != "MINIMIZE"):
                raise ConfigError(f"--storage {storage}: it holds a study {name!r} that no campaign made: "
                                  "use another file, or another --out folder name")
            if held is None:
                self.study.set_user_attr("campaign", digest)
            elif held != digest:
                raise ConfigError(f"--storage {storage}: its study {name!r} belongs to another campaign: "
                                  "use another file, or another --out folder name")
            self.done = {(t.user_attrs.get("batch"), t.user_attrs.get("candidate")) for t in self.study.get_trials()}
        except ConfigError:
            raise
        except Exception as exc:   # the storage's own error (not a database, a directory): its first line
            first = _first_line(exc)
            raise ConfigError(f"--storage {storage}: {first}") from None
        self.lock = threading.Lock()
        self.failed = False

    def add(self, batch: int, j: int, params: dict, fitness: float, flown: dict) -> None:
        with self.lock:
            if (batch, j) in self.done or self.failed:
                return
            try:
                self.study.add_trial(self.optuna.trial.create_trial(
                    params=params, distributions=self.dists, value=float(fitness),
                    user_attrs={"batch": batch, "candidate": j, **{f"flown {k}": float(v) for k, v in flown.items()}}))
            except Exception as exc:
                self.failed = True
                first = _first_line(exc)
                print(f"gcs: warning: --storage {self.storage}: cannot record trials any more ({first}); the "
                      "campaign goes on, its trial log holds every one", file=sys.stderr, flush=True)
                return
            self.done.add((batch, j))


def make(cfg, lower, upper, names=(), log=(), campaign_id: tuple = ("", "")):
    """The optimizer of ``cfg`` over the box [lower, upper] (search coordinates)."""
    if isinstance(cfg, PSOConfig):
        return PSOOptimizer(cfg, lower, upper)
    if isinstance(cfg, CmaesConfig):
        return CmaesOptimizer(cfg, lower, upper)
    return OptunaOptimizer(cfg, lower, upper, names, log or (False,) * len(names), campaign_id)


def campaign_id(name: str, spec_json: dict) -> tuple:
    """(study name: the campaign's folder name, a digest of its settings): ties an Optuna study to one campaign."""
    return name, hashlib.sha256(json.dumps(spec_json, sort_keys=True).encode()).hexdigest()[:16]
