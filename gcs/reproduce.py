"""The paper's comparison, end to end (``python -m gcs reproduce``): 3 controllers × 5 seeds
of PSO campaigns (10 particles × 50 iterations on the figure-8), each controller's best
gains flown on the nominal vehicle and under four disturbances, the tables and the figures.
Every step is resumable: a finished campaign or flight is kept, a partial campaign is
resumed. ``check`` re-flies the committed seed-0 best gains and compares the table's rows.
"""
from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np
import yaml

from gcs import campaign, missionfile
from gcs import fly as flying
from gcs.objective import Objective
from gcs.protocols import MISSION, PAPER_PSO, campaign_dir, joint_params, say
from gcs.protocols import fmt as _g
from gcs.pso import PSOConfig
from quadlib import flightlog
from quadlib.config import load_yaml_mapping
from quadlib.indices import INDEX_NAMES
from quadlib.params import CONTROLLERS, OUTER_LOOP, section_params
from quadlib.simlink import f32
from quadlib.vehicle import DEFAULT_VEHICLE, load_vehicle

SEEDS = (0, 1, 2, 3, 4)
AXES = ("x", "y", "z", "total")
# Robustness scenarios (the paper has none): the true vehicle or its sensors differ from
# what the gains were tuned on; the controllers keep the nominal model. Wind acts through
# air drag, so that scenario adds 0.2 N·s/m of linear drag (an assumed rotor-drag order for
# a 0.65 kg quadrotor: 0.4 N, a 3.6° lean, at 2 m/s). Noise levels are those of a good
# state estimator. Every random draw is seeded.
SCENARIOS = (
    ("nominal", "nominal", {}),
    ("mass", "true mass +20 %", {"true_mass_scale": 1.2}),
    ("inertia", "true inertia +20 %", {"true_inertia_scale": 1.2}),
    ("wind", "2 m/s wind from the west, 0.5 m/s gusts", {"wind_ned_m_s": [0.0, 2.0, 0.0], "gust_std_m_s": 0.5,
                                                         "gust_time_constant_s": 1.0, "drag_linear_n_s_m": 0.2,
                                                         "seed": 0}),
    ("noise", "state noise (1 cm, 2 cm/s, 0.3°, 0.6°/s)", {"noise_position_std_m": 0.01,
                                                           "noise_velocity_std_m_s": 0.02,
                                                           "noise_attitude_std_rad": 0.005,
                                                           "noise_rate_std_rad_s": 0.01, "seed": 0}),
)


# The fair-comparison study (issue 16): three protocols, each 3 laws x 5 seeds x 10 x 50.
#   a  the paper's, as written: the law's own gains in gcs/bounds/<law>.yaml, kp = 2, kd = 1
#      and the 30 rad/s command filter fixed, fitness total IAE;
#   b  each law tuned jointly with its outer loop and command filter (POS_KP, POS_KD,
#      POS_FILT_W, bounds in the same files), fitness total IAE;
#   c  (b) with physical limits instead of narrow gain ranges (gcs/bounds/<law>-physical.yaml:
#      every gain over decades in log10; tilt <= 0.5 rad, tilt rate <= 3 rad/s, no rotor
#      saturation) and robust fitness: the mean of the nominal flight's and that of a vehicle
#      with everything off at once (COMBINED); the robustness table flies each alone.
# All three use the command filter for the attitude references' derivatives (POS_REF_MODE 0).
PHYSICAL_LIMITS = (("tilt", 0.5), ("tilt_rate", 3.0), ("saturation", 0.0))
ROBUST_FITNESS = ("nominal", "all-off")   # scenario slugs (SCENARIOS, COMBINED below): everything off at once
PROTOCOLS = ("a", "b", "c")
PROTOCOL_TEXT = {"a": "the paper's protocol (law gains only; kp 2, kd 1, 30 rad/s filter fixed)",
                 "b": "each law with its outer loop and command filter tuned with it",
                 "c": "(b) with physical limits and robust fitness"}


# (a) flies eq 42's outer loop (the parameters' defaults), pinned: the FC's own defaults are
# the shipped gains' outer loops, tuned by (c)
PAPER_OUTER_LOOP = {p.name: f32(p.default) for p in section_params(OUTER_LOOP)}


def protocol_setup(out: Path, controller: str, protocol: str):
    """(space, objective, scenarios, fixed parameters) of one protocol for one law."""
    if protocol == "a":
        return campaign.load_bounds(controller), Objective(), (), PAPER_OUTER_LOOP
    globs = joint_params(controller)
    if protocol == "b":
        return campaign.load_bounds(controller, None, globs), Objective(), (), {}
    space = campaign.load_bounds(controller, campaign.BOUNDS_DIR / f"{controller}-physical.yaml", globs)
    scenarios = tuple(campaign.Scenario.load(scenario_vehicle(out, slug, _DIST[slug])) for slug in ROBUST_FITNESS)
    return space, Objective(limits=PHYSICAL_LIMITS), scenarios, {}


def _seeds_of(seeds, protocols) -> dict:
    """{protocol: its seeds}: ``seeds`` as given per protocol (a dict), or the same for all."""
    return {p: tuple(seeds[p] if isinstance(seeds, dict) else seeds) for p in protocols}


def run_campaigns(out: Path, controllers, seeds, workers: int, scheduler: str | None = None,
                  pso: dict = PAPER_PSO, protocols=("a",)) -> dict:
    """Each (protocol, controller, seed) campaign not yet finished in ``out`` (``seeds``: the
    same for every protocol, or a dict per protocol); returns wall seconds per campaign run now."""
    mission = missionfile.load_named(MISSION)
    by = _seeds_of(seeds, protocols)
    todo = [(p, c, s) for p in protocols for c in controllers for s in by[p]
            if not (campaign_dir(out, c, s, p) / "result.json").exists()]
    timing = {}
    for k, (p, c, s) in enumerate(todo, start=1):
        d = campaign_dir(out, c, s, p)
        say(f"[campaign {k}/{len(todo)}] protocol {p}: {c} seed {s} -> {d}")
        space, goal, scenarios, fixed = protocol_setup(out, c, p)
        pool = None
        if scheduler:
            from gcs import cluster
            pool = cluster.DaskPool(scheduler, c, mission, vehicles=tuple(sc.file for sc in scenarios) or (None,))
        t0 = time.monotonic()
        campaign.run(c, mission, space, PSOConfig(**pso, seed=s), d, workers,
                     resume=(d / "campaign.json").exists(), pool=pool, objective=goal, scenarios=scenarios,
                     fixed=fixed)
        timing[f"{c}-seed{s}" if p == "a" else f"{p}/{c}-seed{s}"] = time.monotonic() - t0
    return timing


def campaign_result(out: Path, controller: str, seed: int, protocol: str = "a") -> dict:
    return json.loads((campaign_dir(out, controller, seed, protocol) / "result.json").read_text())


def best_summary(out: Path, controller: str, seed: int) -> dict:
    return json.loads((campaign_dir(out, controller, seed) / "best" / "summary.json").read_text())


def best_seed(out: Path, controller: str, seeds) -> int:
    """The seed whose campaign found the lowest total IAE (the lowest seed on a tie)."""
    return min(seeds, key=lambda s: (best_summary(out, controller, s)["iae"], s))


# The robust fitness's off-nominal vehicle: mass and inertia off and the wind at once.
COMBINED = ("all-off", "true mass and inertia +20 %, 2 m/s wind, 0.5 m/s gusts, state noise",
            {"true_mass_scale": 1.2, "true_inertia_scale": 1.2,
             **{k: v for slug, _, d in SCENARIOS if slug in ("wind", "noise") for k, v in d.items()}})
_DIST = {slug: dist for slug, _, dist in (*SCENARIOS, COMBINED)}


def scenario_vehicle(out: Path, slug: str, disturbances: dict) -> Path:
    """The OS4 vehicle file with a ``disturbances`` section, written where ``sitl --vehicle`` can read it."""
    path = out / "robustness" / "vehicles" / f"os4-{slug}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = Path(DEFAULT_VEHICLE).read_text()
    if disturbances:
        text += f"\n# robustness scenario '{slug}' (gcs/reproduce.py)\n" + yaml.safe_dump({"disturbances": disturbances})
    path.write_text(text)
    return path


def fly_robustness(out: Path, controllers, seeds) -> dict:
    """Each controller's best gains on every scenario, two real processes per flight."""
    mission = missionfile.load_named(MISSION)
    flights = {}
    for c in controllers:
        s = best_seed(out, c, seeds)
        gains = _best_gains(out, c, seeds)
        for slug, label, dist in SCENARIOS:
            d = out / "robustness" / f"{c}-{slug}"
            if not (d / "flight.csv").exists():   # the log is not committed: a fresh clone re-flies it
                say(f"[robustness] {c} (seed {s} gains): {label}")
                vehicle = scenario_vehicle(out, slug, dist)
                summary, data = flying.fly_on_new_pair(mission, c, gains, d / "fc-logs", 0.0,
                                                       sim_args=("--vehicle", str(vehicle)))
                flying.write_outputs(d, summary, data)
                shutil.rmtree(d / "fc-logs", ignore_errors=True)
            flights[(c, slug)] = json.loads((d / "summary.json").read_text())
    return flights


# The shared outer loop (eq 42: kp = 2, kd = 1) is not among the tuned gains (Table 1).
# Flying each law's tuned gains under stiffer outer loops shows how much of the ranking it sets.
OUTER_LOOPS = ((2.0, 1.0), (4.0, 2.0), (4.0, 4.0), (9.0, 6.0))


def _best_gains(out: Path, controller: str, seeds) -> dict:
    return flying.gains_params(controller, campaign_dir(out, controller, best_seed(out, controller, seeds)) / "best.yaml")


def fly_outer_loops(out: Path, controllers, seeds) -> dict:
    """{controller: {"kp/kd": summary}}: the best gains with each outer loop of OUTER_LOOPS."""
    mission = missionfile.load_named(MISSION)
    res = {}
    for c in controllers:
        for kp, kd in OUTER_LOOPS:
            d = out / "outer-loop" / f"{c}-kp{kp:g}-kd{kd:g}"
            if not (d / "summary.json").exists():
                say(f"[outer loop] {c}: kp {kp:g}, kd {kd:g}")
                summary, data = flying.fly_on_new_pair(mission, c, {**_best_gains(out, c, seeds), "POS_KP": kp,
                                                                    "POS_KD": kd}, d / "fc-logs")
                flying.write_summary(d, summary)
                shutil.rmtree(d / "fc-logs", ignore_errors=True)
            s = json.loads((d / "summary.json").read_text())
            res.setdefault(c, {})[f"{kp:g}/{kd:g}"] = {"outcome": s["outcome"], "iae": s["iae"],
                                                      **{f"iae_{a}": s["per_axis"][a]["iae"] for a in "xyz"}}
    return res


def mean_std(out: Path, controllers, seeds) -> dict:
    """{controller: {axis: {index: (mean, sample std)}}} of the best flights over ``seeds``."""
    res = {}
    for c in controllers:
        per = [best_summary(out, c, s)["per_axis"] for s in seeds]
        res[c] = {a: {k: (float(np.mean([p[a][k] for p in per])), float(np.std([p[a][k] for p in per], ddof=1))
                          if len(per) > 1 else 0.0) for k in INDEX_NAMES} for a in AXES}
    return res


def on_bounds(out: Path, controller: str, seeds) -> dict:
    """{gain: {"lower": n, "upper": n}}: in how many seeds' best gains it sits on a search bound."""
    space = campaign.load_bounds(controller)
    counts = {}
    for s in seeds:
        best = load_yaml_mapping(campaign_dir(out, controller, s) / "best.yaml")
        for key, lo, hi in zip(space.keys, space.lower, space.upper):
            side = "lower" if best[key] == f32(lo) else "upper" if best[key] == f32(hi) else None
            if side:
                counts.setdefault(key, {"lower": 0, "upper": 0})[side] += 1
    return counts


def results(out: Path, controllers=CONTROLLERS, seeds=SEEDS) -> dict:
    flights = fly_robustness(out, controllers, seeds)
    return {
        "seed0": {c: best_summary(out, c, 0)["per_axis"] for c in controllers},
        "best_fitness": {c: {str(s): campaign_result(out, c, s)["best_fitness"]
                             for s in seeds} for c in controllers},
        "best_seed": {c: best_seed(out, c, seeds) for c in controllers},
        "mean_std": mean_std(out, controllers, seeds),
        "on_bounds": {c: on_bounds(out, c, seeds) for c in controllers},
        "outer_loop": fly_outer_loops(out, controllers, seeds),
        "robustness": {c: {slug: {"outcome": flights[(c, slug)]["outcome"],
                                  **{k: flights[(c, slug)][k] for k in INDEX_NAMES}}
                           for slug, _, _ in SCENARIOS} for c in controllers},
    }


# ---- the fair-comparison study (protocols a, b, c) --------------------------------------

STUDY_SCENARIOS = (*SCENARIOS, COMBINED)


def _by_fitness(out: Path, controller: str, seeds, protocol: str) -> list:
    """``seeds`` from the campaign that reached the lowest fitness up (the lowest seed on a tie)."""
    return sorted(seeds, key=lambda s: (campaign_result(out, controller, s, protocol)["best_fitness"], s))


def study_best_seed(out: Path, controller: str, seeds, protocol: str) -> int:
    """The seed whose campaign reached the lowest fitness (the lowest seed on a tie)."""
    return _by_fitness(out, controller, seeds, protocol)[0]


def study_flights(out: Path, controllers, seeds, protocol: str) -> dict:
    """{(controller, slug): summary} of each law's best gains under ``protocol`` flown on every
    check of ship_checks (the scenarios of STUDY_SCENARIOS and the analytic references; two real
    processes per flight; the summary holds the flight's metrics). Flights already made with
    these gains are kept; one of other gains (an added seed made another campaign the best) is
    flown again."""
    mission = missionfile.load_named(MISSION)
    flights = {}
    for c in controllers:
        s = study_best_seed(out, c, seeds, protocol)
        for slug, gains, scenario in ship_checks(_study_gains(out, c, s, protocol)):
            flights[(c, slug)] = _scenario_flight(out, mission, c, s, protocol, gains, scenario,
                                                  out / "study" / protocol / f"{c}-{slug}", figures=slug == "nominal")
    return flights


def _study_gains(out: Path, controller: str, seed: int, protocol: str) -> dict:
    """The gains the campaign's best flight flew; (a)'s committed flights name only kp and
    kd of the outer loop: the rest is eq 42's, as they flew it, not the FC's defaults now."""
    flown = json.loads((campaign_dir(out, controller, seed, protocol) / "best" / "summary.json").read_text())["gains"]
    return {**PAPER_OUTER_LOOP, **flown} if protocol == "a" else flown


def _scenario_flight(out: Path, mission, controller: str, seed: int, protocol: str, gains: dict, scenario,
                     d: Path, figures: bool = False) -> dict:
    """The summary (with metrics) of ``gains`` flown on ``scenario`` (slug, label, disturbances)
    in ``d``; flown only if ``d`` holds no finished flight of these gains. ``figures``: also the
    flight's figures (not its 2 MB CSV)."""
    slug, label, dist = scenario
    if not _flown_with(d, gains):
        say(f"[study {protocol}] {controller} (seed {seed} gains): {label}")
        vehicle = scenario_vehicle(out, slug, dist)
        summary, data = flying.fly_on_new_pair(mission, controller, gains, d / "fc-logs", 0.0,
                                               sim_args=("--vehicle", str(vehicle)))
        summary["metrics"] = flightlog.flight_metrics(data)
        if figures:
            flying.write_outputs(d, summary, data)
            (d / "flight.csv").unlink()   # 2 MB a flight; the figures stay, a re-run re-flies it
        else:
            flying.write_summary(d, summary)
        shutil.rmtree(d / "fc-logs", ignore_errors=True)
    return json.loads((d / "summary.json").read_text())


def ship_checks(gains: dict) -> list:
    """[(slug, gains flown, scenario)] a seed's gains must complete to be shipped: every
    scenario of STUDY_SCENARIOS, and the nominal figure-8 with the analytic references
    (POS_REF_MODE 1, which a user may switch to with the same gains)."""
    return ([(slug, gains, (slug, label, dist)) for slug, label, dist in STUDY_SCENARIOS]
            + [("analytic", {**gains, "POS_REF_MODE": 1}, ("nominal", "nominal, analytic references", {}))])


def shipped_seed(out: Path, controller: str, seeds, protocol: str) -> tuple[int, list]:
    """(seed, passed over) of the gains the flight controller ships from ``protocol``: the
    lowest fitness among the seeds whose best gains complete every check of ship_checks
    (none of the shipped gains may diverge under a disturbance, nor with the analytic
    references), and the [(seed, [check slugs not completed])] of the better seeds passed over
    for it. The best seed's flights are the study's (out/study/<protocol>/<law>-<slug>); another
    seed's are flown into out/study/<protocol>/candidates/. If no seed completes them all, the
    best seed."""
    mission = missionfile.load_named(MISSION)
    ranked = _by_fitness(out, controller, seeds, protocol)
    best = ranked[0]
    passed_over = []
    for s in ranked:
        gains = _study_gains(out, controller, s, protocol)
        failed = []
        for slug, flown_gains, scenario in ship_checks(gains):
            d = out / "study" / protocol / (f"{controller}-{slug}" if s == best else
                                            f"candidates/{controller}-seed{s}-{slug}")
            if not _scenario_flight(out, mission, controller, s, protocol, flown_gains, scenario, d)["completed"]:
                failed.append(slug)
        if not failed:
            return s, passed_over
        passed_over.append((s, failed))
    return best, passed_over


def _flown_with(d: Path, gains: dict) -> bool:
    """Whether ``d`` holds a finished flight of ``gains`` (the flight's summary may list more
    parameters: those the FC held at their defaults)."""
    path = d / "summary.json"
    if not path.exists():
        return False
    flown = json.loads(path.read_text()).get("gains", {})
    return all(flown.get(k) == v for k, v in gains.items())


def boundary_layer_offset(gains: dict, flight_time_s: float) -> float:
    """SMC's altitude boundary-layer offset ε4/K4 · mg/(mg + σ4) (m), held over the flight: the
    part of z's IAE it makes, offset × flight time (m·s)."""
    v = load_vehicle(DEFAULT_VEHICLE)
    mg = v.mass_kg * v.gravity_m_s2
    e = gains["SMC_EPS4"] / gains["SMC_K4"] * mg / (mg + gains["SMC_SIG4"])
    return e * flight_time_s


def _on_space_bounds(out: Path, controller: str, seeds, protocol: str) -> dict:
    space = protocol_setup(out, controller, protocol)[0]
    counts = {}
    for s in seeds:
        gains = _study_gains(out, controller, s, protocol)
        for name, lo, hi in zip(space.names, space.lower, space.upper):
            side = "lower" if gains[name] == f32(lo) else "upper" if gains[name] == f32(hi) else None
            if side:
                counts.setdefault(name, {"lower": 0, "upper": 0})[side] += 1
    return counts


def study_law(out: Path, controller: str, seeds, protocol: str, flights: dict) -> dict:
    bests = [json.loads((campaign_dir(out, controller, s, protocol) / "best" / "summary.json").read_text())
             for s in seeds]
    b = study_best_seed(out, controller, seeds, protocol)
    nominal = flights[(controller, "nominal")]
    per = nominal["per_axis"]

    def ms(values):
        return float(np.mean(values)), float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
    row = {
        "best_seed": b,
        "best_fitness": {str(s): campaign_result(out, controller, s, protocol)["best_fitness"] for s in seeds},
        "best": {**{k: {"xy": per["x"][k] + per["y"][k], "z": per["z"][k], "total": per["total"][k]}
                    for k in INDEX_NAMES}, **nominal["metrics"], "outcome": nominal["outcome"],
                 "gains": nominal["gains"]},
        "mean_std": {k: {"xy": ms([f["per_axis"]["x"][k] + f["per_axis"]["y"][k] for f in bests]),
                         "z": ms([f["per_axis"]["z"][k] for f in bests]),
                         "total": ms([f["per_axis"]["total"][k] for f in bests])} for k in INDEX_NAMES},
        "on_bounds": _on_space_bounds(out, controller, seeds, protocol),
        "analytic": {"outcome": flights[(controller, "analytic")]["outcome"],
                     "iae": flights[(controller, "analytic")]["iae"],
                     "rmse_3d_m": flights[(controller, "analytic")]["metrics"]["rmse_3d_m"]},
        "robustness": {slug: {"outcome": flights[(controller, slug)]["outcome"],
                              "iae": flights[(controller, slug)]["iae"],
                              "rmse_3d_m": flights[(controller, slug)]["metrics"]["rmse_3d_m"]}
                       for slug, _, _ in STUDY_SCENARIOS},
    }
    if controller == "smc":
        off = boundary_layer_offset(nominal["gains"], nominal["flight_time_s"])
        row["best"]["iae_without_offset"] = per["total"]["iae"] - off
        row["best"]["offset_iae"] = off
    return row


def claims(study: dict) -> dict:
    """{protocol: {index: laws ordered best first by the best flight's total}}; the paper
    claims SMC < backstepping < PID on all four."""
    out = {}
    for p, r in study.items():
        laws = r["laws"]
        out[p] = {k: sorted(laws, key=lambda c: laws[c]["best"][k]["total"]) for k in INDEX_NAMES}
    return out


def study(out: Path, controllers, seeds, protocols) -> dict:
    """The study's numbers for ``protocols`` (``seeds``: the same for all, or a dict per protocol)."""
    res = {}
    for p, ss in _seeds_of(seeds, protocols).items():
        flights = study_flights(out, controllers, ss, p)
        res[p] = {"protocol": PROTOCOL_TEXT[p], "references": "command filter (POS_REF_MODE 0)", "seeds": list(ss),
                  "laws": {c: study_law(out, c, ss, p, flights) for c in controllers}}
    return {"protocols": res, "claims": claims(res)}


def study_tables(st: dict) -> str:
    """The fair-comparison section's tables in Markdown."""
    parts = []
    head = ("| protocol | law | seeds | best seed | total IAE | x–y IAE | z IAE | total without SMC's offset | "
            "mean ± std total IAE | 3-D RMSE (mm) | saturated | max tilt (rad) | total IAE, analytic references |\n"
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    rows = [head]
    for p, r in st["protocols"].items():
        for c, L in r["laws"].items():
            b = L["best"]
            m, sd = L["mean_std"]["iae"]["total"]
            wo = _g(b["iae_without_offset"]) if "iae_without_offset" in b else "–"
            rows.append(f"| {p if c == next(iter(r['laws'])) else ''} | {c} | {len(r['seeds'])} | {L['best_seed']} | "
                        f"{_g(b['iae']['total'])} "
                        f"| {_g(b['iae']['xy'])} | {_g(b['iae']['z'])} | {wo} | {_g(m)} ± {_g(sd)} | "
                        f"{1000 * b['rmse_3d_m']:.2f} | {100 * b['saturated']:.2f} % | {b['tilt_max_rad']:.3f} | "
                        f"{_g(L['analytic']['iae'])}" + ("" if L["analytic"]["outcome"] == "COMPLETED"
                                                        else f" ({L['analytic']['outcome'].lower()})") + " |")
    parts.append("### Each protocol's best gains on the nominal figure-8\n\n" + "\n".join(rows))
    idx = ["| index | " + " | ".join(f"protocol {p}" for p in st["claims"]) + " |",
           "|---|" + "---|" * len(st["claims"])]
    for k in INDEX_NAMES:
        cells = []
        for p, order in st["claims"].items():
            o = order[k]
            holds = o == ["smc", "backstepping", "pid"] if len(o) == 3 else None
            cells.append(" < ".join(o) + ("" if holds is None else " (the paper's order)" if holds
                                          else " (SMC first)" if o[0] == "smc" else ""))
        idx.append(f"| {k.upper()} | " + " | ".join(cells) + " |")
    parts.append("### Which law wins each index (best flights' totals, lower first)\n\n" + "\n".join(idx))
    sc = [slug for slug, _, _ in STUDY_SCENARIOS]
    rob = ["| protocol | law | " + " | ".join(sc) + " |", "|---|---|" + "---:|" * len(sc)]
    for p, r in st["protocols"].items():
        for c, L in r["laws"].items():
            cells = []
            for slug in sc:
                f = L["robustness"][slug]
                cells.append(f"{_g(f['iae'])}" + ("" if f["outcome"] == "COMPLETED" else f" ({f['outcome'].lower()})"))
            rob.append(f"| {p if c == next(iter(r['laws'])) else ''} | {c} | " + " | ".join(cells) + " |")
    parts.append("### Robustness: total IAE of each protocol's best gains per scenario\n\n" + "\n".join(rob))
    bnd = ["| protocol | law | on a bound in the best of each seed (seeds at lower / upper) |", "|---|---|---|"]
    for p, r in st["protocols"].items():
        for c, L in r["laws"].items():
            hits = L["on_bounds"]
            bnd.append(f"| {p if c == next(iter(r['laws'])) else ''} | {c} | "
                       + (", ".join(f"{k} ({v['lower']}/{v['upper']})" for k, v in hits.items()) or "none") + " |")
    parts.append("### Parameters on their search bounds\n\n" + "\n".join(bnd))
    return "\n\n".join(parts) + "\n"


def tables(r: dict, seeds=SEEDS) -> str:
    """The Results section's tables in Markdown."""
    cs = list(r["seed0"])
    head = "| controller | axis | IAE | ISE | ITAE | ITSE |\n|---|---|---:|---:|---:|---:|"
    seed0 = [head]
    spread = [head]
    for c in cs:
        for a in AXES:
            first = c if a == "x" else ""
            seed0.append(f"| {first} | {a} | " + " | ".join(_g(r["seed0"][c][a][k]) for k in INDEX_NAMES) + " |")
            spread.append(f"| {first} | {a} | " + " | ".join(f"{_g(m)} ± {_g(s)}" for m, s in
                                                            (r["mean_std"][c][a][k] for k in INDEX_NAMES)) + " |")
    per_seed = ["| controller | " + " | ".join(f"seed {s}" for s in seeds) + " | best seed |",
                "|---|" + "---:|" * (len(seeds) + 1)]
    for c in cs:
        per_seed.append(f"| {c} | " + " | ".join(f"{r['best_fitness'][c][str(s)]:.4f}" for s in seeds)
                        + f" | {r['best_seed'][c]} |")
    rob = ["| controller | scenario | outcome | IAE | ISE | ITAE | ITSE |", "|---|---|---|---:|---:|---:|---:|"]
    for c in cs:
        for slug, label, _ in SCENARIOS:
            f = r["robustness"][c][slug]
            rob.append(f"| {c if slug == 'nominal' else ''} | {label} | {f['outcome'].lower().replace('_', ' ')} | "
                       + " | ".join(_g(f[k]) for k in INDEX_NAMES) + " |")
    bounds = ["| controller | gains on a search bound in the best of each seed (seeds at lower / upper) |", "|---|---|"]
    for c in cs:
        hits = r["on_bounds"][c]
        bounds.append(f"| {c} | " + (", ".join(f"{k} ({v['lower']}/{v['upper']})" for k, v in hits.items()) or "none")
                      + " |")
    keys = [f"{kp:g}/{kd:g}" for kp, kd in OUTER_LOOPS]
    outer = ["| controller | " + " | ".join(f"kp/kd = {k}" for k in keys) + " |", "|---|" + "---:|" * len(keys)]
    for c in cs:
        cells = []
        for k in keys:
            f = r["outer_loop"][c][k]
            cells.append(f"{f['iae']:.4f}" + ("" if f["outcome"] == "COMPLETED" else f" ({f['outcome'].lower()})"))
        outer.append(f"| {c} | " + " | ".join(cells) + " |")
    return ("### Seed 0: best gains of each controller\n\n" + "\n".join(seed0)
            + f"\n\n### Mean ± standard deviation over seeds {seeds[0]}–{seeds[-1]} (sample std, n = {len(seeds)})\n\n"
            + "\n".join(spread)
            + "\n\n### Best total IAE of each campaign\n\n" + "\n".join(per_seed)
            + "\n\n### Best gains on the search bounds\n\n" + "\n".join(bounds)
            + "\n\n### The outer loop's share: each law's best gains, total IAE with stiffer outer loops\n\n"
            + "\n".join(outer)
            + "\n\n### Robustness: each controller's best gains, true vehicle or sensors off-nominal\n\n"
            + "\n".join(rob) + "\n")


def figures(out: Path, r: dict, seeds=SEEDS) -> list[Path]:
    """Figs. 4–8 analogues from the nominal flights of the best gains, and PSO convergence."""
    from gcs import plots

    fig_dir = out / "figures"
    flights = {f"{c} (seed {r['best_seed'][c]})": flightlog.read(out / "robustness" / f"{c}-nominal" / "flight.csv")[0]
               for c in r["seed0"]}
    paths = plots.flight_figures(flights, fig_dir)
    for slug, label, _ in SCENARIOS[1:]:
        off = {c: flightlog.read(out / "robustness" / f"{c}-{slug}" / "flight.csv")[0] for c in r["seed0"]}
        paths.append(plots.errors(off, fig_dir / f"errors_{slug}.png", f"Tracking errors, {label}"))
    hist = {c: {s: campaign_result(out, c, s)["convergence"] for s in seeds}
            for c in r["seed0"]}
    paths.append(plots.convergence_by_controller(hist, fig_dir / "convergence.png"))
    paths.append(plots.index_bars(r["mean_std"], fig_dir / "indices_mean_std.png"))
    return paths


def gains_choice(out: Path, controller: str, seeds, protocol: str) -> tuple[int, list]:
    """(seed, passed over) whose gains fc/gains/ takes from ``protocol``: (a)'s best flight,
    or a study protocol's shipped_seed."""
    return (best_seed(out, controller, seeds), []) if protocol == "a" else shipped_seed(out, controller, seeds, protocol)


def default_gains(out: Path, controller: str, seeds, protocol: str, choice: tuple[int, list]) -> str:
    """fc/gains/<controller>.yaml text holding the gains of campaign ``choice`` (gains_choice's
    (seed, passed over)) of ``protocol``, one key per line with its unit (the float32 values
    flown, written exactly)."""
    s, passed_over = choice
    d = campaign_dir(out, controller, s, protocol)
    best = load_yaml_mapping(d / "best.yaml")
    fit = campaign_result(out, controller, s, protocol)["best_fitness"]
    specs = {p.key: p for p in section_params(controller)}
    outer = {p.key: p for p in section_params(OUTER_LOOP)}
    what = "the paper's protocol (a)" if protocol == "a" else f"protocol {protocol}: {PROTOCOL_TEXT[protocol]}"
    which = "" if protocol == "a" else " whose gains complete every robustness scenario"
    lines = [f"# {controller}: PSO-tuned by `python -m gcs reproduce`, {what}: the best of seeds "
             f"{', '.join(map(str, seeds))}{which} (seed {s}, fitness {fit:.6f} on the figure-8);"]
    lines += [f"# passed over: seed {p} (fitness {campaign_result(out, controller, p, protocol)['best_fitness']:.6f}"
              f", did not complete: {', '.join(failed)});" for p, failed in passed_over]
    lines += [f"# results/{d.parent.name}/{controller}-seed{s}/. Bounds and their reasons: gcs/bounds/."]
    for key, value in best.items():
        if key == "outer_loop":
            lines.append("outer_loop:   # shared outer loop (eq 41-42)" + (", not tuned by the paper's PSO"
                                                                         if protocol == "a" else ", tuned with the law"))
            lines += [f"  {k}: {float(v)!r}   # {outer[k].unit}" + ("" if protocol == "a" else f", {outer[k].doc}")
                      for k, v in value.items() if protocol != "a" or k in ("kp", "kd")]
        elif key != "controller":
            lines.append(f"{key}: {float(value)!r}   # {specs[key].unit}, {specs[key].doc}")
    return "\n".join(lines) + "\n"


def reproduce(out: Path, workers: int, controllers=CONTROLLERS, seeds=SEEDS, scheduler: str | None = None,
              pso: dict = PAPER_PSO, protocols=PROTOCOLS, study_seeds: dict | None = None) -> dict:
    """Everything of the Results section into ``out``; returns what results.json holds.
    ``pso`` other than the paper's (10 × 50) is for smoke tests. The paper's protocol (a)
    is always run; ``protocols`` adds the fair-comparison study's, with ``seeds`` or, for a
    study not yet flown in full, the seeds of ``study_seeds`` {protocol: seeds}; "o" adds
    the optimizers' comparison at equal budget (gcs.optimizer_study, on protocol b's
    parameters: ``pso``'s budget and a tenth of its iterations)."""
    compare = "o" in protocols
    if compare:
        from gcs import optimizer_study

        optimizer_study.check_installed()   # before hours of campaigns, not after
    protocols = tuple(dict.fromkeys(("a", *(p for p in protocols if p != "o"))))
    seeds_by = {p: (study_seeds or {}).get(p, seeds) for p in (*protocols, "o")}
    timing = run_campaigns(out, controllers, seeds_by, workers, scheduler, pso, protocols)
    r = results(out, controllers, seeds)
    figures(out, r, seeds)
    text = tables(r, seeds)
    if protocols != ("a",):
        r["study"] = study(out, controllers, seeds_by, protocols)
        text += "\n## The fair comparison\n\n" + study_tables(r["study"])
        study_figures(out, r["study"], seeds_by)
    if compare:
        budgets = optimizer_study.budgets_for(pso)
        timing.update(optimizer_study.run(out, controllers, seeds_by["o"], workers, budgets, pso,
                                          scheduler=scheduler))
        r["optimizers"] = optimizer_study.results(out, controllers, seeds_by["o"], budgets, pso)
        text += "\n## Optimizers at equal budget\n\n" + optimizer_study.tables(r["optimizers"])
        optimizer_study.figures(out, r["optimizers"])
    # the flight controller's defaults: the best of (c) once it has every seed, else of (a)
    shipped = "c" if "c" in protocols and tuple(seeds_by["c"]) == tuple(seeds) else "a"
    (out / "gains").mkdir(exist_ok=True)
    r["shipped"] = {}
    for c in controllers:
        s, passed_over = choice = gains_choice(out, c, seeds_by[shipped], shipped)
        (out / "gains" / f"{c}.yaml").write_text(default_gains(out, c, seeds_by[shipped], shipped, choice))
        r["shipped"][c] = {"protocol": shipped, "seed": s, "passed_over": [list(p) for p in passed_over]}
    (out / "results.md").write_text(text)
    timing_path = out / "timing.json"
    done = json.loads(timing_path.read_text()) if timing_path.exists() else {}
    done.update({k: round(v, 1) for k, v in timing.items()})
    timing_path.write_text(json.dumps(done, indent=2, sort_keys=True) + "\n")
    (out / "results.json").write_text(json.dumps(r, indent=2, sort_keys=True) + "\n")
    return r


def study_figures(out: Path, st: dict, seeds_by: dict) -> list[Path]:
    """Convergence of every protocol's campaigns."""
    from gcs import plots

    fig_dir = out / "figures"
    paths = []
    for p, r in st["protocols"].items():
        hist = {c: {s: campaign_result(out, c, s, p)["convergence"] for s in seeds_by[p]} for c in r["laws"]}
        paths.append(plots.convergence_by_controller(hist, fig_dir / f"convergence_{p}.png"))
    return paths


def check(committed: Path, controllers=CONTROLLERS, out: Path = Path("runs/check")) -> list[str]:
    """Re-fly each controller's committed seed-0 best gains on two real processes; the
    lines of its seed-0 rows that differ from ``committed``/results.json (none: it holds)."""
    mission = missionfile.load_named(MISSION)
    recorded = json.loads((committed / "results.json").read_text())["seed0"]
    diffs: list = []
    for c in controllers:
        before = len(diffs)
        gains = flying.gains_params(c, campaign_dir(committed, c, 0) / "best.yaml")
        summary, _ = flying.fly_on_new_pair(mission, c, gains, out / c / "fc-logs")
        shutil.rmtree(out / c, ignore_errors=True)
        for a in AXES:
            for k in INDEX_NAMES:
                got, want = summary["per_axis"][a][k], recorded[c][a][k]
                if got != want:
                    diffs.append(f"{c} {a} {k}: flown {got!r}, committed {want!r}")
        say(f"{c}: seed-0 best gains re-flown, total IAE {summary['iae']:.6f} "
            f"({'same' if len(diffs) == before else 'DIFFERENT'})")
    return diffs


def compare(a: dict, b: dict) -> list[str]:
    """Where two results.json differ (paths of the differing numbers)."""
    diffs = []

    def walk(x, y, path):
        if isinstance(x, dict) and isinstance(y, dict):
            for k in sorted(set(x) | set(y)):
                walk(x.get(k), y.get(k), f"{path}.{k}" if path else k)
        elif x != y:
            diffs.append(f"{path}: {x!r} vs {y!r}")
    walk(json.loads(json.dumps(a)), json.loads(json.dumps(b)), "")
    return diffs
