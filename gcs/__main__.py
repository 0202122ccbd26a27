"""``python -m gcs``: the ground station. Every subcommand speaks MAVLink only.

  launch   start a simulator + flight controller pair for QGC, MAVProxy or MAVSDK
  export   write a mission as a QGroundControl .plan or a QGC WPL 110 .waypoints file
  upload   upload a mission (.yaml, .plan, .waypoints) to a flight controller
  fly      fly a mission and print IAE, ISE, ITAE, ITSE (launches its own pair by default)
  tune     PSO tuning campaign: repeated missions on parallel pairs, resumable
  report   compare finished flights or campaigns (Markdown table, overlaid figures)
  reproduce  the paper's comparison end to end (15 campaigns, robustness, tables, figures),
           or --check: re-fly the committed seed-0 best gains against the committed table
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from datetime import datetime
from pathlib import Path

from quadlib.config import ConfigError
from quadlib.params import CONTROLLERS


def _positive_int(text: str) -> int:
    v = int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def _gains(controller: str, path: str | None) -> dict:
    from gcs.fly import gains_params

    return {} if path is None else gains_params(controller, path)


def _key(args):
    """The signing key of --signing-key FILE, or None."""
    from quadlib.signing import read_key

    return read_key(args.signing_key) if args.signing_key else None


def cmd_launch(args) -> int:
    from gcs.processes import Pair, free_instance, ports

    instance = args.instance if args.instance is not None else free_instance()
    n, e, d = (float(v) for v in args.start_ned.split(","))
    signed = ("--signing-key", args.signing_key) if _key(args) else ()
    pair = Pair(instance, args.controller, (n, e, d), args.speedup, Path(args.log_dir),
                sim_args=("--exit-with-parent",), fc_args=("--exit-with-parent", *signed))
    try:   # from here on, Ctrl-C at any moment stops both children
        pair.start()
        _, gcs_port, fc_port = ports(instance)
        print(f"instance {instance}: simulator udp 127.0.0.1:{ports(instance)[0]}, flight controller "
              f"({args.controller})")
        print(f"  ground stations: it sends to udp 127.0.0.1:{gcs_port} and answers on udp port {fc_port}")
        print(f"  QGroundControl: listens on {gcs_port} by default (instance 0)")
        print(f"  MAVProxy:       mavproxy.py --master=udpin:127.0.0.1:{gcs_port}")
        print(f"  MAVSDK:         udpin://0.0.0.0:{gcs_port}")
        if signed:
            print("  signing:        commands must be signed; in MAVProxy: signing key <the passphrase in "
                  f"{args.signing_key}>")
        print("Ctrl-C stops both.", flush=True)
        while pair.alive():
            time.sleep(0.2)
        print("a child process exited; stopping", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    finally:
        pair.stop()


def cmd_export(args) -> int:
    from gcs import missionfile

    mission = missionfile.load(args.mission)
    out = Path(args.output)
    (missionfile.export_plan if args.format == "plan" else missionfile.export_waypoints)(mission, out)
    print(f"wrote {out}: {len(mission.items)} items")
    return 0


def cmd_upload(args) -> int:
    from gcs import missionfile
    from gcs.link import Link
    from quadlib import mission as M

    mission = missionfile.load(args.mission)
    link = Link(args.connect, timeout_s=args.timeout, signing_key=_key(args))
    try:
        result = link.upload(mission.items)
    finally:
        link.close()
    from pymavlink.dialects.v20 import common as mav

    entry = mav.enums["MAV_MISSION_RESULT"].get(result)
    print(f"MISSION_ACK: {entry.name if entry else result} ({len(mission.items)} items)")
    return 0 if result == M.ACCEPTED else 1


def cmd_fly(args) -> int:
    from gcs import fly, missionfile
    from gcs.link import Link

    mission = missionfile.load(args.mission)
    gains = _gains(args.controller, args.gains)
    out = Path(args.out) if args.out else Path("runs") / f"fly-{args.controller}-{datetime.now():%Y%m%d-%H%M%S}"
    if args.connect:
        link = Link(args.connect, timeout_s=20, signing_key=_key(args))
        try:
            summary, data = fly.fly(link, mission, args.controller, gains)
        finally:
            link.close()
    else:
        summary, data = fly.fly_on_new_pair(mission, args.controller, gains, out / "fc-logs", args.speedup,
                                            signing_key_file=args.signing_key)
    fly.write_outputs(out, summary, data)
    print(f"{args.controller}: {summary['outcome'].lower().replace('_', ' ')}, {summary['flight_time_s']:.2f} s "
          f"of flight in {summary['wall_time_s']:.2f} s of wall time")
    print(fly.table(summary))
    print(f"summary, log and figures in {out}/")
    return 0 if summary["completed"] else 1


def cmd_tune(args) -> int:
    from gcs import campaign, missionfile
    from gcs.pso import PSOConfig

    mission = missionfile.load(args.mission)
    space = campaign.load_bounds(args.controller, args.bounds)
    cfg = PSOConfig(particles=args.particles, iterations=args.iterations, inertia=args.inertia,
                    cognitive=args.cognitive, social=args.social, seed=args.seed)
    workers = args.workers or os.cpu_count() or 1
    out = Path(args.out)
    pool, where = None, f"{workers} pairs"
    if args.scheduler:
        from gcs import cluster
        try:
            pool = cluster.DaskPool(args.scheduler, args.controller, mission)
        except campaign.CampaignError as exc:
            print(f"gcs: {exc}", file=sys.stderr)
            return 1
        where = f"the Dask cluster at {args.scheduler} ({pool.threads()} worker threads)"
    print(f"tuning {args.controller}: {len(space.keys)} gains, {cfg.particles} particles x {cfg.iterations} "
          f"iterations = {cfg.particles * cfg.iterations} missions on {where}, seed {cfg.seed}", flush=True)
    try:
        result = campaign.run(args.controller, mission, space, cfg, out, workers, resume=args.resume, pool=pool)
    except KeyboardInterrupt:
        print(f"interrupted; finished trials are in {out}/trials.jsonl — continue with --resume", file=sys.stderr)
        return 130
    except campaign.CampaignError as exc:
        print(f"gcs: {exc}", file=sys.stderr)
        return 1
    print(f"best total IAE {result['best_fitness']:.6g}; gains in {out}/best.yaml "
          f"({result['trials_flown_now']} missions flown now)")
    return 0


def cmd_report(args) -> int:
    from gcs import report

    out = Path(args.out)
    print(report.report([Path(p) for p in args.runs], out))
    print(f"\nreport.md and figures in {out}/")
    return 0


def cmd_reproduce(args) -> int:
    from gcs import reproduce
    from gcs.campaign import CampaignError

    controllers = tuple(args.controllers.split(","))
    bad = [c for c in controllers if c not in CONTROLLERS]
    if bad:
        print(f"gcs: --controllers: unknown {', '.join(bad)} (choose from {', '.join(CONTROLLERS)})", file=sys.stderr)
        return 2
    committed = Path(args.results)
    if args.check:
        diffs = reproduce.check(committed, controllers)
        for d in diffs:
            print(f"DIFFERENT {d}")
        print("the committed seed-0 rows hold" if not diffs else f"{len(diffs)} numbers differ from {committed}")
        return 0 if not diffs else 1
    try:
        seeds = tuple(int(s) for s in args.seeds.split(","))
    except ValueError:
        print(f"gcs: --seeds: expected comma-separated integers, got {args.seeds!r}", file=sys.stderr)
        return 2
    out = Path(args.out)
    t0 = time.monotonic()
    try:
        r = reproduce.reproduce(out, args.workers or os.cpu_count() or 1, controllers, seeds, args.scheduler,
                                dict(particles=args.particles, iterations=args.iterations))
    except KeyboardInterrupt:
        print(f"interrupted; run the same command again to continue (finished work is kept in {out}/)",
              file=sys.stderr)
        return 130
    except CampaignError as exc:
        print(f"gcs: {exc}", file=sys.stderr)
        return 1
    print((out / "results.md").read_text())
    print(f"tables in {out}/results.md, numbers in {out}/results.json, figures in {out}/figures/ "
          f"({(time.monotonic() - t0) / 60:.1f} min now)")
    if (committed / "results.json").exists() and out.resolve() != committed.resolve():
        diffs = reproduce.compare(r, json.loads((committed / "results.json").read_text()))
        print(f"identical to {committed}/results.json, bit for bit" if not diffs
              else f"{len(diffs)} numbers differ from {committed}/results.json, e.g. {diffs[0]}")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m gcs", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("launch", help="start a simulator + flight controller pair")
    s.add_argument("--instance", type=int)
    s.add_argument("--controller", choices=CONTROLLERS, default="smc")
    s.add_argument("--speedup", type=float, default=1.0, help="1 = real time (default), 0 = as fast as possible")
    s.add_argument("--start-ned", default="0,3,0", help="initial position N,E,D in m (default: the figure-8 start)")
    s.add_argument("--log-dir", default="runs/fc")
    s.add_argument("--signing-key", metavar="FILE",
                   help="the FC obeys only writes signed with the passphrase in FILE (MAVLink 2 signing)")
    s.set_defaults(func=cmd_launch)
    s = sub.add_parser("export", help="write a .plan or .waypoints file")
    s.add_argument("mission")
    s.add_argument("--format", choices=["plan", "waypoints"], required=True)
    s.add_argument("-o", "--output", required=True)
    s.set_defaults(func=cmd_export)
    s = sub.add_parser("upload", help="upload a mission")
    s.add_argument("mission")
    s.add_argument("--connect", required=True, help="e.g. udpin:127.0.0.1:14550")
    s.add_argument("--timeout", type=float, default=10.0)
    s.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing with the passphrase in FILE")
    s.set_defaults(func=cmd_upload)
    s = sub.add_parser("fly", help="fly a mission and print the indices")
    s.add_argument("mission")
    s.add_argument("--controller", choices=CONTROLLERS, default="smc")
    s.add_argument("--gains", help="gains YAML (as fc/gains/*.yaml or a campaign's best.yaml)")
    s.add_argument("--connect", help="fly an already running flight controller, e.g. udpin:127.0.0.1:14550")
    s.add_argument("--speedup", type=float, default=0.0, help="0 = as fast as possible (default), 1 = real time")
    s.add_argument("--out", help="output folder (default runs/fly-<controller>-<time>)")
    s.add_argument("--signing-key", metavar="FILE", help="sign with the passphrase in FILE (and, for the pair "
                                                         "fly starts, make its FC require it)")
    s.set_defaults(func=cmd_fly)
    s = sub.add_parser("tune", help="PSO tuning campaign (paper section 4)")
    s.add_argument("--controller", choices=CONTROLLERS, required=True)
    s.add_argument("--mission", default="missions/figure8.yaml", help="fitness mission (default the figure-8)")
    s.add_argument("--particles", type=_positive_int, default=10)
    s.add_argument("--iterations", type=_positive_int, default=50)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--workers", type=_positive_int, help="parallel pairs (default: one per CPU core)")
    s.add_argument("--scheduler", help="fly the trials on a Dask cluster, e.g. tcp://HOST:8786 "
                                       "(needs the cluster extra; --workers is then ignored)")
    s.add_argument("--bounds", help="search bounds YAML (default gcs/bounds/<controller>.yaml)")
    s.add_argument("--inertia", type=float, default=0.6, help="lambda of eq 43 (default 0.6)")
    s.add_argument("--cognitive", type=float, default=1.8, help="r1 of eq 43 (default 1.8)")
    s.add_argument("--social", type=float, default=1.8, help="r2 of eq 43 (default 1.8)")
    s.add_argument("--out", required=True)
    s.add_argument("--resume", action="store_true", help="continue the campaign in --out")
    s.set_defaults(func=cmd_tune)
    s = sub.add_parser("report", help="compare finished flights or campaigns")
    s.add_argument("runs", nargs="+", help="folders of gcs fly (summary.json) or gcs tune (best/)")
    s.add_argument("--out", default="runs/report")
    s.set_defaults(func=cmd_report)
    s = sub.add_parser("reproduce", help="the paper's comparison end to end, or --check the committed rows")
    s.add_argument("--out", default="runs/reproduce", help="where everything goes (default runs/reproduce)")
    s.add_argument("--controllers", default=",".join(CONTROLLERS), help="comma-separated (default all three)")
    s.add_argument("--seeds", default="0,1,2,3,4", help="comma-separated PSO seeds (default 0,1,2,3,4)")
    s.add_argument("--workers", type=_positive_int, help="parallel pairs per campaign (default: one per core)")
    s.add_argument("--scheduler", help="fly the campaigns on a Dask cluster (see tune)")
    s.add_argument("--particles", type=_positive_int, default=10, help="10, the paper's (smaller: smoke tests)")
    s.add_argument("--iterations", type=_positive_int, default=50, help="50, the paper's (smaller: smoke tests)")
    s.add_argument("--check", action="store_true", help="only re-fly the committed seed-0 best gains and compare")
    s.add_argument("--results", default="results", help="the committed results (default results/)")
    s.set_defaults(func=cmd_reproduce)
    args = p.parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, RuntimeError) as exc:
        print(f"gcs: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
