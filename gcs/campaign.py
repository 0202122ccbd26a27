"""PSO tuning campaigns flown as real missions over MAVLink, in parallel, resumable.

Each trial is one full mission on a persistent simulator + flight-controller pair: the
particle's gains by PARAM_SET (echo checked), vehicle reset, arm, start, touchdown, the
indices read from the FC's log. Every finished trial is appended to ``trials.jsonl`` and
fsynced before it counts; ``--resume`` replays the swarm from its seed and takes finished
trials from the log instead of flying them, so it ends exactly where an uninterrupted run
would. Gains are flown as the float32 values MAVLink carries, and those are what
``best.yaml`` records.
"""
from __future__ import annotations

import json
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
from gcs.link import Link, LinkError
from gcs.missionfile import Mission
from gcs.processes import FIRST_CAMPAIGN_INSTANCE, Pair, claim_instance
from gcs.pso import PSO, PSOConfig
from quadlib import flightlog
from quadlib.config import ConfigError, load_yaml_mapping, number
from quadlib.params import OUTER_LOOP, section_params
from quadlib.simlink import f32

BOUNDS_DIR = Path(__file__).resolve().parent / "bounds"
PENALTY = 1000.0          # added to the IAE flown so far when a flight does not complete
TRIAL_RETRIES = 3
CAMPAIGN_FS_TIME_MAX_S = 120.0


class CampaignError(RuntimeError):
    pass


@dataclass(frozen=True)
class Space:
    """The tuned parameters: gains-file keys, their MAVLink names and bounds."""

    keys: tuple
    names: tuple
    lower: tuple
    upper: tuple

    def params(self, x) -> dict:
        return {n: f32(float(v)) for n, v in zip(self.names, x)}


def load_bounds(controller: str, path: str | Path | None = None) -> Space:
    path = Path(path) if path else BOUNDS_DIR / f"{controller}.yaml"
    data = load_yaml_mapping(path)
    by_key = {p.key: p for p in section_params(controller)}
    keys, names, lo, hi = [], [], [], []
    for key, value in data.items():
        spec = by_key.get(key)
        if spec is None:
            raise ConfigError(f"{path}: {key}: not a {controller} gain (tunable: {', '.join(by_key)})")
        if not isinstance(value, list) or len(value) != 2:
            raise ConfigError(f"{path}: {key}: expected [lower, upper], got {value!r}")
        a, b = (number(str(path), f"{key}[{i}]", v, signed=True) for i, v in enumerate(value))
        if not a < b:
            raise ConfigError(f"{path}: {key}: lower {a:g} must be below upper {b:g}")
        for v in (a, b):
            why = spec.check(v)
            if why:
                raise ConfigError(f"{path}: {key}: {why}")
        keys.append(key)
        names.append(spec.name)
        lo.append(a)
        hi.append(b)
    if not keys:
        raise ConfigError(f"{path}: no parameters to tune")
    return Space(tuple(keys), tuple(names), tuple(lo), tuple(hi))


def fitness(summary: dict) -> float:
    """Total IAE of a completed mission; a crash, divergence or early touchdown adds PENALTY."""
    iae = summary["iae"] if np.isfinite(summary["iae"]) else 0.0
    return float(iae if summary["completed"] else PENALTY + iae)


FIRST_INSTANCE = FIRST_CAMPAIGN_INSTANCE   # local campaign pairs claim their instances from here up


class Worker:
    """One persistent pair and its link; restarted when it dies or hangs."""

    def __init__(self, index: int, controller: str, mission: Mission, log_dir: Path,
                 first_instance: int = FIRST_INSTANCE, log=None):
        self.index, self.controller, self.mission, self.log_dir = index, controller, mission, log_dir
        self.first_instance, self.log = first_instance, log
        self.pair = None
        self.link = None
        self.claim = None
        self.uploaded = False

    def start(self) -> None:
        instance, self.claim = claim_instance(self.first_instance + self.index)   # consecutive: one CPU each
        if self.log is not None:
            print(f"tune: worker {self.index} flies on instance {instance}", file=self.log, flush=True)
        self.pair = Pair(instance, self.controller, self.mission.start_ned, 0.0, self.log_dir / f"w{self.index}",
                         sim_args=("--exit-with-parent",), fc_args=("--exit-with-parent",)).start()
        self.link = Link(self.pair.url, timeout_s=20)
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
        """One trial: its summary (indices, outcome, gains flown), or with ``keep_data``
        (summary, log array, log metadata). The FC's log file is removed either way."""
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
        path = summary.pop("fc_log")
        meta = flightlog.read(path)[1] if keep_data else None
        _remove_log(path)
        if keep_data:
            return summary, data, meta
        summary.pop("per_axis")
        return summary


class LocalPool:
    """Trials on ``workers`` persistent pairs on this machine, one thread per pair."""

    def __init__(self, controller: str, mission: Mission, workers: int, log_dir: Path,
                 first_instance: int = FIRST_INSTANCE, log=None):
        self.log_dir = log_dir
        self.workers = [Worker(k, controller, mission, log_dir, first_instance, log) for k in range(workers)]

    def fly(self, trials: list, timeout_s: float, on_result) -> None:
        """Fly ``trials`` [(key, params)], calling ``on_result(key, summary)`` as each lands;
        a trial failing TRIAL_RETRIES + 1 times stops the rest and raises CampaignError."""
        jobs: queue.Queue = queue.Queue()
        for t in trials:
            jobs.put(t)
        errors: list = []

        def work(w: Worker):
            while not errors:
                try:
                    key, params = jobs.get_nowait()
                except queue.Empty:
                    return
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

    def fly_with_data(self, params: dict, timeout_s: float):
        return self.workers[0].fly(params, timeout_s, keep_data=True)

    def close(self) -> None:
        for w in self.workers:
            w.stop()
        shutil.rmtree(self.log_dir, ignore_errors=True)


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
                    self.done[(rec["iteration"], rec["particle"])] = rec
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
            self.done[(rec["iteration"], rec["particle"])] = rec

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


def run(controller: str, mission: Mission, space: Space, cfg: PSOConfig, out: Path, workers: int = 1,
        resume: bool = False, trial_timeout_s: float = 120.0, progress=True, pool=None,
        first_instance: int = FIRST_INSTANCE) -> dict:
    """The campaign; trials fly on ``pool`` (a LocalPool or gcs.cluster.DaskPool), by
    default on ``workers`` local pairs claiming instances from ``first_instance`` up. The
    pool only flies: the swarm, the trial log and every decision stay here, so the result
    does not depend on where trials ran. A wrong --out/--resume, or a trial log of another
    campaign, is a ConfigError (the user's input); a campaign that cannot fly, CampaignError."""
    out.mkdir(parents=True, exist_ok=True)
    spec = {"controller": controller, "mission": mission.source, "space": asdict(space), "pso": asdict(cfg),
            "penalty": PENALTY}
    spec_path = out / "campaign.json"
    if spec_path.exists():
        if not resume:
            raise ConfigError(f"{out} already holds a campaign: pass --resume to continue it, or pick a new --out")
        if json.loads(spec_path.read_text()) != json.loads(json.dumps(spec)):
            raise ConfigError(f"{out}/campaign.json differs from this campaign's settings: cannot resume it")
    else:
        spec_path.write_text(json.dumps(spec, indent=2, sort_keys=True) + "\n")
    log = TrialLog(out / "trials.jsonl")
    pso = PSO(space.lower, space.upper, cfg)
    swarm = pso.start()
    total = cfg.particles * cfg.iterations
    bar = Progress(total, len(log.done)) if progress else None
    pool = pool or LocalPool(controller, mission, workers, out / "fc-logs", first_instance,
                             log=sys.stderr if progress else None)
    flown = 0
    try:
        for it in range(cfg.iterations):
            params = [space.params(x) for x in swarm.x]
            for j in range(cfg.particles):
                rec = log.done.get((it, j))
                if rec is not None and rec["params"] != params[j]:
                    raise ConfigError(f"{out}/trials.jsonl: trial ({it}, {j}) was flown with other gains: "
                                        "the log belongs to another campaign")
            todo = [((it, j), params[j]) for j in range(cfg.particles) if (it, j) not in log.done]

            def landed(key, summary, it=it):
                log.append({"iteration": key[0], "particle": key[1], "params": params[key[1]],
                            "fitness": fitness(summary), "summary": summary})
                if bar:
                    bar.update(len(log.done), min(swarm.g_fit, _best(log)), it + 1, cfg.iterations)
            pool.fly(todo, trial_timeout_s, landed)
            flown += len(todo)
            pso.tell(swarm, [log.done[(it, j)]["fitness"] for j in range(cfg.particles)])
            if bar:
                bar.update(len(log.done), swarm.g_fit, it + 1, cfg.iterations, iteration_done=True)
        best_rec = min(log.done.values(), key=lambda r: (r["fitness"], r["iteration"], r["particle"]))
        _fly_best(pool, best_rec, out / "best", trial_timeout_s)
    finally:
        pool.close()
        log.close()
        if bar:
            bar.close()
    (out / "best.yaml").write_text(f"# best of {total} trials, total IAE {swarm.g_fit:.17g}\n"
                                   + yaml.safe_dump(gains_file(controller, best_rec["summary"]["gains"]),
                                                    sort_keys=False))
    result = {"controller": controller, "best_fitness": swarm.g_fit, "best_params": space.params(swarm.g),
              "convergence": swarm.history, "trials": total, "trials_flown_now": flown}
    (out / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    from gcs import plots
    plots.convergence({controller: swarm.history}, out / "convergence.png")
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


def _fly_best(pool, rec: dict, out: Path, timeout_s: float) -> None:
    """Fly the best trial again for its log and figures; it must score the same."""
    summary, data, meta = pool.fly_with_data(rec["summary"]["gains"], timeout_s)
    flying.write_outputs(out, summary, data, meta)
    if fitness(summary) != rec["fitness"]:
        raise CampaignError(f"the best trial re-flown scored {fitness(summary)!r}, not {rec['fitness']!r}: "
                            "flights are not repeating")


def _best(log: TrialLog) -> float:
    return min((r["fitness"] for r in log.done.values()), default=float("inf"))
