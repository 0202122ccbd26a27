"""``python -m harness.bench``: what the lockstep loop costs, measured against its own limit.

1. the in-process loop (harness.fly_mission: same dynamics, same FC flight core, same
   rates, no sockets, no MAVLink) flying the mission;
2. the full system (sitl + fc processes, lockstep over UDP, this GCS driving the
   mission), flight wall time and, apart, the start-up cost of the processes;
3. their ratio; 4. campaign throughput with 1 worker and with one per core;
5. where a control step's time goes. Every figure is the median of the repetitions with
min and max. The two flights must give bit-identical logs, or the benchmark fails.

It lives in harness/, the one place that may see every process's internals (the step
breakdown times the simulator's and the FC's own hot paths); it drives the full system
as the ground station does, through gcs.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from gcs import fly as flying
from gcs.link import Link
from gcs.missionfile import Mission
from gcs.processes import Pair, claim_instance
from quadlib import flightlog


class BenchError(RuntimeError):
    pass


def stats(values) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "n": len(values)}


def in_process(mission: Mission, controller: str):
    from fc.param_store import ParamStore
    from harness.closed_loop import fly_mission
    from quadlib.vehicle import load_vehicle

    v = load_vehicle()
    t0 = time.perf_counter()
    f = fly_mission(v, v, ParamStore(controller), mission.items, mission.home,
                    start_position_m=(*mission.start_m, 0.0))
    return time.perf_counter() - t0, np.asarray(f.rows, dtype=float)


def _in_process_walls(mission: Mission, controller: str, repeat: int) -> list[float]:
    in_process(mission, controller)   # numba's cache loads on the first flight of a process
    return [in_process(mission, controller)[0] for _ in range(repeat)]


def machine_efficiency(mission: Mission, controller: str, workers: int, repeat: int) -> float:
    """What this machine gives ``workers`` independent CPU-bound processes: the in-process
    loop's median wall time alone over its median with ``workers`` copies running at once
    (1 on a machine whose cores do not slow each other down). The yardstick for the
    campaign's parallel efficiency."""
    import multiprocessing

    alone = statistics.median(_in_process_walls(mission, controller, repeat))
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        runs = pool.starmap(_in_process_walls, [(mission, controller, repeat)] * workers)
    return alone / statistics.median(w for r in runs for w in r)


def step_breakdown(mission: Mission, controller: str, steps: int = 2000) -> dict:
    """Per control step, µs, on the processes' own hot paths run in one process: the
    simulator's period (LockstepServer, compiled in flight) split into physics (its RK4
    steps, timed again alone) and codec; the FC's decode, flight step and encode."""
    from fc.control import ControlModel
    from fc.executor import mission_plan
    from fc.flight import Flight
    from fc.param_store import ParamStore
    from quadlib import frames, simlink, wire
    from quadlib.vehicle import load_vehicle
    from sitl import kernel, telemetry
    from sitl.server import LockstepServer, ServerOptions
    from sitl.world import SimVehicle

    v = load_vehicle()
    store = ParamStore(controller)
    server = LockstepServer(SimVehicle(v, start_position_m=(*mission.start_m, 0.0)), None, ServerOptions(),
                            log=sys.stderr)
    sent = []
    server._send = sent.append
    server._send_state()
    sim = server.vehicle
    ctl = store.make_controller(ControlModel.from_params(v), 1.0 / server.opt.control_hz)
    flight = None
    fc_end = wire.FcEnd(simlink.new_mavlink(1, 1))
    t_phys = t_sim = t_ctl = t_codec = 0.0
    pc = time.perf_counter
    n, h = server._steps
    for k in range(steps):
        a = pc()
        _, s = fc_end.read(sent[-1])
        b = pc()
        if flight is None:
            flight = Flight(ctl, mission_plan(mission.items, mission.home, frames.pos_ned_to_enu(*s.pos_ned_m),
                                              store.speeds()), store.limits(), 0)
        controls = flight.step(s)
        c = pc()
        answer = fc_end.controls(s.time_usec, controls)
        d = pc()
        if flight.outcome is not None:
            steps = k + 1
            break
        x = sim.x.copy()
        cmd = np.array(sim.saturate(telemetry.rotor_command(sim, controls)))
        e = pc()
        kernel.rk4_steps(x, cmd, h, *sim.kernel_constants, n)
        f = pc()
        server.handle_datagram(answer, ("127.0.0.1", 0))
        g = pc()
        t_codec += (b - a) + (d - c)
        t_ctl += c - b
        t_phys += f - e
        t_sim += g - f
    return {"physics_us": 1e6 * t_phys / steps, "control_us": 1e6 * t_ctl / steps,
            "mavlink_codec_us": 1e6 * (t_codec + t_sim - t_phys) / steps}


def full_system(mission: Mission, controller: str, repeat: int, out: Path, key_file: Path | None = None,
                pairs: int | None = None):
    """(start-up seconds of ``pairs`` (default ``repeat``) pairs, wall seconds of ``repeat``
    flights on the first one, their logs). Start-up: from launching both processes to a
    connected link. ``key_file``: the FC requires MAVLink 2 signing with it, the link signs."""
    from quadlib import signing

    key = signing.read_key(key_file) if key_file else None
    fc_args = ("--signing-key", str(key_file)) if key_file else ()
    instance, claim = claim_instance(300)
    startups, walls, logs = [], [], []
    try:
        for k in range(repeat if pairs is None else pairs):
            t0 = time.perf_counter()
            pair = Pair(instance, controller, mission.start_ned, 0.0, out / "fc-logs", fc_args=fc_args).start()
            try:
                link = Link(pair.url, timeout_s=30, signing_key=key)
                startups.append(time.perf_counter() - t0)
                for _ in range(repeat if k == 0 else 0):
                    summary, data = flying.fly(link, mission, controller)
                    walls.append(summary["wall_time_s"])
                    logs.append(data)
                link.close()
            finally:
                pair.stop()
    finally:
        os.close(claim)
    return startups, walls, logs


def signing_cost(mission: Mission, controller: str, repeat: int, out: Path, rounds: int = 3) -> dict:
    """What MAVLink 2 signing costs (README, Speed).

    1. The ground-station link signed, as ``--signing-key`` makes it (the FC then signs all
       its telemetry and checks every write): full-system flights without and with a key,
       ``rounds`` rounds of ``repeat`` flights each, alternated, on one pair each; wall
       time per control step. The logs must be bit-identical to the unsigned flight's.
    2. The simulator link is not signed (loopback, between the two processes of one pair,
       guarded by the driver rule); what signing it would add to a lockstep step: the
       simulator signs its state datagram (two frames), the FC checks both and signs its
       controls frame, the simulator checks that: four SHA-256 signatures per step, timed
       on the real frames with hashlib, and with pymavlink's own ``sign_packet``."""
    import hashlib

    from pymavlink.dialects.v20 import common as mavlink

    from quadlib import signing, simlink, wire
    from quadlib.vehicle import load_vehicle
    from sitl.server import LockstepServer, ServerOptions
    from sitl.world import SimVehicle

    out.mkdir(parents=True, exist_ok=True)
    key_file = out / "bench-signing.key"
    key_file.write_text("quadtune-bench-passphrase\n")
    walls = {"unsigned": [], "signed": []}
    logs = []
    for _ in range(rounds):
        for name, kf in (("unsigned", None), ("signed", key_file)):
            _, w, lg = full_system(mission, controller, repeat, out, kf, pairs=1)
            walls[name] += w
            logs += lg
    for lg in logs[1:]:
        if not np.array_equal(lg, logs[0]):
            raise BenchError("a signed flight did not fly the unsigned flight's bits")
    steps = len(logs[0])
    per_step = {k: stats([1e6 * w / steps for w in v]) for k, v in walls.items()}
    # 2: the frames of one lockstep step
    v = load_vehicle()
    server = LockstepServer(SimVehicle(v, start_position_m=(*mission.start_m, 0.0)), None, ServerOptions(),
                            log=sys.stderr)
    sent = []
    server._send = sent.append
    server._send_state()
    state = sent[-1]
    fc_end = wire.FcEnd(simlink.new_mavlink(1, 1))
    _, sample = fc_end.read(state)
    controls = fc_end.controls(sample.time_usec, (0.25, 0.25, 0.25, 0.25))
    codec = mavlink.MAVLink(None)
    frames = [bytes(m.get_msgbuf()) for m in codec.parse_buffer(state)] + [bytes(controls)]
    key = signing.key_from_passphrase("quadtune-bench-passphrase")
    tail = bytes(7)
    n = 20000
    hash_us, pymav_us = [], []
    signer = mavlink.MAVLink(None)
    signing.enable(signer, key)
    msgs = [codec.parse_buffer(f)[0] for f in frames]
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            for f in frames:
                hashlib.sha256(key + f + tail).digest()
            hashlib.sha256(key + frames[-1] + tail).digest()   # the fourth: the controls frame, checked
        hash_us.append(1e6 * (time.perf_counter() - t0) / n)
        t0 = time.perf_counter()
        for _ in range(n // 10):
            for m, f in zip(msgs + msgs[-1:], frames + frames[-1:]):
                m._msgbuf = bytearray(f)
                m.sign_packet(signer)
        pymav_us.append(1e6 * (time.perf_counter() - t0) / (n // 10))
    return {"gcs_link_step_us": per_step, "flights_each": len(walls["signed"]), "control_steps": steps,
            "bit_identical": True, "frame_bytes": [len(f) for f in frames],
            "sim_link_hashlib_us_per_step": stats(hash_us), "sim_link_pymavlink_us_per_step": stats(pymav_us)}


def signing_table(r: dict) -> str:
    f = lambda s: f"{s['median']:.2f} ({s['min']:.2f}–{s['max']:.2f})"  # noqa: E731
    g = r["gcs_link_step_us"]
    return "\n".join([
        f"MAVLink 2 signing, {r['flights_each']} flights each, {r['control_steps']} control steps, bit-identical: yes",
        f"{'full system, unsigned':<40} {f(g['unsigned'])} µs per control step",
        f"{'full system, FC with --signing-key':<40} {f(g['signed'])} µs per control step",
        f"{'sim link if signed: 4 SHA-256 (hashlib)':<40} {f(r['sim_link_hashlib_us_per_step'])} µs per step "
        f"(frames of {', '.join(map(str, r['frame_bytes']))} bytes)",
        f"{'  the same with pymavlink sign_packet':<40} {f(r['sim_link_pymavlink_us_per_step'])} µs per step"])


def campaign_throughput(mission: Mission, controller: str, workers: int, missions: int, out: Path,
                        batches: int = 1) -> list[float]:
    """Missions per minute once the pairs are up, ``workers`` pairs in parallel (a campaign's
    pool): one figure per batch of ``missions``, all on the same pairs."""
    from gcs.campaign import LocalPool

    pool = LocalPool(controller, mission, workers, out / "campaign-logs")
    try:
        for pairs in pool.workers:
            pairs[0].start()
        rates = []
        for _ in range(batches):
            t0 = time.perf_counter()
            pool.fly([(k, {}) for k in range(missions)], 300.0, lambda key, summary: None)
            rates.append(60.0 * missions / (time.perf_counter() - t0))
        return rates
    finally:
        pool.close()


def run(mission: Mission, controller: str = "smc", repeat: int = 3, campaign_missions: int = 8,
        workers: int | None = None, out: Path = Path("runs/bench")) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    workers = workers or os.cpu_count() or 1
    ip = [in_process(mission, controller) for _ in range(repeat)]
    ip_walls = [w for w, _ in ip]
    startups, fs_walls, fs_logs = full_system(mission, controller, repeat, out)
    ref = ip[0][1]
    for log in fs_logs + [d for _, d in ip]:
        if not np.array_equal(log, ref):
            raise BenchError("the full system and the in-process loop did not fly bit-identical logs")
    flight_s = float(ref[-1, 0])
    idx = flightlog.log_indices(ref)["total"]
    one = campaign_throughput(mission, controller, 1, campaign_missions, out, repeat)
    many = campaign_throughput(mission, controller, workers, campaign_missions * workers, out, repeat)
    machine = machine_efficiency(mission, controller, workers, repeat)
    runs = [step_breakdown(mission, controller) for _ in range(3)]
    step = {k: min(r[k] for r in runs) for k in runs[0]}   # the least disturbed of three passes
    fs_step_us = 1e6 * statistics.median(fs_walls) / len(ref)
    step["socket_and_scheduling_us"] = fs_step_us - sum(step.values())
    step["full_system_step_us"] = fs_step_us
    result = {
        "mission": mission.source, "controller": controller, "flight_time_s": flight_s, "control_steps": len(ref),
        "indices": idx, "bit_identical": True,
        "in_process": {"wall_s": stats(ip_walls), "rtf": stats([flight_s / w for w in ip_walls])},
        "full_system": {"wall_s": stats(fs_walls), "rtf": stats([flight_s / w for w in fs_walls]),
                        "startup_s": stats(startups)},
        "ratio_full_to_in_process": statistics.median(fs_walls) / statistics.median(ip_walls),
        "campaign": {"workers": workers, "missions_per_min_1": stats(one), "missions_per_min_n": stats(many),
                     "parallel_efficiency": statistics.median(many) / (workers * statistics.median(one)),
                     "machine_efficiency": machine,
                     "paper_campaign_500_min": 500.0 / statistics.median(many)},
        "step_breakdown_us": step,
    }
    return result


def table(r: dict) -> str:
    ip, fs, c = r["in_process"], r["full_system"], r["campaign"]
    f = lambda s, fmt="{:.3f}": f"{fmt.format(s['median'])} ({fmt.format(s['min'])}–{fmt.format(s['max'])})"  # noqa: E731
    lines = [
        f"mission {r['mission']}, {r['controller']}, {r['flight_time_s']:.2f} s simulated, {r['control_steps']} control steps",
        f"{'in-process loop':<34} wall {f(ip['wall_s'])} s   real-time factor {f(ip['rtf'], '{:.1f}')}",
        f"{'full system (2 processes, UDP)':<34} wall {f(fs['wall_s'])} s   real-time factor {f(fs['rtf'], '{:.1f}')}",
        f"{'  process start-up (once a pair)':<34} {f(fs['startup_s'])} s",
        f"{'full / in-process':<34} {r['ratio_full_to_in_process']:.2f}",
        f"{'campaign, 1 worker':<34} {f(c['missions_per_min_1'], '{:.1f}')} missions/min",
        f"{'campaign, ' + str(c['workers']) + ' workers':<34} {f(c['missions_per_min_n'], '{:.1f}')} missions/min   "
        f"parallel efficiency {c['parallel_efficiency']:.2f}",
        f"{'  the machine, same load':<34} {c['workers']} in-process loops at once: efficiency "
        f"{c['machine_efficiency']:.2f}",
        f"{'  500 missions (paper campaign)':<34} {c['paper_campaign_500_min']:.1f} min",
        "per control step (µs): " + ", ".join(f"{k.replace('_us', '')} {v:.1f}" for k, v in r["step_breakdown_us"].items()),
        f"bit-identical logs: yes; total IAE {r['indices']['iae']:.6f}",
    ]
    return "\n".join(lines)


def write_json(r: dict, path: Path) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(r, indent=2) + "\n")


def main(argv=None) -> int:
    from gcs import missionfile
    from quadlib.config import ConfigError
    from quadlib.params import CONTROLLERS

    p = argparse.ArgumentParser(prog="python -m harness.bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mission", default="missions/figure8.yaml")
    p.add_argument("--controller", choices=CONTROLLERS, default="smc")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--campaign-missions", type=int, default=6, help="missions per worker (default 6)")
    p.add_argument("--workers", type=int, help="parallel pairs (default: one per core)")
    p.add_argument("--json", help="also write the figures as JSON")
    p.add_argument("--out", default="runs/bench")
    p.add_argument("--signing", action="store_true", help="only what MAVLink 2 signing costs (signing_cost)")
    args = p.parse_args(argv)
    if args.repeat < 1 or args.campaign_missions < 1 or (args.workers is not None and args.workers < 1):
        p.error("--repeat, --campaign-missions and --workers must be positive")
    try:
        mission = missionfile.load(args.mission)
        if args.signing:
            r = signing_cost(mission, args.controller, args.repeat, Path(args.out))
            print(signing_table(r))
            if args.json:
                write_json(r, Path(args.json))
            return 0
        r = run(mission, args.controller, args.repeat, args.campaign_missions, args.workers, Path(args.out))
    except ConfigError as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 2
    except BenchError as exc:
        print(f"bench: benchmark failed: {exc}", file=sys.stderr)
        return 1
    print(table(r))
    if args.json:
        write_json(r, Path(args.json))
    return 0


if __name__ == "__main__":
    sys.exit(main())
