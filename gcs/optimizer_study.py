"""The optimizers at equal mission budget (issue 17): PSO, CMA-ES (cma), Optuna's TPE and
CMA-ES, each tuning every law with the fair-comparison study's protocol (b) parameter set
(the law's gains, POS_KP, POS_KD, POS_FILT_W; total IAE on the figure-8), at the paper's
budget (10 candidates x 50 iterations = 500 missions) and at a tenth of it (10 x 5), over
the same seeds. PSO at the paper's budget is protocol (b)'s own campaign (campaigns-b/),
not flown twice. Resumable like the rest of ``gcs reproduce``.

"Missions to within 1 %": the first mission count after which a campaign's best is within
1 % of the best any method found for that law (at any budget, any seed); read off each
campaign's convergence, which is recorded per iteration, so it is a multiple of the
candidates per iteration (10).
"""
from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

from gcs import campaign, missionfile, optimizers
from gcs.objective import Objective
from gcs.protocols import MISSION, PAPER_PSO, campaign_dir as study_dir, joint_params, say
from gcs.protocols import fmt as _g

METHODS = optimizers.OPTIMIZERS
WITHIN = 0.01


def budgets_for(pso: dict) -> dict:
    """{label: budget}: ``pso``'s (the paper's 10 x 50) and a tenth of its iterations."""
    tenth = dict(particles=pso["particles"], iterations=max(1, pso["iterations"] // 10))
    return {str(b["particles"] * b["iterations"]): b for b in (dict(pso), tenth)}


def campaign_dir(out: Path, method: str, budget: str, controller: str, seed: int, budgets=None,
                 pso: dict = PAPER_PSO) -> Path:
    if method == "pso" and (budgets or budgets_for(pso))[budget] == pso:
        return study_dir(out, controller, seed, "b")
    return out / "optimizers" / f"{method}-{budget}" / f"{controller}-seed{seed}"


def check_installed(methods=METHODS) -> None:
    """A ConfigError (one line: the extra to install) before anything flies, for a library missing."""
    for m in methods:
        optimizers.config(m, 10, 1, 0)


def run(out: Path, controllers, seeds, workers: int, budgets=None, pso: dict = PAPER_PSO,
        methods=METHODS, scheduler: str | None = None, mission=None) -> dict:
    """Every campaign of the comparison not yet finished in ``out`` (on local pairs, or on the
    Dask cluster at ``scheduler``; ``mission``: the figure-8, another for smoke tests); wall
    seconds of each run now."""
    budgets = budgets or budgets_for(pso)
    mission = mission or missionfile.load_named(MISSION)
    todo = [(m, b, c, s) for b in budgets for m in methods for c in controllers for s in seeds
            if not (campaign_dir(out, m, b, c, s, budgets, pso) / "result.json").exists()]
    timing = {}
    for k, (m, b, c, s) in enumerate(todo, start=1):
        d = campaign_dir(out, m, b, c, s, budgets, pso)
        say(f"[optimizer campaign {k}/{len(todo)}] {m}, {b} missions: {c} seed {s} -> {d}")
        space, goal = campaign.load_bounds(c, None, joint_params(c)), Objective()   # protocol (b)
        cfg = optimizers.config(m, budgets[b]["particles"], budgets[b]["iterations"], s)
        pool = None
        if scheduler:
            from gcs import cluster
            pool = cluster.DaskPool(scheduler, c, mission)
        t0 = time.monotonic()
        campaign.run(c, mission, space, cfg, d, workers, resume=(d / "campaign.json").exists(), pool=pool,
                     objective=goal)
        timing[f"{m}-{b}/{c}-seed{s}"] = time.monotonic() - t0
    return timing


def _spread(values) -> dict:
    return {"min": min(values), "median": statistics.median(values), "max": max(values),
            "mean": statistics.fmean(values), "std": statistics.stdev(values) if len(values) > 1 else 0.0}


def missions_to(convergence, particles: int, target: float):
    """Missions flown when the best first came within ``target``, or None."""
    return next(((k + 1) * particles for k, f in enumerate(convergence) if f <= target), None)


def results(out: Path, controllers, seeds, budgets=None, pso: dict = PAPER_PSO, methods=METHODS) -> dict:
    """The comparison's numbers for every (method, budget), over those of ``seeds`` whose
    campaign has finished: each row names its seeds (``"seeds"``), and the table says how many
    of ``seeds`` that is, so a comparison still being flown reads as one."""
    budgets = budgets or budgets_for(pso)
    res = {"budgets": {b: dict(v) for b, v in budgets.items()}, "seeds": list(seeds), "within": WITHIN, "laws": {}}
    for c in controllers:
        paths = {(m, b): {s: campaign_dir(out, m, b, c, s, budgets, pso) / "result.json" for s in seeds}
                 for m in methods for b in budgets}
        runs = {k: {s: json.loads(p.read_text()) for s, p in ps.items() if p.exists()} for k, ps in paths.items()}
        runs = {k: by for k, by in runs.items() if by}
        if not runs:   # nothing finished for this law yet: no row, no target to be within
            continue
        best_known = min(r["best_fitness"] for by in runs.values() for r in by.values())
        target = best_known * (1 + WITHIN)
        law = {"best_known": best_known, "methods": {}}
        for (m, b), by in runs.items():
            n = budgets[b]["particles"]
            reach = [missions_to(r["convergence"], n, target) for r in by.values()]
            got = [x for x in reach if x is not None]
            law["methods"].setdefault(m, {})[b] = {
                "seeds": list(by), "best_fitness": _spread([r["best_fitness"] for r in by.values()]),
                "per_seed": {str(s): r["best_fitness"] for s, r in by.items()},
                "seeds_within": len(got), "missions_within": statistics.median(got) if got else None,
                "convergence": {str(s): r["convergence"] for s, r in by.items()}, "particles": n,
                "library": next(iter(by.values())).get("optimizer", {}).get("library", "gcs.pso (eq 43-44)")}
        res["laws"][c] = law
    return res


def tables(res: dict) -> str:
    n = len(res["seeds"])
    rows = [f"| law | optimizer | missions | seeds flown (of {n}) | best | median | worst | mean ± std | "
            f"seeds within 1 % of the best known | median missions to within 1 % |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for c, law in res["laws"].items():
        first = True
        for b in res["budgets"]:
            for m, by in law["methods"].items():
                if b not in by:
                    continue
                r = by[b]
                f = r["best_fitness"]
                reach = "–" if r["missions_within"] is None else f"{r['missions_within']:g}"
                k = len(r["seeds"])
                spread = (f"{_g(f['median'])} | {_g(f['max'])} | {_g(f['mean'])} ± {_g(f['std'])}" if k > 1
                          else "– | – | –")   # one campaign: no spread to show
                rows.append(f"| {c if first else ''} | {m} | {b} | {k} | {_g(f['min'])} | {spread} | "
                            f"{r['seeds_within']}/{k} | "
                            f"{reach} |")
                first = False
    best = ["| law | best total IAE found by any method |", "|---|---:|"]
    best += [f"| {c} | {_g(law['best_known'])} |" for c, law in res["laws"].items()]
    return ("### Optimizers at equal mission budget (protocol b's parameters, total IAE; lower is better)\n\n"
            + "\n".join(rows) + "\n\n### The best found for each law (the 1 % target's base)\n\n"
            + "\n".join(best) + "\n")


def figures(out: Path, res: dict) -> list[Path]:
    from gcs import plots

    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for c, law in res["laws"].items():
        curves = {m: {b: (r["particles"], list(r["convergence"].values())) for b, r in by.items()}
                  for m, by in law["methods"].items()}
        paths.append(plots.optimizer_convergence(c, curves, law["best_known"] * (1 + res["within"]),
                                                 fig_dir / f"optimizers_{c}.png"))
    return paths
