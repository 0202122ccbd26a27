"""GIVEN the optimizers' comparison (gcs.optimizer_study) at a tiny budget on a short mission THEN every method's
campaign is flown once and kept, PSO's at the protocol's budget is protocol b's own, and the
table's numbers are those of the campaigns' own result files (recomputed here by hand)."""
from __future__ import annotations

import json
import statistics

import pytest

from gcs import optimizer_study as study
from gcs import optimizers

TINY = dict(particles=2, iterations=2)


def test_missions_to_within_reads_the_first_iteration_at_or_under_the_target():
    conv = [5.0, 3.0, 1.02, 1.0]
    assert study.missions_to(conv, 10, 1.01 * 1.0) == 40
    assert study.missions_to(conv, 10, 1.05) == 30
    assert study.missions_to(conv, 10, 0.5) is None


def test_the_budgets_are_the_protocols_and_a_tenth_of_its_iterations():
    assert study.budgets_for(dict(particles=10, iterations=50)) == {
        "500": dict(particles=10, iterations=50), "50": dict(particles=10, iterations=5)}
    assert study.budgets_for(TINY) == {"4": TINY, "2": dict(particles=2, iterations=1)}


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    from gcs import missionfile
    from tests.gcs.campaigns import MISSION

    path = tmp_path_factory.mktemp("m") / "small8.yaml"
    path.write_text(MISSION)
    out = tmp_path_factory.mktemp("opt")
    timing = study.run(out, ("pid",), (0,), 2, pso=TINY, mission=missionfile.load(path))
    return out, timing


def test_each_method_flies_each_budget_and_seed_once_and_a_rerun_flies_nothing(flown):
    out, timing = flown
    assert len(timing) == 4 * 2                  # 4 methods x 2 budgets x 1 seed
    # PSO at the protocol's budget is protocol b's campaign: flown into campaigns-b/, found there after
    assert (out / "campaigns-b" / "pid-seed0" / "result.json").exists()
    assert study.campaign_dir(out, "pso", "4", "pid", 1, pso=TINY) == out / "campaigns-b" / "pid-seed1"
    assert study.campaign_dir(out, "pso", "2", "pid", 1, pso=TINY) == out / "optimizers" / "pso-2" / "pid-seed1"
    assert study.run(out, ("pid",), (0,), 2, pso=TINY, mission=None) == {}


def test_results_and_table_are_the_campaigns_own_numbers(flown):
    out, _ = flown
    res = study.results(out, ("pid",), (0,), pso=TINY)
    runs = {(m, b, s): json.loads((study.campaign_dir(out, m, b, "pid", s, pso=TINY) / "result.json").read_text())
            for m in optimizers.OPTIMIZERS for b in ("4", "2") for s in (0,)}
    best = min(r["best_fitness"] for r in runs.values())
    law = res["laws"]["pid"]
    assert law["best_known"] == best
    for (m, b, s), r in runs.items():
        assert r.get("optimizer", {"name": "pso"})["name"] == m
        assert len(r["convergence"]) == (2 if b == "4" else 1)
        assert law["methods"][m][b]["per_seed"][str(s)] == r["best_fitness"]
    for m in optimizers.OPTIMIZERS:
        for b in ("4", "2"):
            fits = [runs[(m, b, s)]["best_fitness"] for s in (0,)]
            got = law["methods"][m][b]
            assert got["best_fitness"]["min"] == min(fits) and got["best_fitness"]["max"] == max(fits)
            assert got["best_fitness"]["std"] == 0.0    # one seed
            reach = []
            for s in (0,):   # by hand: the first iteration whose best is within 1 % of the best of all
                conv = runs[(m, b, s)]["convergence"]
                hit = [k for k, f in enumerate(conv) if f <= best * 1.01]
                if hit:
                    reach.append(2 * (hit[0] + 1))
            assert got["seeds_within"] == len(reach)
            assert got["missions_within"] == (statistics.median(reach) if reach else None)
    # a seed not flown (yet) for a row: the row is the seeds that were, and says how many of how many
    part = study.results(out, ("pid",), (0, 7), pso=TINY)
    assert {(m, b): r["seeds"] for m, by in part["laws"]["pid"]["methods"].items() for b, r in by.items()} == \
        {(m, b): [0] for m in optimizers.OPTIMIZERS for b in ("4", "2")}
    assert part["laws"]["pid"]["methods"]["cmaes"]["2"]["best_fitness"] == law["methods"]["cmaes"]["2"]["best_fitness"]
    text = study.tables(part)
    assert "| seeds flown (of 2) |" in text
    for m, by in part["laws"]["pid"]["methods"].items():
        for b, r in by.items():
            row = next(ln for ln in text.splitlines() if f"| {m} | {b} | " in ln)
            assert row.split(" | ")[3] == "1" and f" | {r['seeds_within']}/1 | " in row
            assert " | – | – | – | " in row          # one campaign: best only, no median, worst or spread
    # a law with no campaign finished: no row and no target, not a crash
    none = study.results(out, ("pid", "smc"), (0,), pso=TINY)
    assert set(none["laws"]) == {"pid"} and "| smc |" not in study.tables(none)
    text = study.tables(res)
    assert sum(1 for line in text.splitlines() if line.startswith("| ") and "| 4 |" in line) == 4
    assert f"| pid | {study._g(best)} |" in text
    paths = study.figures(out, res)
    assert [p.name for p in paths] == ["optimizers_pid.png"] and paths[0].stat().st_size > 10_000


def test_the_committed_comparison_is_the_committed_campaigns_and_the_readme_shows_it():
    from quadlib.params import CONTROLLERS
    from tests.paths import README, RESULTS

    committed = json.loads((RESULTS / "optimizers" / "results.json").read_text())
    again = study.results(RESULTS, CONTROLLERS, tuple(committed["seeds"]))
    assert json.loads(json.dumps(again)) == committed
    assert (RESULTS / "optimizers" / "results.md").read_text() == study.tables(again)
    readme = README.read_text()
    missing = [ln for ln in study.tables(again).splitlines() if ln.startswith("|") and ln not in readme]
    assert not missing, missing[0]
    for law in CONTROLLERS:   # every optimizer's 50-mission campaign, for every seed
        assert set(committed["laws"][law]["methods"]) == set(optimizers.OPTIMIZERS)
        assert all(by["50"]["seeds"] == committed["seeds"] for by in committed["laws"][law]["methods"].values())


def test_each_committed_tenth_budget_campaign_is_the_first_tenth_of_the_full_one_with_its_seed():
    """No optimizer here knows its budget (PSO, cma, Optuna ask the same candidates whatever
    the number of iterations to come): read off the committed campaigns' own result.json, each
    50-mission convergence is the first 5 iterations of the 500-mission one, bit for bit."""
    from quadlib.params import CONTROLLERS
    from tests.paths import RESULTS

    from gcs.reproduce import SEEDS

    budgets = study.budgets_for(study.PAPER_PSO)
    pairs = set()
    for m in optimizers.OPTIMIZERS:
        for c in CONTROLLERS:
            for s in SEEDS:
                short, full = (study.campaign_dir(RESULTS, m, b, c, s, budgets) / "result.json" for b in ("50", "500"))
                if short.exists() and full.exists():
                    a, b = (json.loads(p.read_text())["convergence"] for p in (short, full))
                    assert len(a) == 5 and len(b) == 50 and a == b[:5], (m, c, s)
                    pairs.add((m, c, s))
    # every optimizer and law has both budgets for seed 0 at least (README), PSO for all five
    assert {(m, c) for m, c, s in pairs if s == 0} == {(m, c) for m in optimizers.OPTIMIZERS for c in CONTROLLERS}
    assert {(c, s) for m, c, s in pairs if m == "pso"} == {(c, s) for c in CONTROLLERS for s in SEEDS}
