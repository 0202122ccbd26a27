"""Tuning campaigns (PSO, or another optimizer of gcs.optimizers) flown as real missions
over MAVLink, in parallel, resumable.

Each trial is one full mission on a persistent simulator + flight-controller pair: the
candidate's gains by PARAM_SET (echo checked), vehicle reset, arm, start, touchdown, the
indices read from the FC's log. Every finished trial is appended to ``trials.jsonl`` and
fsynced before it counts; ``--resume`` replays the optimizer from its seed and takes finished
trials from the log instead of flying them, so it ends exactly where an uninterrupted run
would. Gains are flown as the float32 values MAVLink carries, and those are what
``best.yaml`` records.
"""
from __future__ import annotations

import fnmatch
import hashlib
import json
import math
import os
import queue
import shutil
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from gcs import fly as flying
from gcs.link import LinkError, link_after
from gcs.missionfile import Mission
from gcs.processes import FIRST_CAMPAIGN_INSTANCE, Pair, claim_instance, cpu_for
from gcs.objective import PENALTY, Objective
from gcs import optimizers
from gcs.pso import PSOConfig
from quadlib import flightlog
from quadlib.config import ConfigError, load_yaml_mapping, number
from quadlib.params import BY_NAME, CONTROLLERS, OUTER_LOOP, PARAMS, REAL32, controller_params, section_params
from quadlib.simlink import f32

BOUNDS_DIR = Path(__file__).resolve().parent / "bounds"
TRIAL_RETRIES = 3
CAMPAIGN_FS_TIME_MAX_S = 120.0


class CampaignError(RuntimeError):
    pass


@dataclass(frozen=True)
class Space:
    """The tuned parameters: gains-file keys, their MAVLink names, bounds, and each one's
    search scale ("lin", or "log": searched in log10, for ranges over decades)."""

    keys: tuple
    names: tuple
    lower: tuple
    upper: tuple
    scale: tuple = ()

    def _log(self):
        return [s == "log" for s in (self.scale or ("lin",) * len(self.keys))]

    def search_bounds(self) -> tuple:
        """(lower, upper) in the coordinates the optimizer moves in."""
        lo = [math.log10(a) if g else a for a, g in zip(self.lower, self._log())]
        hi = [math.log10(b) if g else b for b, g in zip(self.upper, self._log())]
        return lo, hi

    def params(self, x) -> dict:
        """{MAVLink name: float32 value} of a point in search coordinates."""
        return {n: f32(min(max(10.0 ** float(v), lo), hi) if g else float(v))
                for n, v, g, lo, hi in zip(self.names, x, self._log(), self.lower, self.upper)}

    def describe(self) -> dict:
        d = asdict(self)
        if not any(self._log()):
            d.pop("scale")   # a linear space is recorded as it always was, so old campaigns resume
        return d


def tunable(controller: str) -> dict:
    """{MAVLink name: ParamSpec} of what a campaign may tune for ``controller``: its own gains
    and the shared outer loop's real-valued ones, in the parameter table's order."""
    return {p.name: p for p in controller_params(controller) if p.type == REAL32}


def load_bounds(controller: str, path: str | Path | None = None, patterns=None) -> Space:
    """The search space from a bounds file: each entry ``KEY: [lower, upper]`` or
    ``[lower, upper, log]``, KEY a gains-file key (K1, kp) or a MAVLink name (SMC_K1, POS_KP).
    Without ``patterns`` the controller's own gains in the file are tuned (the paper's Table 1);
    with them, every parameter whose MAVLink name matches one of the globs ('SMC_*', POS_KP),
    each needing bounds in the file. The space keeps the file's order."""
    path = Path(path) if path else BOUNDS_DIR / f"{controller}.yaml"
    data = load_yaml_mapping(path)
    specs = tunable(controller)
    by_key = {p.key: p for p in specs.values()}
    others = {p.name: p for p in PARAMS}
    entries = []
    for key, value in data.items():
        spec = specs.get(key) or by_key.get(key)
        if spec is None:
            other = others.get(key) or next((p for p in PARAMS if p.key == key), None)
            why = (f"a gain of {other.section}, not of {controller}" if other is not None and other.section in CONTROLLERS
                   else f"{other.name} is an integer: fix it with --set, it cannot be tuned" if other is not None
                   and other.type != REAL32 else "not a flight-controller gain" if other is not None
                   else f"not a {controller} gain")
            raise ConfigError(f"{path}: {key}: {why} (tunable: {', '.join(specs)})")
        scale = "lin"
        if isinstance(value, list) and len(value) == 3:
            scale = value[2]
            if scale not in ("lin", "log"):
                raise ConfigError(f"{path}: {key}: the third entry is the search scale, lin or log, not {scale!r}")
            value = value[:2]
        if not isinstance(value, list) or len(value) != 2:
            raise ConfigError(f"{path}: {key}: expected [lower, upper] or [lower, upper, log], got {value!r}")
        a, b = (number(str(path), f"{key}[{i}]", v, signed=True) for i, v in enumerate(value))
        if not a < b:
            raise ConfigError(f"{path}: {key}: lower {a:g} must be below upper {b:g}")
        if scale == "log" and a <= 0:
            raise ConfigError(f"{path}: {key}: a log scale needs a lower bound above 0, got {a:g}")
        for v in (a, b):
            why = spec.check(v)
            if why:
                raise ConfigError(f"{path}: {key}: {why}")
        entries.append((spec, a, b, scale))
    if patterns:
        chosen = set()
        for pat in patterns:
            hit = [n for n in specs if fnmatch.fnmatchcase(n, pat)]
            if not hit:
                known = [p.name for p in PARAMS if fnmatch.fnmatchcase(p.name, pat)]
                raise ConfigError(f"--params: {pat!r} matches no tunable parameter of {controller}"
                                  + (f" ({', '.join(known)} cannot be tuned for it)" if known else "")
                                  + f"; tunable: {', '.join(specs)}")
            chosen.update(hit)
        have = {e[0].name for e in entries}
        missing = [n for n in specs if n in chosen and n not in have]
        if missing:
            raise ConfigError(f"{path}: no bounds for {', '.join(missing)}: add e.g. `{missing[0]}: [lower, upper]`")
        entries = [e for e in entries if e[0].name in chosen]
    else:
        entries = [e for e in entries if e[0].section == controller]
    if not entries:
        raise ConfigError(f"{path}: no parameters to tune")
    names = [e[0].name for e in entries]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ConfigError(f"{path}: {dup}: bounds given twice")
    scales = tuple(e[3] for e in entries)
    return Space(tuple(e[0].key for e in entries), tuple(names), tuple(e[1] for e in entries),
                 tuple(e[2] for e in entries), scales if "log" in scales else ())


def parse_fixed(controller: str, texts) -> dict:
    """``NAME=VALUE`` strings (--set POS_REF_MODE=1) into {MAVLink name: value}, each checked
    against its parameter's range; ConfigError naming a bad one."""
    out = {}
    for text in texts or ():
        name, sep, value = text.partition("=")
        name = name.strip()
        if not sep:
            raise ConfigError(f"--set: expected NAME=VALUE, got {text!r}")
        spec = BY_NAME.get(name)
        if spec is None:
            raise ConfigError(f"--set: {name}: unknown parameter")
        if spec.section in CONTROLLERS and spec.section != controller:
            raise ConfigError(f"--set: {name}: a gain of {spec.section}, not of {controller}")
        if name == "CTRL_TYPE":
            raise ConfigError("--set: CTRL_TYPE: the law is --controller")
        try:
            v = float(value)
        except ValueError:
            raise ConfigError(f"--set: {name}: {value!r} is not a number") from None
        why = spec.check(v)
        if why:
            raise ConfigError(f"--set: {why}")
        out[name] = f32(v) if spec.type == REAL32 else v
    return out


def fitness(summary: dict) -> float:
    """The paper's fitness: total IAE of a completed mission; a crash, divergence or early
    touchdown adds PENALTY (gcs.objective.Objective's default)."""
    return Objective().score(summary)


FIRST_INSTANCE = FIRST_CAMPAIGN_INSTANCE   # local campaign pairs claim their instances from here up


class Worker:
    """One persistent pair and its link; restarted when it dies or hangs. ``vehicle``: the
    vehicle file the simulator flies (a scenario; None: its default), ``cpu``: the CPU its pair
    runs on (-1: the one its instance gets)."""

    def __init__(self, index: int, controller: str, mission: Mission, log_dir: Path,
                 first_instance: int = FIRST_INSTANCE, log=None, vehicle: str | None = None, cpu: int | None = -1):
        self.index, self.controller, self.mission, self.log_dir = index, controller, mission, log_dir
        self.first_instance, self.log, self.vehicle, self.cpu = first_instance, log, vehicle, cpu
        self.pair = None
        self.link = None
        self.claim = None
        self.uploaded = False

    def start(self) -> None:
        instance, self.claim = claim_instance(self.first_instance + self.index)   # consecutive: one CPU each
        if self.log is not None:
            on = f" ({self.vehicle})" if self.vehicle else ""
            print(f"tune: worker {self.index} flies on instance {instance}{on}", file=self.log, flush=True)
        vehicle = ("--vehicle", str(self.vehicle)) if self.vehicle else ()
        self.pair = Pair(instance, self.controller, self.mission.start_ned, 0.0, self.log_dir / f"w{self.index}",
                         sim_args=("--exit-with-parent", *vehicle), fc_args=("--exit-with-parent",), cpu=self.cpu)
        self.link = link_after(self.pair.start, self.pair.url, timeout_s=20)
        self.link.set_param("FS_TIME_MAX", CAMPAIGN_FS_TIME_MAX_S)
        self.uploaded = False

    def stop(self) -> None:
        if self.link is not None:
            self.link.close()
            self.link = None
        if self.pair is not None:
            self.pair.stop()
            self.pair = None
        if self.claim is not None:
            os.close(self.claim)
            self.claim = None

    def fly(self, params: dict, timeout_s: float, keep_data: bool = False):
        """One trial: its summary (indices per axis, outcome, metrics, gains flown), or with
        ``keep_data`` (summary, log array, log metadata). The FC's log file is removed either way."""
        try:
            if self.pair is None or self.link is None or not self.pair.alive():
                self.stop()
                self.start()
            summary, data = flying.fly(self.link, self.mission, self.controller, params, timeout_s=timeout_s,
                                       upload=not self.uploaded)
        except BaseException:
            self.stop()   # a pair in an unknown state is not reused: the next trial starts a fresh one
            raise
        self.uploaded = True
        summary["metrics"] = flightlog.flight_metrics(data)
        path = summary.pop("fc_log")
        meta = flightlog.read(path)[1] if keep_data else None
        _remove_log(path)
        if keep_data:
            return summary, data, meta
        return summary


def scenario_of(key) -> int:
    """The scenario a pool's trial key names: (iteration, particle, scenario); any other key, 0."""
    return key[2] if isinstance(key, tuple) and len(key) > 2 else 0


class LocalPool:
    """Trials on ``workers`` threads on this machine, each with a persistent pair per scenario
    (``vehicles``: the simulator's vehicle file of each, None its default); a thread's pairs
    share one CPU, as only one of them flies at a time."""

    def __init__(self, controller: str, mission: Mission, workers: int, log_dir: Path,
                 first_instance: int = FIRST_INSTANCE, log=None, vehicles=(None,)):
        self.log_dir = log_dir
        n = len(vehicles)
        self.workers = [[Worker(k * n + s, controller, mission, log_dir, first_instance, log, v,
                                cpu=-1 if n == 1 else cpu_for(first_instance + k))
                         for s, v in enumerate(vehicles)] for k in range(workers)]

    def fly(self, trials: list, timeout_s: float, on_result) -> None:
        """Fly ``trials`` [(key, params)], key (iteration, particle, scenario) or any other, calling
        ``on_result(key, summary)`` as each lands; a trial failing TRIAL_RETRIES + 1 times
        stops the rest and raises CampaignError."""
        jobs: queue.Queue = queue.Queue()
        for t in trials:
            jobs.put(t)
        errors: list = []

        def work(pairs: list):
            while not errors:
                try:
                    key, params = jobs.get_nowait()
                except queue.Empty:
                    return
                w = pairs[scenario_of(key)]
                for attempt in range(TRIAL_RETRIES + 1):
                    try:
                        s = w.fly(params, timeout_s)
                        break
                    except (LinkError, RuntimeError, OSError) as exc:   # the pair's fault, not a bug here
                        if attempt == TRIAL_RETRIES:
                            errors.append(CampaignError(f"trial {key} failed {TRIAL_RETRIES + 1} times; last: {exc}"))
                            return
                on_result(key, s)

        threads = [threading.Thread(target=work, args=(w,), daemon=True) for w in self.workers[:max(1, len(trials))]]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        if errors:
            raise errors[0]

    def fly_with_data(self, params: dict, timeout_s: float, scenario: int = 0):
        return self.workers[0][scenario].fly(params, timeout_s, keep_data=True)

    def close(self) -> None:
        for pairs in self.workers:
            for w in pairs:
                w.stop()
        shutil.rmtree(self.log_dir, ignore_errors=True)


def _key(rec: dict) -> tuple:
    """A trial's place: (iteration, particle, scenario); logs of one scenario have no scenario field."""
    return rec["iteration"], rec["particle"], rec.get("scenario", 0)


class TrialLog:
    """Append-only JSON lines, flushed and fsynced per trial."""

    def __init__(self, path: Path):
        self.path = path
        self.done: dict = {}
        if path.exists():
            text = path.read_text()
            lines = text.splitlines()
            for n, line in enumerate(lines, start=1):
                if not line.strip():
                    continue
                try:
                    rec = json.loads(line)
                    self.done[_key(rec)] = rec
                except (ValueError, KeyError):
                    if n == len(lines):
                        # a trial cut off mid-write by a kill: drop its bytes (the next record
                        # would be glued onto them) and fly it again
                        with path.open("r+") as f:
                            f.truncate(len(text[:text.rindex(line)].encode()))
                        break
                    raise ConfigError(f"{path}: line {n}: not a trial record") from None
        self._f = path.open("a")
        self._lock = threading.Lock()

    def append(self, rec: dict) -> None:
        with self._lock:
            self._f.write(json.dumps(rec, sort_keys=True) + "\n")
            self._f.flush()
            os.fsync(self._f.fileno())
            self.done[_key(rec)] = rec

    def close(self) -> None:
        self._f.close()


class Progress:
    """The campaign's progress on ``stream``: a bar redrawn in place (``\\r``) after each trial
    on a terminal; elsewhere (a CI log, a file) one line per finished iteration."""

    def __init__(self, total: int, already_done: int, stream=sys.stderr):
        self.total, self.stream, self.t0, self.start = total, stream, time.monotonic(), already_done
        isatty = getattr(stream, "isatty", None)
        self.redraw = bool(isatty and isatty())
        self.drawn = False

    def update(self, done: int, best: float, iteration: int, iterations: int, iteration_done: bool = False) -> None:
        if not (self.redraw or iteration_done):
            return
        el = time.monotonic() - self.t0
        flown = done - self.start
        rate = flown / el if el > 0 and flown > 0 else 0.0
        eta = (self.total - done) / rate if rate else float("nan")
        eta_s = f"{eta / 60:4.1f} min" if np.isfinite(eta) else "   ?"
        text = f"{done}/{self.total} trials  iteration {iteration}/{iterations}  best {best:.5g}  ETA {eta_s}"
        if self.redraw:
            bar = "#" * int(30 * done / self.total)
            print(f"\r[{bar:<30}] {text}", end="", file=self.stream, flush=True)
            self.drawn = True
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.drawn:
            print(file=self.stream, flush=True)


@dataclass(frozen=True)
class Scenario:
    """A vehicle file the simulator flies in a robust campaign (the FC keeps its own model)."""

    file: str
    sha256: str

    @classmethod
    def load(cls, path) -> "Scenario":
        from quadlib.vehicle import load_vehicle

        load_vehicle(path)   # refused here, in one line naming file and key, not by a pair later
        return cls(str(Path(path).resolve()), hashlib.sha256(Path(path).read_bytes()).hexdigest())

    @property
    def name(self) -> str:
        return Path(self.file).stem


def run(controller: str, mission: Mission, space: Space, cfg, out: Path, workers: int = 1,
        resume: bool = False, trial_timeout_s: float = 120.0, progress=True, pool=None,
        first_instance: int = FIRST_INSTANCE, objective: Objective = Objective(), scenarios=(),
        fixed: dict | None = None) -> dict:
    """The campaign of optimizer ``cfg`` (gcs.optimizers: PSOConfig, CmaesConfig,
    OptunaConfig); trials fly on ``pool`` (a LocalPool or gcs.cluster.DaskPool), by
    default on ``workers`` local pairs claiming instances from ``first_instance`` up. The
    pool only flies: the optimizer, the trial log and every decision stay here, so the result
    does not depend on where trials ran. Each candidate flies once per scenario (Scenario;
    none: the simulator's default vehicle) with the ``fixed`` parameters as well as its own,
    and scores ``objective.combine`` of its flights' ``objective.score``. A wrong
    --out/--resume, or a trial log of another campaign, is a ConfigError (the user's input);
    a campaign that cannot fly, CampaignError."""
    out.mkdir(parents=True, exist_ok=True)
    fixed = dict(fixed or {})
    spec = {"controller": controller, "mission": mission.source, "space": space.describe(), **optimizers.spec(cfg),
            "penalty": PENALTY}
    # what the paper's campaign does not have is recorded only when used: earlier campaigns resume
    if objective != Objective():
        spec["objective"] = asdict(objective)
    if scenarios:   # by name and content: the same files elsewhere resume the same campaign
        spec["scenarios"] = [{"name": sc.name, "sha256": sc.sha256} for sc in scenarios]
    if fixed:
        spec["fixed"] = fixed
    spec_path = out / "campaign.json"
    if spec_path.exists():
        if not resume:
            raise ConfigError(f"{out} already holds a campaign: pass --resume to continue it, or pick a new --out")
        if json.loads(spec_path.read_text()) != json.loads(json.dumps(spec)):
            raise ConfigError(f"{out}/campaign.json differs from this campaign's settings: cannot resume it")
    # before anything is written: a storage that cannot hold the study is refused with nothing made
    opt = optimizers.make(cfg, *space.search_bounds(), space.names, space._log(),
                          optimizers.campaign_id(out.resolve().name, spec))
    if not spec_path.exists():
        spec_path.write_text(json.dumps(spec, indent=2, sort_keys=True) + "\n")
    log = TrialLog(out / "trials.jsonl")
    scored = getattr(opt, "scored", None)   # an optimizer that records candidates as they land
    n_sc = max(1, len(scenarios))
    total = cfg.particles * cfg.iterations
    bar = Progress(total * n_sc, len(log.done)) if progress else None
    pool = pool or LocalPool(controller, mission, workers, out / "fc-logs", first_instance,
                             log=sys.stderr if progress else None,
                             vehicles=tuple(sc.file for sc in scenarios) or (None,))
    flown = 0
    scores: dict = {}   # (iteration, particle) → the candidate's fitness over its scenarios
    asked: list = []    # each iteration's candidates, search coordinates
    history: list = []  # best fitness after each iteration
    best = float("inf")
    try:
        for it in range(cfg.iterations):
            asked.append(opt.ask())
            params = [{**fixed, **space.params(x)} for x in asked[it]]
            for j in range(cfg.particles):
                for sc in range(n_sc):
                    rec = log.done.get((it, j, sc))
                    if rec is not None and rec["params"] != params[j]:
                        also = "" if isinstance(cfg, PSOConfig) else \
                            f" (or {optimizers.library(cfg)} asks other candidates than the version that flew it)"
                        raise ConfigError(f"{out}/trials.jsonl: trial ({it}, {j}) was flown with other gains: "
                                          f"the log belongs to another campaign{also}")
                    if rec is not None and not (isinstance(rec["fitness"], (int, float))
                                                and math.isfinite(rec["fitness"])):
                        raise ConfigError(f"{out}/trials.jsonl: trial ({it}, {j}): fitness {rec['fitness']!r} "
                                          "is not a finite number")
            todo = [((it, j, sc), params[j]) for j in range(cfg.particles) for sc in range(n_sc)
                    if (it, j, sc) not in log.done]

            def candidate(j, it=it):
                """The fitness of candidate j over its scenarios, None while some are still flying."""
                recs = [log.done.get((it, j, sc)) for sc in range(n_sc)]
                return None if None in recs else objective.combine([r["fitness"] for r in recs])

            def landed(key, summary, it=it):
                rec = {"iteration": key[0], "particle": key[1], "params": params[key[1]],
                       "fitness": objective.score(summary), "summary": summary}
                if scenarios:
                    rec["scenario"] = key[2]
                log.append(rec)
                f = candidate(key[1])
                if scored and f is not None:
                    scored(key[1], f, params[key[1]])
                if bar:
                    bar.update(len(log.done), min(best, _best(log) if n_sc == 1 else best), it + 1, cfg.iterations)
            pool.fly(todo, trial_timeout_s, landed)
            flown += len(todo)
            fits = [candidate(j) for j in range(cfg.particles)]
            for j, f in enumerate(fits):
                scores[(it, j)] = f
                if scored:   # a resumed campaign's candidates too (already recorded ones are skipped)
                    scored(j, f, params[j])
            opt.tell(fits)
            best = min(best, *fits)
            history.append(best)
            if bar:
                bar.update(len(log.done), best, it + 1, cfg.iterations, iteration_done=True)
        best_it, best_j = min(scores, key=lambda k: (scores[k], k[0], k[1]))
        best_rec = log.done[(best_it, best_j, 0)]
        _fly_best(pool, best_rec, out / "best", trial_timeout_s, objective)
    finally:
        pool.close()
        log.close()
        if bar:
            bar.close()
    (out / "best.yaml").write_text(f"# best of {total} trials, {objective.describe()} {best:.17g}\n"
                                   + yaml.safe_dump(gains_file(controller, best_rec["summary"]["gains"]),
                                                    sort_keys=False))
    result = {"controller": controller, "best_fitness": best, "best_params": space.params(asked[best_it][best_j]),
              "convergence": history, "trials": total, "trials_flown_now": flown}
    if not isinstance(cfg, PSOConfig):   # a PSO campaign's result.json reads as it always did
        result["optimizer"] = {"name": optimizers.name_of(cfg), "library": optimizers.library(cfg)}
    if objective != Objective() or scenarios or fixed:
        result.update(objective=objective.describe(), fixed=fixed,
                      scenarios={sc.name: log.done[(best_it, best_j, k)]["fitness"] for k, sc in enumerate(scenarios)})
    (out / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    from gcs import plots
    plots.convergence({controller: history}, out / "convergence.png")
    return result


def _remove_log(path: str) -> None:
    Path(path).unlink(missing_ok=True)
    Path(path).with_suffix(".json").unlink(missing_ok=True)


def gains_file(controller: str, flown: dict) -> dict:
    """A gains file (as fc/gains/*.yaml) from the parameter values a flight flew."""
    out: dict = {"controller": controller}
    out.update({p.key: float(flown[p.name]) for p in section_params(controller)})
    out[OUTER_LOOP] = {p.key: float(flown[p.name]) for p in section_params(OUTER_LOOP)}
    return out


def _fly_best(pool, rec: dict, out: Path, timeout_s: float, objective: Objective) -> None:
    """Fly the best trial again (on the first scenario) for its log and figures; it must score the same."""
    summary, data, meta = pool.fly_with_data({**rec["summary"]["gains"], **rec["params"]}, timeout_s)
    flying.write_outputs(out, summary, data, meta)
    if objective.score(summary) != rec["fitness"]:
        raise CampaignError(f"the best trial re-flown scored {objective.score(summary)!r}, not {rec['fitness']!r}: "
                            "flights are not repeating")


def _best(log: TrialLog) -> float:
    return min((r["fitness"] for r in log.done.values()), default=float("inf"))
