"""``python -m gcs``: the ground station. Every subcommand speaks MAVLink only.

  launch   start a simulator + flight controller pair for QGC, MAVProxy or MAVSDK
  export   write a mission as a QGroundControl .plan or a QGC WPL 110 .waypoints file
  upload   upload a mission (.yaml, .plan, .waypoints) to a flight controller
  fly      fly a mission and print IAE, ISE, ITAE, ITSE (launches its own pair by default)
  tune     tuning campaign (PSO, CMA-ES, Optuna): repeated missions on parallel pairs, resumable
  report   compare finished flights or campaigns (Markdown table, overlaid figures)
  forkserver  keep sitl's and fc's code loaded: each pair a command starts with
           QUADTUNE_FORKSERVER exported is forked from it in milliseconds
  reproduce  the paper's comparison end to end (15 campaigns, robustness, tables, figures),
           or --check: re-fly the committed seed-0 best gains against the committed table

exit status: 0 done; 1 the run failed (a flight not completed, a command or upload refused by
the vehicle, a link or pair that failed, a port in use); 2 bad usage or a bad input file;
130 interrupted (Ctrl-C; for launch, Ctrl-C is its normal end: 0)
"""
from __future__ import annotations

import os
import sys

# `gcs fly` with a fork server exported runs in a child of it, which has this module's imports
# (numpy, pymavlink, gcs) and matplotlib loaded: this process only relays (quadlib.forkserver.run_here)
if __name__ == "__main__" and sys.argv[1:2] == ["fly"]:
    from quadlib import forkserver, lifecycle

    if lifecycle.LAUNCHER is None:        # not already the server's child
        _relayed = forkserver.run_here("gcs", sys.argv[1:])   # None: no server (or it refuses), fly here
        if _relayed is not None:
            sys.exit(_relayed)

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from datetime import datetime  # noqa: E402
from pathlib import Path  # noqa: E402

from quadlib.config import ConfigError  # noqa: E402
from quadlib.lifecycle import wait_through_interrupt  # noqa: E402
from quadlib.params import CONTROLLERS  # noqa: E402
from gcs.optimizers import OPTIMIZERS  # noqa: E402
from quadlib.indices import INDEX_NAMES  # noqa: E402

DEFAULT_MISSION = "missions/figure8.yaml"     # shipped in the package too (gcs/missions/)
DEFAULT_CONTROLLER = "smc"

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def _whole(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def _positive_int(text: str) -> int:
    v = _whole(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def _instance(text: str) -> int:
    from gcs.processes import MAX_INSTANCE

    v = _whole(text)
    if not 0 <= v < MAX_INSTANCE:
        raise argparse.ArgumentTypeError(f"must be from 0 to {MAX_INSTANCE - 1}, got {v}")
    return v


def _speedup(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"must be 0 (as fast as possible) or a positive factor, got {text}")
    return v


def _ned(text: str) -> tuple:
    try:
        n, e, d = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N,E,D in metres, got {text!r}") from None
    if not all(math.isfinite(v) for v in (n, e, d)):
        raise argparse.ArgumentTypeError(f"expected finite N,E,D in metres, got {text!r}")
    return (n, e, d)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("quadtune")
    except PackageNotFoundError:
        return "(not installed: run pip install -e . in the checkout)"


def _mission(path: str):
    from gcs import missionfile

    return missionfile.load_named(path)


def _controller_and_gains(args) -> tuple[str, dict]:
    """The law to fly and its gains: --controller, else the gains file's own ``controller:``
    (a campaign's best.yaml names it; fc/gains/*.yaml do not), else smc; a file naming
    another law than --controller is refused in one line."""
    from gcs.fly import gains_params
    from quadlib.config import load_yaml_mapping

    if args.gains is None:
        return args.controller or DEFAULT_CONTROLLER, {}
    named = load_yaml_mapping(args.gains).get("controller")
    if named is not None and (not isinstance(named, str) or named not in CONTROLLERS):
        raise ConfigError(f"{args.gains}: controller: {named!r} is not one of {', '.join(CONTROLLERS)}")
    if args.controller and named and args.controller != named:
        raise ConfigError(f"{args.gains}: controller: the file holds {named} gains, not {args.controller}: "
                          f"leave --controller out or pass --controller {named}")
    controller = args.controller or named or DEFAULT_CONTROLLER
    return controller, gains_params(controller, args.gains)


def _link(url: str, timeout_s: float, key):
    """A Link to ``url``; a port that cannot be opened (in use, not this machine's) is a
    LinkError in one line, not a traceback."""
    from gcs.link import Link, LinkError

    import errno

    try:
        return Link(url, timeout_s=timeout_s, signing_key=key)
    except OSError as exc:
        hint = (" (is another ground station or gcs listening on that port?)" if exc.errno == errno.EADDRINUSE
                else "")
        raise LinkError(f"cannot open {url}: {exc.strerror or exc}{hint}") from None


def _key(args):
    """The signing key of --signing-key FILE, or None."""
    from quadlib.signing import read_key

    return read_key(args.signing_key) if args.signing_key else None


def connect_lines(instance: int) -> list[str]:
    """How each ground station reaches the FC of ``instance`` (it sends to 14550 + 10·I)."""
    from gcs.processes import ports

    _, gcs_port, _ = ports(instance)
    if gcs_port == 14550:
        qgc = "nothing to do: its default UDP link listens on 14550"
    else:
        qgc = (f"its default link listens on 14550, not {gcs_port}: Application Settings > Comm Links > "
               f"Add, type UDP, port {gcs_port}, then Connect")
    return [f"  QGroundControl: {qgc}",
            f"  MAVProxy:       mavproxy.py --master=udpin:127.0.0.1:{gcs_port}",
            f"  MAVSDK:         add_any_connection(\"udpin://0.0.0.0:{gcs_port}\")",
            f"  pymavlink:      mavutil.mavlink_connection(\"udpin:127.0.0.1:{gcs_port}\")"]


def cmd_launch(args) -> int:
    from gcs.processes import FIRST_FLY_INSTANCE, Pair, claim_instance, ports

    claim = None
    if args.instance is None:
        instance, claim = claim_instance(FIRST_FLY_INSTANCE)
    else:
        instance = args.instance   # exactly this one: a busy instance is refused by the FC itself
    signed = ("--signing-key", args.signing_key) if _key(args) else ()
    pair = Pair(instance, args.controller, args.start_ned, args.speedup, Path(args.log_dir),
                sim_args=("--exit-with-parent",), fc_args=("--exit-with-parent", *signed), echo=sys.stderr)
    try:   # from here on, Ctrl-C at any moment stops both children
        pair.start()
        sim_port, gcs_port, fc_port = ports(instance)
        pace = "real time" if args.speedup == 1 else ("as fast as it goes" if args.speedup == 0
                                                      else f"{args.speedup:g}x real time")
        print(f"instance {instance}: simulator udp 127.0.0.1:{sim_port}, flight controller ({args.controller}), "
              f"{pace}")
        print(f"  the flight controller sends to udp 127.0.0.1:{gcs_port} and answers on udp port {fc_port}")
        print("\n".join(connect_lines(instance)))
        if signed:
            print("  signing:        commands must be signed; in MAVProxy: signing key <the passphrase in "
                  f"{args.signing_key}>")
        print("Its own lines (fc: ..., sitl: ...) follow on stderr. Ctrl-C stops both.", flush=True)
        while pair.alive():
            time.sleep(0.2)
        print("gcs: a child process exited; stopping", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        return EXIT_OK
    finally:
        pair.stop()
        if claim is not None:
            os.close(claim)


def cmd_export(args) -> int:
    from gcs import missionfile

    mission = _mission(args.mission)
    out = Path(args.output)
    (missionfile.export_plan if args.format == "plan" else missionfile.export_waypoints)(mission, out)
    print(f"wrote {out}: {len(mission.items)} items")
    return 0


def cmd_upload(args) -> int:
    from quadlib import mission as M

    mission = _mission(args.mission)
    link = _link(args.connect, args.timeout, _key(args))
    try:
        result = link.upload(mission.items)
    finally:
        link.close()
    from pymavlink.dialects.v20 import common as mav

    entry = mav.enums["MAV_MISSION_RESULT"].get(result)
    print(f"MISSION_ACK: {entry.name if entry else result} ({len(mission.items)} items)")
    return EXIT_OK if result == M.ACCEPTED else EXIT_FAILED


def cmd_fly(args) -> int:
    from gcs import fly

    marks = [("start", time.perf_counter())]   # timing.json: where the command's time went
    mission = _mission(args.mission)
    controller, gains = _controller_and_gains(args)
    key = _key(args)
    out = Path(args.out) if args.out else Path("runs") / f"fly-{controller}-{datetime.now():%Y%m%d-%H%M%S}"
    if args.connect:
        link = _link(args.connect, 20, key)
        try:
            summary, data = fly.fly(link, mission, controller, gains)
        finally:
            link.close()
        fly.write_outputs(out, summary, data)
    else:
        def started(pair) -> None:
            marks.append(("pair_up", time.perf_counter()))
            print(f"flying {mission.source} with {controller} on instance {pair.instance}", flush=True)
            if not pair.forked:        # else the fork server draws the figures (fly.write_outputs)
                fly.prefetch_plots()   # matplotlib's import on the CPU the flight leaves free

        def flown(summary, data) -> None:
            marks.append(("flown", time.perf_counter()))
            fly.write_outputs(out, summary, data, parallel=True)
            marks.append(("written", time.perf_counter()))
        summary, data = fly.fly_on_new_pair(mission, controller, gains, out / "fc-logs", args.speedup,
                                            signing_key_file=args.signing_key, first_instance=args.instance,
                                            on_start=started, after=flown)
        marks.append(("stopped", time.perf_counter()))
        fly.write_timing(out, marks, summary["wall_time_s"])
    print(f"{controller}: {summary['outcome'].lower().replace('_', ' ')}, {summary['flight_time_s']:.2f} s "
          f"of flight in {summary['wall_time_s']:.2f} s of wall time")
    print(fly.table(summary))
    print(f"summary, log and figures in {out}/")
    return EXIT_OK if summary["completed"] else EXIT_FAILED


def cmd_tune(args) -> int:
    from gcs import campaign, objective, optimizers

    mission = _mission(args.mission)
    space = campaign.load_bounds(args.controller, args.bounds, args.params)
    fixed = campaign.parse_fixed(args.controller, args.set)
    clash = [n for n in fixed if n in space.names]
    if clash:
        raise ConfigError(f"--set: {clash[0]} is also tuned (--params): set it or tune it")
    goal = objective.Objective(index=args.index, weights=objective.parse_weights(args.weights), effort=args.effort,
                               saturation=args.saturation, limits=objective.parse_limits(args.limit),
                               robust=args.robust)
    scenarios = tuple(campaign.Scenario.load(f) for f in args.scenarios or ())
    if args.robust != "mean" and not scenarios:
        raise ConfigError("--robust: needs --scenarios (the vehicle files the gains are flown on)")
    cfg = optimizers.config(args.optimizer, args.particles, args.iterations, args.seed,
                            pso=dict(inertia=args.inertia, cognitive=args.cognitive, social=args.social),
                            sigma0=args.sigma0, storage=args.storage)
    workers = args.workers or os.cpu_count() or 1
    out = Path(args.out)
    pool, where = None, f"{workers} pairs" + (" per scenario" if scenarios else "")
    if args.scheduler:
        from gcs import cluster
        try:
            pool = cluster.DaskPool(args.scheduler, args.controller, mission,
                                    vehicles=tuple(sc.file for sc in scenarios) or (None,))
        except campaign.CampaignError as exc:
            print(f"gcs: {exc}", file=sys.stderr)
            return EXIT_FAILED
        where = f"the Dask cluster at {args.scheduler} ({pool.threads()} worker threads)"
    n_sc = max(1, len(scenarios))
    on = f" x {n_sc} scenarios ({', '.join(sc.name for sc in scenarios)}, {args.robust})" if scenarios else ""
    print(f"tuning {args.controller} with {args.optimizer}: {len(space.keys)} parameters ({', '.join(space.names)}), "
          f"{cfg.particles} candidates x {cfg.iterations} iterations{on} = {cfg.particles * cfg.iterations * n_sc} "
          f"missions on "
          f"{where}, seed {cfg.seed}; minimising {goal.describe()}"
          + (f"; fixed {', '.join(f'{k}={v:g}' for k, v in fixed.items())}" if fixed else ""), flush=True)
    try:
        result = campaign.run(args.controller, mission, space, cfg, out, workers, resume=args.resume, pool=pool,
                              first_instance=args.instance, objective=goal, scenarios=scenarios, fixed=fixed)
    except KeyboardInterrupt:
        print(f"gcs: interrupted; finished trials are in {out}/trials.jsonl — continue with --resume",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except campaign.CampaignError as exc:
        print(f"gcs: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(f"best {goal.describe()} {result['best_fitness']:.6g}; gains in {out}/best.yaml "
          f"({result['trials_flown_now']} missions flown now)")
    return EXIT_OK


def cmd_bench(args) -> int:
    """``python -m harness.bench`` with the same arguments (the bench lives in harness/, the
    one package that may see every process's internals; gcs starts it as a process)."""
    import subprocess

    rest = args.bench_args[1:] if args.bench_args[:1] == ["--"] else args.bench_args
    return wait_through_interrupt(subprocess.Popen([sys.executable, "-m", "harness.bench", *rest]))


def cmd_forkserver(args) -> int:
    from gcs.processes import PRELOAD
    from quadlib import forkserver

    path = args.socket or forkserver.private_socket()
    if args.socket and os.path.exists(path):
        print(f"gcs: {path} exists: another fork server's socket, or remove it", file=sys.stderr)
        return EXIT_USAGE

    def announce(_):
        print(f"export {forkserver.ENV_VAR}={path}\n(its pairs start in milliseconds in every shell that "
              f"exports that; Ctrl-C stops it)", flush=True)
    try:
        return forkserver.serve(path, list(PRELOAD), watch_stdin=False, announce=announce)
    finally:
        if args.socket is None:
            forkserver.remove_private(path)


def cmd_report(args) -> int:
    from gcs import report

    out = Path(args.out)
    print(report.report([Path(p) for p in args.runs], out))
    print(f"\nreport.md and figures in {out}/")
    return EXIT_OK


def cmd_reproduce(args) -> int:
    from gcs import reproduce
    from gcs.campaign import CampaignError

    controllers = tuple(args.controllers.split(","))
    bad = [c for c in controllers if c not in CONTROLLERS]
    if bad:
        print(f"gcs: --controllers: unknown {', '.join(bad)} (choose from {', '.join(CONTROLLERS)})", file=sys.stderr)
        return EXIT_USAGE
    protocols = tuple(args.protocols.split(","))
    known = (*reproduce.PROTOCOLS, "o")
    bad = [p for p in protocols if p not in known]
    if bad:
        print(f"gcs: --protocols: unknown {', '.join(bad)} (choose from {', '.join(known)})", file=sys.stderr)
        return EXIT_USAGE
    committed = Path(args.results)
    if args.check:
        diffs = reproduce.check(committed, controllers)
        for d in diffs:
            print(f"DIFFERENT {d}")
        print("the committed seed-0 rows hold" if not diffs else f"{len(diffs)} numbers differ from {committed}")
        return EXIT_OK if not diffs else EXIT_FAILED
    try:
        seeds = tuple(int(s) for s in args.seeds.split(","))
    except ValueError:
        print(f"gcs: --seeds: expected comma-separated integers, got {args.seeds!r}", file=sys.stderr)
        return EXIT_USAGE
    out = Path(args.out)
    t0 = time.monotonic()
    try:
        r = reproduce.reproduce(out, args.workers or os.cpu_count() or 1, controllers, seeds, args.scheduler,
                                dict(particles=args.particles, iterations=args.iterations), protocols)
    except KeyboardInterrupt:
        print(f"gcs: interrupted; run the same command again to continue (finished work is kept in {out}/)",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except CampaignError as exc:
        print(f"gcs: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print((out / "results.md").read_text())
    print(f"tables in {out}/results.md, numbers in {out}/results.json, figures in {out}/figures/ "
          f"({(time.monotonic() - t0) / 60:.1f} min now)")
    if (committed / "results.json").exists() and out.resolve() != committed.resolve():
        diffs = reproduce.compare(r, json.loads((committed / "results.json").read_text()))
        print(f"identical to {committed}/results.json, bit for bit" if not diffs
              else f"{len(diffs)} numbers differ from {committed}/results.json, e.g. {diffs[0]}")
    return EXIT_OK


class _Help(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Keeps the description's layout and shows each option's default (none for options
    whose default is 'not given' or a flag's off)."""

    def _get_help_string(self, action):
        if action.default is None or isinstance(action.default, bool):
            return action.help
        return super()._get_help_string(action)


def parser() -> argparse.ArgumentParser:
    from gcs.processes import FIRST_CAMPAIGN_INSTANCE, FIRST_FLY_INSTANCE

    p = argparse.ArgumentParser(prog="python -m gcs", description=__doc__, formatter_class=_Help)
    p.add_argument("--version", action="version", version=f"quadtune {_version()}",
                   help="print the installed quadtune version and exit")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help: str):
        return sub.add_parser(name, help=help, description=help, formatter_class=_Help)

    def signing(s, text: str):
        s.add_argument("--signing-key", metavar="FILE", help=text)

    s = command("launch", "start a simulator + flight controller pair for QGroundControl, MAVProxy or MAVSDK")
    s.add_argument("--instance", type=_instance, metavar="I",
                   help="exactly this instance (ports 14550+10·I, 18570+10·I, 9002+10·I); "
                        "default: the first free one from 0 up, claimed")
    s.add_argument("--controller", choices=CONTROLLERS, default=DEFAULT_CONTROLLER, help="the law the FC flies")
    s.add_argument("--speedup", type=_speedup, default=1.0, help="simulated time per wall time: 1 real time, "
                                                                 "0 as fast as possible")
    s.add_argument("--start-ned", type=_ned, default="0,3,0", metavar="N,E,D",
                   help="initial position in m, local NED (the default: the figure-8's start)")
    s.add_argument("--log-dir", default="runs/fc", help="where the FC writes each flight's log")
    signing(s, "the FC obeys only writes signed with the passphrase in FILE (MAVLink 2 signing)")
    s.set_defaults(func=cmd_launch)

    s = command("export", "write a mission as a QGroundControl .plan or a QGC WPL 110 .waypoints file")
    s.add_argument("mission", help="mission file (.yaml, .plan, .waypoints)")
    s.add_argument("--format", choices=["plan", "waypoints"], required=True, help="the file format to write")
    s.add_argument("-o", "--output", required=True, metavar="FILE", help="the file to write")
    s.set_defaults(func=cmd_export)

    s = command("upload", "upload a mission (.yaml, .plan, .waypoints) to a running flight controller")
    s.add_argument("mission", help="mission file (.yaml, .plan, .waypoints)")
    s.add_argument("--connect", required=True, metavar="URL", help="pymavlink address, e.g. udpin:127.0.0.1:14550")
    s.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the FC's HEARTBEAT")
    signing(s, "MAVLink 2 signing with the passphrase in FILE")
    s.set_defaults(func=cmd_upload)

    s = command("fly", "fly a mission and print IAE, ISE, ITAE, ITSE")
    s.add_argument("mission", nargs="?", default=DEFAULT_MISSION, help="mission file (.yaml, .plan, .waypoints)")
    s.add_argument("--controller", choices=CONTROLLERS,
                   help=f"the law to fly; default: the one the --gains file names, else {DEFAULT_CONTROLLER}")
    s.add_argument("--gains", metavar="FILE", help="gains YAML (as fc/gains/*.yaml or a campaign's best.yaml); "
                                                   "default: the FC's own")
    s.add_argument("--connect", metavar="URL", help="fly an already running flight controller, e.g. "
                                                    "udpin:127.0.0.1:14550; default: start a pair")
    s.add_argument("--instance", type=_instance, default=FIRST_FLY_INSTANCE, metavar="I",
                   help="the pair fly starts takes the first free instance from I up, claimed")
    s.add_argument("--speedup", type=_speedup, default=0.0, help="simulated time per wall time for the pair fly "
                                                                 "starts: 0 as fast as possible, 1 real time")
    s.add_argument("--out", metavar="DIR", help="output folder; default: runs/fly-<controller>-<time>")
    signing(s, "sign with the passphrase in FILE (and, for the pair fly starts, make its FC require it)")
    s.set_defaults(func=cmd_fly)

    s = command("tune", "tuning campaign (PSO as in paper section 4, or CMA-ES, Optuna): repeated missions on "
                        "parallel pairs, resumable")
    s.add_argument("--controller", choices=CONTROLLERS, required=True, help="the law to tune")
    s.add_argument("--mission", default=DEFAULT_MISSION, metavar="FILE", help="the fitness mission")
    s.add_argument("--optimizer", choices=OPTIMIZERS, default="pso", help="pso (the paper's), cmaes (the cma "
                   "package), optuna-tpe, optuna-cmaes (Optuna's samplers); all but pso need the optimizers extra")
    s.add_argument("--particles", type=_positive_int, default=10, help="candidates per iteration (PSO's swarm "
                   "size, CMA-ES's population, Optuna's batch)")
    s.add_argument("--iterations", type=_positive_int, default=50, help="iterations (batches of --particles "
                   "missions each)")
    s.add_argument("--seed", type=int, default=0, help="the optimizer's random seed (the result depends only on it)")
    s.add_argument("--sigma0", type=float, metavar="FRACTION", help="cmaes: initial step as a fraction of each "
                   "parameter's search range (default 0.25)")
    s.add_argument("--storage", metavar="sqlite:///FILE", help="optuna-*: also record the study in this Optuna "
                   "storage as trials land, for optuna-dashboard")
    s.add_argument("--workers", type=_positive_int, help="parallel local pairs; default: one per CPU core")
    s.add_argument("--instance", type=_instance, default=FIRST_CAMPAIGN_INSTANCE, metavar="I",
                   help="local pairs take the first free instances from I up, claimed")
    s.add_argument("--scheduler", metavar="URL", help="fly the trials on a Dask cluster, e.g. tcp://HOST:8786 "
                                                      "(needs the cluster extra; --workers and --instance are "
                                                      "then ignored)")
    s.add_argument("--bounds", metavar="FILE", help="search bounds YAML; default: gcs/bounds/<controller>.yaml")
    s.add_argument("--params", nargs="+", metavar="NAME", help="parameters to tune by MAVLink name or glob "
                   "('SMC_*' POS_KP POS_KD POS_FILT_W), each bounded in --bounds; default: the law's own gains there")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="a parameter held for every trial "
                   "(e.g. POS_REF_MODE=1); repeat for more")
    s.add_argument("--index", choices=INDEX_NAMES, default="iae", help="the index scored (eq 45-48)")
    s.add_argument("--weights", metavar="X,Y,Z", help="per-axis weights of the index; default 1,1,1 (the total)")
    s.add_argument("--effort", type=float, default=0.0, metavar="W",
                   help="add W x the flight's control effort (mean of sum of squared rotor-command rates, 1/s^2)")
    s.add_argument("--saturation", type=float, default=0.0, metavar="W",
                   help="add W x the fraction of control periods with a rotor at 0 or at its maximum")
    s.add_argument("--limit", action="append", metavar="NAME=VALUE", help="a physical limit: tilt=RAD, "
                   "tilt_rate=RAD_S, saturation=FRACTION; past it a flight scores 100 x (1 + excess/limit) more")
    s.add_argument("--scenarios", nargs="+", metavar="VEHICLE", help="vehicle files the simulator flies each "
                   "candidate on (robust fitness; the FC keeps its model); default: the simulator's own vehicle")
    s.add_argument("--robust", choices=("mean", "worst"), default="mean", help="how scenarios' fitness combine")
    s.add_argument("--inertia", type=float, help="pso: lambda of eq 43 (default 0.6)")
    s.add_argument("--cognitive", type=float, help="pso: r1 of eq 43 (default 1.8)")
    s.add_argument("--social", type=float, help="pso: r2 of eq 43 (default 1.8)")
    s.add_argument("--out", required=True, metavar="DIR", help="the campaign's folder (trials.jsonl, best.yaml, ...)")
    s.add_argument("--resume", action="store_true", help="continue the campaign in --out")
    s.set_defaults(func=cmd_tune)

    s = command("report", "compare finished flights or campaigns (Markdown table, overlaid figures)")
    s.add_argument("runs", nargs="+", metavar="DIR", help="folders of gcs fly (summary.json) or gcs tune (best/)")
    s.add_argument("--out", default="runs/report", metavar="DIR", help="where report.md and the figures go")
    s.set_defaults(func=cmd_report)

    s = command("forkserver", "keep the simulator's and flight controller's code loaded in one process: "
                              "every pair a gcs command (or any caller of quadlib.forkserver.spawn) starts "
                              "while QUADTUNE_FORKSERVER names its socket is forked from it in milliseconds, not "
                              "started in a new interpreter (~1.6 s each)")
    s.add_argument("--socket", metavar="PATH", help="the Unix socket to listen on (default: a new private "
                                                    "directory's); printed as the line to export")
    s.set_defaults(func=cmd_forkserver)

    s = command("bench", "what the system costs, against its own floor (README Speed): python -m harness.bench")
    s.add_argument("bench_args", nargs=argparse.REMAINDER, metavar="...",
                   help="harness.bench's own options (python -m harness.bench --help lists them)")
    s.set_defaults(func=cmd_bench)

    s = command("reproduce", "the paper's comparison end to end, or --check the committed rows")
    s.add_argument("--out", default="runs/reproduce", metavar="DIR", help="where everything goes")
    s.add_argument("--controllers", default=",".join(CONTROLLERS), help="comma-separated")
    s.add_argument("--seeds", default="0,1,2,3,4", help="comma-separated PSO seeds")
    s.add_argument("--workers", type=_positive_int, help="parallel pairs per campaign; default: one per core")
    s.add_argument("--scheduler", metavar="URL", help="fly the campaigns on a Dask cluster (see tune)")
    s.add_argument("--particles", type=_positive_int, default=10, help="the paper's 10 (smaller: smoke tests)")
    s.add_argument("--iterations", type=_positive_int, default=50, help="the paper's 50 (smaller: smoke tests)")
    s.add_argument("--protocols", default="a,b,c,o", help="the study's protocols, comma-separated: a the paper's "
                   "(always run), b outer loop and filter tuned with each law, c b with physical limits and robust "
                   "fitness, o the four optimizers on b's parameters at 500 and 50 missions (README Results)")
    s.add_argument("--check", action="store_true", help="only re-fly the committed seed-0 best gains and compare")
    s.add_argument("--results", default="results", metavar="DIR", help="the committed results")
    s.set_defaults(func=cmd_reproduce)
    return p


def main(argv=None) -> int:
    """Run one subcommand; every failure is one line on stderr and the exit status of the
    module docstring (argparse's own usage errors exit 2 too)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["bench"] and argv[1:2] not in (["-h"], ["--help"], ["--"]):
        argv = ["bench", "--", *argv[1:]]   # every option after it is the bench's own
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"gcs: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("gcs: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except RuntimeError as exc:   # gcs.link.LinkError, gcs.campaign.CampaignError, a pair that would not start
        print(f"gcs: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:
        where = f": {exc.filename}" if exc.filename else ""
        print(f"gcs: {exc.strerror or exc}{where}", file=sys.stderr)
        return EXIT_FAILED


def _as_relayed() -> None:
    """In a fork server's child that runs a relayed command (run_here): Ctrl-C raising
    KeyboardInterrupt, as in any interpreter (the server's children start with SIGINT's
    default action, which would end us at once, our pair left running); stdout and stderr
    made anew on the asker's descriptors as its interpreter would make them (the server's
    objects were made for the server's streams: a pipe, or none), unbuffered under
    PYTHONUNBUFFERED; and a Ctrl-C of ours when the asker dies, so nothing runs on after it."""
    import io
    import signal

    from quadlib import lifecycle

    signal.signal(signal.SIGINT, signal.default_int_handler)
    unbuffered = bool(os.environ.get("PYTHONUNBUFFERED"))
    for fd, name, errors in ((1, "stdout", "strict"), (2, "stderr", "backslashreplace")):
        raw = open(fd, "wb", buffering=0, closefd=False)
        setattr(sys, name, io.TextIOWrapper(raw if unbuffered else io.BufferedWriter(raw), errors=errors,
                                            line_buffering=fd == 2 or raw.isatty(), write_through=unbuffered))
    lifecycle.exit_with_parent(lambda: os.kill(os.getpid(), signal.SIGINT))


if __name__ == "__main__":
    from quadlib import lifecycle as _lifecycle

    if _lifecycle.LAUNCHER is not None:
        _as_relayed()
    sys.exit(main())
