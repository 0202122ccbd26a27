"""``python -m harness.bench``: what the lockstep loop costs, measured against its own limit.

1. the in-process loop (harness.fly_mission: same dynamics, same FC flight core, same
   rates, no sockets, no MAVLink) flying the mission;
2. the full system (sitl + fc processes, lockstep over UDP, this GCS driving the
   mission), flight wall time and, apart, the start-up cost of the processes;
3. their ratio, and the link's cost per step (full − in-process) against the bare loopback
   hand-over of two processes on one CPU, the link's floor; 4. campaign throughput with 1
   worker and with one per core; 5. where a control step's time goes; 6. `gcs fly` end to
   end, by phase; 7. how the cost grows: µs per control step at control rates 250, 500,
   1000 Hz and physics rates 1, 2, 4 kHz, wall time for the mission at 1x, 2x, 4x its
   duration, campaign throughput for 1 .. CPUs workers and on a local Dask cluster
   (``--figure bench.png`` draws them). Every figure is the median of the repetitions with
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
from quadlib import forkserver
from gcs.link import link_after
from gcs.missionfile import Mission
from gcs.processes import Pair, claim_instance
from quadlib import flightlog


class BenchError(RuntimeError):
    pass


def stats(values) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "n": len(values)}


def in_process(mission: Mission, controller: str, control_hz: float | None = None, physics_hz: float | None = None):
    """(wall seconds, log array) of one in-process flight, at the default rates or those given."""
    from fc.param_store import ParamStore
    from harness.closed_loop import fly_mission
    from quadlib.simlink import CONTROL_HZ, PHYSICS_HZ
    from quadlib.vehicle import load_vehicle

    v = load_vehicle()
    t0 = time.perf_counter()
    f = fly_mission(v, v, ParamStore(controller), mission.items, mission.home,
                    start_position_m=(*mission.start_m, 0.0), control_hz=control_hz or CONTROL_HZ,
                    physics_hz=physics_hz or PHYSICS_HZ)
    return time.perf_counter() - t0, np.asarray(f.rows, dtype=float)


def _in_process_walls(mission: Mission, controller: str, repeat: int) -> list[float]:
    in_process(mission, controller)   # numba's cache loads on the first flight of a process
    return [in_process(mission, controller)[0] for _ in range(repeat)]


def machine_efficiency(mission: Mission, controller: str, workers: int, repeat: int) -> float:
    """What this machine gives ``workers`` independent CPU-bound processes: the in-process
    loop's median wall time alone over its median with ``workers`` copies running at once
    (1 on a machine whose cores do not slow each other down). The yardstick for the
    campaign's parallel efficiency. Three flights at least each way: one flight alone, as
    ``--repeat 1`` would time it, read anywhere from 1.0 to 2.5 on this kind of machine."""
    import multiprocessing

    repeat = max(repeat, 3)
    alone = statistics.median(_in_process_walls(mission, controller, repeat))
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        runs = pool.starmap(_in_process_walls, [(mission, controller, repeat)] * workers)
    return alone / statistics.median(w for r in runs for w in r)


def step_breakdown(mission: Mission, controller: str, steps: int = 2000) -> dict:
    """Per control step, µs, on the processes' own hot paths run in one process: the
    simulator's period (LockstepServer, compiled in flight) split into physics (its RK4
    steps, timed again alone) and codec; the FC's decode, flight step and encode, as its loop
    runs them off a spline leg (quadlib.wire.FcEnd.parse, Flight.step_state, FcEnd.controls;
    on one the loop makes the three one call, fc.lockstep.answer_leg, which cannot be split)."""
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
        _, stamp = fc_end.parse(sent[-1])     # as the FC's loop: the frame into an array, answered from it
        b = pc()
        if flight is None:
            s = fc_end.sample(stamp)
            flight = Flight(ctl, mission_plan(mission.items, mission.home, frames.pos_ned_to_enu(*s.pos_ned_m),
                                              store.speeds()), store.limits(), 0)
            b = pc()
        st = fc_end.state
        controls = flight.step_state(stamp, st, st[14] == simlink.ON_GROUND, st[13] == simlink.QUALITY_CRASHED)
        c = pc()
        answer = fc_end.controls(stamp, controls)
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
                pairs: int | None = None, sim_args: tuple = (), fc_args: tuple = (), cpu: int | None = -1,
                cpu_time: list | None = None):
    """(start-up seconds of ``pairs`` (default ``repeat``) pairs, wall seconds of ``repeat``
    flights on the first one, their logs). Start-up: from launching both processes to a
    connected link. ``key_file``: the FC requires MAVLink 2 signing with it, the link signs;
    ``sim_args``, ``fc_args``: more options of the two processes (rates); ``cpu``: as Pair's
    (-1: pinned to one CPU as gcs pins them; None: unpinned, each spinning on its socket);
    ``cpu_time``: gets, per flight, {process: (user, system) CPU seconds} of each process."""
    from quadlib import signing

    key = signing.read_key(key_file) if key_file else None
    fc_args = (*fc_args, *(("--signing-key", str(key_file)) if key_file else ()))
    instance, claim = claim_instance(300)
    startups, walls, logs = [], [], []
    try:
        for k in range(repeat if pairs is None else pairs):
            t0 = time.perf_counter()
            pair = Pair(instance, controller, mission.start_ned, 0.0, out / "fc-logs", sim_args=sim_args,
                        fc_args=fc_args, cpu=cpu)
            try:
                link = link_after(pair.start, pair.url, timeout_s=30, signing_key=key)   # as gcs fly
                startups.append(time.perf_counter() - t0)
                FORKED.update(type(p).__name__ for p in pair.procs)
                for _ in range(repeat if k == 0 else 0):
                    before = [process_cpu_s(proc.pid) for proc in pair.procs]
                    summary, data = flying.fly(link, mission, controller)
                    if cpu_time is not None:
                        cpu_time.append({proc.args[2]: tuple(b - a for a, b in zip(was, process_cpu_s(proc.pid)))
                                         for proc, was in zip(pair.procs, before)})
                    walls.append(summary["wall_time_s"])
                    logs.append(data)
                link.close()
            finally:
                pair.stop()
    finally:
        os.close(claim)
    return startups, walls, logs


def process_cpu_s(pid: int) -> tuple[float, float]:
    """(user, system) CPU seconds process ``pid`` has used (Linux /proc; (0, 0) elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0, 0.0
    tick = os.sysconf("SC_CLK_TCK")
    return int(fields[11]) / tick, int(fields[12]) / tick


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
    """Missions per minute once the pairs are up and have flown once, ``workers`` pairs in
    parallel (a campaign's pool): one figure per batch of ``missions``, all on the same pairs.
    A first batch of one mission per pair goes untimed, as in dask_throughput: a pair's
    first flight is slower (its pages and caches cold; 0.36 against 0.22 s for the figure-8
    in session 14), once in a campaign of hundreds."""
    from gcs.campaign import LocalPool

    pool = LocalPool(controller, mission, workers, out / "campaign-logs")
    try:
        for pairs in pool.workers:
            pairs[0].start()
        pool.fly([(("warm", k), {}) for k in range(workers)], 300.0, lambda key, summary: None)
        rates = []
        for _ in range(batches):
            t0 = time.perf_counter()
            pool.fly([(k, {}) for k in range(missions)], 300.0, lambda key, summary: None)
            rates.append(60.0 * missions / (time.perf_counter() - t0))
        return rates
    finally:
        pool.close()


STATE_BYTES, CONTROLS_BYTES = 259, 44   # a lockstep step's two datagrams (ODOMETRY + EXTENDED_SYS_STATE; HIL_ACTUATOR_CONTROLS)


def _pinned_socket(cpu: int):
    """This process on ``cpu``, and a loopback UDP socket waiting in recvfrom as a pair's do."""
    import socket

    from quadlib.spin import block_in_recv

    os.sched_setaffinity(0, {cpu})
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    block_in_recv(sock, 2.0)
    return sock


def _echo(cpu: int, ports, rounds: int) -> None:
    """The simulator's side of the bare hand-over: answer each datagram with a controls-sized one."""
    from quadlib.spin import recv_blocking

    sock = _pinned_socket(cpu)
    ports.put(sock.getsockname()[1])
    reply = bytes(CONTROLS_BYTES)
    for _ in range(rounds):
        got = recv_blocking(sock)
        if got is None:
            return
        sock.sendto(reply, got[1])


def _ping(cpu: int, port: int, rounds: int, batches: int, results) -> None:
    from quadlib.spin import recv_blocking

    sock = _pinned_socket(cpu)
    state, peer = bytes(STATE_BYTES), ("127.0.0.1", port)
    per = rounds // (batches + 1)
    out = []
    for b in range(batches + 1):   # the first batch warms up
        t0 = time.perf_counter()
        for _ in range(per):
            sock.sendto(state, peer)
            recv_blocking(sock)
        if b:
            out.append(1e6 * (time.perf_counter() - t0) / per)
    results.put(out)


def loopback_handover(rounds: int = 24000, batches: int = 5) -> list[float]:
    """The link's floor: µs per round trip of a state-sized datagram and a controls-sized
    answer between two plain Python processes pinned to one CPU, each waiting in recvfrom
    (SO_RCVTIMEO) as a pair's two processes do: two sendto, two recvfrom and two hand-overs
    between processes per step, nothing else. One figure per batch."""
    import multiprocessing

    from gcs.processes import cpu_for

    ctx = multiprocessing.get_context("spawn")
    cpu = cpu_for(0)
    cpu = sorted(os.sched_getaffinity(0))[0] if cpu is None else cpu
    import queue

    ports, results = ctx.Queue(), ctx.Queue()
    echo = ctx.Process(target=_echo, args=(cpu, ports, rounds + 10))
    ping = None
    echo.start()
    try:
        ping = ctx.Process(target=_ping, args=(cpu, ports.get(timeout=60), rounds, batches, results))
        ping.start()
        return results.get(timeout=600)
    except queue.Empty:
        raise BenchError("the loopback hand-over's two processes did not report") from None
    finally:
        for proc in (ping, echo):
            if proc is not None:
                proc.terminate()
                proc.join(10)


FORKED: set = set()   # the kinds of process the bench's own pairs were (forkserver.Child, Popen)


def fly_phases(mission_path: str, controller: str, repeat: int, out: Path, forked: bool = False) -> dict:
    """`python -m gcs fly` end to end, as a user types it (a new interpreter each time, after
    one run that warms the caches): command seconds from start to exit (summary, CSV and
    figures written), and the phases the command records in timing.json. ``forked``: with a
    fork server of its own exported (`gcs forkserver`), as a user who flies again and again."""
    from gcs.processes import PRELOAD

    env = {k: v for k, v in os.environ.items() if k != forkserver.ENV_VAR}
    server = forkserver.Server(list(PRELOAD), env=env) if forked else None
    if server is not None:
        if not server.ready():
            server.stop()
            raise BenchError("the fork server did not start (python -m quadlib.forkserver)")
        env[forkserver.ENV_VAR] = server.path
    try:
        return _fly_runs(mission_path, controller, repeat, out / ("fly-forked" if forked else "fly"), env)
    finally:
        if server is not None:
            server.stop()


def _fly_runs(mission_path: str, controller: str, repeat: int, out: Path, env: dict) -> dict:
    import subprocess

    from quadlib.lifecycle import wait_through_interrupt

    out.mkdir(parents=True, exist_ok=True)
    totals, phases, flights = [], [], []
    for k in range(repeat + 1):
        d = out / f"fly-{k}"
        t0 = time.perf_counter()
        err = out / f"fly-{k}.stderr"
        with open(err, "w") as e:
            code = wait_through_interrupt(subprocess.Popen(
                [sys.executable, "-m", "gcs", "fly", mission_path, "--controller", controller, "--out", str(d)],
                stdout=subprocess.DEVNULL, stderr=e, env=env))
        wall = time.perf_counter() - t0
        if code == 130:
            raise KeyboardInterrupt
        if code != 0:
            last = err.read_text().strip().splitlines()
            raise BenchError(f"gcs fly failed: {last[-1] if last else f'exit status {code}'}")
        if k:
            totals.append(wall)
            t = json.loads((d / "timing.json").read_text())
            summary = json.loads((d / "summary.json").read_text())
            phases.append({"interpreter_and_imports_s": wall - t["command_s"], **t["phases_s"]})
            flights.append(summary["wall_time_s"])
    return {"command_s": stats(totals), "phases_s": {k: stats([p[k] for p in phases]) for k in phases[0]},
            "summary_wall_time_s": stats(flights)}


RATES = ((250, 1000), (500, 1000), (1000, 1000), (250, 2000), (250, 4000))   # (control Hz, physics Hz)


def rate_scaling(mission: Mission, controller: str, repeat: int, out: Path) -> list[dict]:
    """Wall µs per control step at each (control, physics) rate of RATES, full system and
    in-process, each flight bit-identical between the two."""
    rows = []
    for control_hz, physics_hz in RATES:
        rates = ("--control-hz", str(control_hz))
        _, walls, logs = full_system(mission, controller, repeat, out, pairs=1,
                                     sim_args=(*rates, "--physics-hz", str(physics_hz)), fc_args=rates)
        flights = [in_process(mission, controller, control_hz, physics_hz) for _ in range(repeat)]
        ip, ref = [w for w, _ in flights], flights[-1][1]
        if any(not np.array_equal(lg, ref) for lg in logs):
            raise BenchError(f"at {control_hz:g}/{physics_hz:g} Hz the two loops did not fly bit-identical logs")
        n = len(ref)
        rows.append({"control_hz": control_hz, "physics_hz": physics_hz, "control_steps": n,
                     "full_system_step_us": stats([1e6 * w / n for w in walls]),
                     "in_process_step_us": stats([1e6 * w / n for w in ip])})
    return rows


LENGTHS = (1, 2, 4)   # the figure-8 at 1x, 2x and 4x its duration (path speed divided so)


def length_scaling(mission_path: str, controller: str, repeat: int, out: Path) -> list[dict]:
    """Full-system wall seconds of the mission flown at 1/k of its path speed (k in LENGTHS):
    k times the path's duration, the take-off and landing as they were."""
    import yaml

    from gcs import missionfile

    doc = yaml.safe_load(Path(mission_path).read_text()) if Path(mission_path).suffix in (".yaml", ".yml") else None
    if not (isinstance(doc, dict) and isinstance(doc.get("path"), dict) and "speed_m_s" in doc["path"]):
        return []   # a .plan, .waypoints or a YAML mission without a path speed: nothing to stretch
    speed = float(doc["path"]["speed_m_s"])
    rows = []
    for k in LENGTHS:
        f = out / f"{Path(mission_path).stem}-x{k}.yaml"
        f.write_text(yaml.safe_dump({**doc, "path": {**doc["path"], "speed_m_s": speed / k}}))
        _, walls, logs = full_system(missionfile.load(f), controller, repeat, out, pairs=1)
        n = len(logs[0])
        rows.append({"duration_factor": k, "flight_time_s": float(logs[0][-1, 0]), "control_steps": n,
                     "wall_s": stats(walls), "step_us": stats([1e6 * w / n for w in walls])})
    return rows


def worker_scaling(mission: Mission, controller: str, missions_per_worker: int, repeat: int, out: Path,
                   flown: dict | None = None) -> dict:
    """Campaign missions per minute with 1, 2, ... workers up to this machine's CPUs (local
    pairs; ``flown``: {workers: rates} already measured in this run), and on a local Dask
    cluster of as many single-threaded worker processes."""
    cores = len(os.sched_getaffinity(0))
    flown = dict(flown or {})
    for w in range(1, cores + 1):
        if w not in flown:
            flown[w] = campaign_throughput(mission, controller, w, missions_per_worker * w, out, repeat)
    return {"cores": cores, "local": [{"workers": w, "missions_per_min": stats(flown[w])} for w in sorted(flown)],
            "dask": dask_throughput(mission, controller, cores, missions_per_worker * cores, repeat)}


def dask_throughput(mission: Mission, controller: str, workers: int, missions: int, repeat: int) -> dict:
    """Missions per minute through gcs.cluster.DaskPool on a LocalCluster of ``workers``
    processes (one thread each) once every worker has its pair up (a first batch of one
    mission per worker starts them)."""
    try:
        from distributed import LocalCluster
    except ImportError:
        return {"workers": workers, "missions_per_min": None, "why": "Dask not installed: pip install 'quadtune[cluster]'"}
    from gcs.cluster import DaskPool

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        pool = DaskPool(cluster.scheduler_address, controller, mission)
        try:
            pool.fly([(("warm", k), {}) for k in range(workers)], 300.0, lambda key, summary: None)
            rates = []
            for b in range(repeat):
                t0 = time.perf_counter()
                pool.fly([((b, k), {}) for k in range(missions)], 300.0, lambda key, summary: None)
                rates.append(60.0 * missions / (time.perf_counter() - t0))
        finally:
            pool.close()
    return {"workers": workers, "missions_per_min": stats(rates)}


def run(mission: Mission, controller: str = "smc", repeat: int = 3, campaign_missions: int = 8,
        workers: int | None = None, out: Path = Path("runs/bench"), scaling: bool = True) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    workers = workers or len(os.sched_getaffinity(0))
    in_process(mission, controller)   # numba's cache loads on the first flight of a process: not timed
    ip = [in_process(mission, controller) for _ in range(repeat)]
    ip_walls = [w for w, _ in ip]
    cpu_time = []
    startups, fs_walls, fs_logs = full_system(mission, controller, repeat, out, cpu_time=cpu_time)
    ref = ip[0][1]
    for log in fs_logs + [d for _, d in ip]:
        if not np.array_equal(log, ref):
            raise BenchError("the full system and the in-process loop did not fly bit-identical logs")
    flight_s = float(ref[-1, 0])
    idx = flightlog.log_indices(ref)["total"]
    handover = loopback_handover()
    _, free_walls, free_logs = full_system(mission, controller, repeat, out, pairs=1, cpu=None)
    if any(not np.array_equal(lg, ref) for lg in free_logs):
        raise BenchError("the unpinned pair did not fly the pinned pair's bits")
    one = campaign_throughput(mission, controller, 1, campaign_missions, out, repeat)
    many = campaign_throughput(mission, controller, workers, campaign_missions * workers, out, repeat)
    machine = machine_efficiency(mission, controller, workers, repeat)
    runs = [step_breakdown(mission, controller) for _ in range(3)]
    step = {k: min(r[k] for r in runs) for k in runs[0]}   # the least disturbed of three passes
    n = len(ref)
    fs_step_us = 1e6 * statistics.median(fs_walls) / n
    ip_step_us = 1e6 * statistics.median(ip_walls) / n
    step["socket_and_scheduling_us"] = fs_step_us - sum(step.values())
    step["full_system_step_us"] = fs_step_us
    overhead = [1e6 * w / n - ip_step_us for w in fs_walls]
    result = {
        "mission": mission.source, "controller": controller, "flight_time_s": flight_s, "control_steps": n,
        "indices": idx, "bit_identical": True,
        # every pair of the bench forked from the fork server the environment names (gcs
        # forkserver), or not (the README's figures: new interpreters); `gcs fly` is timed both ways apart
        "pairs_forked": FORKED == {"Child"},
        "in_process": {"wall_s": stats(ip_walls), "rtf": stats([flight_s / w for w in ip_walls])},
        "full_system": {"wall_s": stats(fs_walls), "rtf": stats([flight_s / w for w in fs_walls]),
                        "startup_s": stats(startups)},
        "ratio_full_to_in_process": statistics.median(fs_walls) / statistics.median(ip_walls),
        "link": {"in_process_step_us": stats([1e6 * w / n for w in ip_walls]),
                 "full_system_step_us": stats([1e6 * w / n for w in fs_walls]),
                 "overhead_step_us": stats(overhead), "handover_us": stats(handover),
                 "overhead_to_handover": statistics.median(overhead) / statistics.median(handover),
                 "unpinned_step_us": stats([1e6 * w / n for w in free_walls]),
                 # where the pair's step goes: each process's own CPU time per step (they share one CPU)
                 "process_cpu_step_us": {f"{name}_{kind}": stats([1e6 * c[name][i] / n for c in cpu_time])
                                         for name in ("sitl", "fc") for i, kind in enumerate(("user", "system"))}},
        "campaign": {"workers": workers, "missions_per_min_1": stats(one), "missions_per_min_n": stats(many),
                     "parallel_efficiency": statistics.median(many) / (workers * statistics.median(one)),
                     "machine_efficiency": machine,
                     "paper_campaign_500_min": 500.0 / statistics.median(many)},
        "step_breakdown_us": step,
    }
    if scaling:
        result["fly"] = fly_phases(mission.source, controller, repeat, out)
        result["fly_forked"] = fly_phases(mission.source, controller, repeat, out, forked=True)
        result["scaling"] = {"rates": rate_scaling(mission, controller, repeat, out),
                             "lengths": length_scaling(mission.source, controller, repeat, out),
                             "workers": worker_scaling(mission, controller, campaign_missions, repeat, out,
                                                       {1: one, workers: many})}
    return result


def figure(r: dict, path: Path) -> Path:
    """bench.png: how the cost grows — µs per control step against control and physics
    rate, wall time against mission length, campaign throughput against workers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = r["scaling"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5))
    med = lambda rows, k: [row[k]["median"] for row in rows]  # noqa: E731
    err = lambda rows, k: [[row[k]["median"] - row[k]["min"] for row in rows],  # noqa: E731
                           [row[k]["max"] - row[k]["median"] for row in rows]]
    for ax, rows, x, label in ((axes[0, 0], [x for x in sc["rates"] if x["physics_hz"] == 1000], "control_hz",
                                "control rate (Hz), physics 1 kHz"),
                               (axes[0, 1], [x for x in sc["rates"] if x["control_hz"] == 250], "physics_hz",
                                "physics rate (Hz), control 250 Hz")):
        xs = [row[x] for row in rows]
        for key, name in (("full_system_step_us", "full system"), ("in_process_step_us", "in-process")):
            ax.errorbar(xs, med(rows, key), yerr=err(rows, key), marker="o", capsize=3, label=name)
        ax.set_xscale("log", base=2)
        ax.set_xticks(xs, [f"{v:g}" for v in xs])
        ax.set_xlabel(label)
        ax.set_ylabel("wall µs per control step")
        ax.set_ylim(bottom=0)
        ax.legend()
    ax = axes[1, 0]
    rows = sc["lengths"]
    if rows:
        ax.errorbar([row["flight_time_s"] for row in rows], med(rows, "wall_s"), yerr=err(rows, "wall_s"),
                    marker="o", capsize=3, label="full system")
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no path speed to stretch in this mission", ha="center", transform=ax.transAxes)
    for row in rows:
        ax.annotate(f"{row['duration_factor']}x", (row["flight_time_s"], row["wall_s"]["median"]),
                    textcoords="offset points", xytext=(4, -12))
    ax.set_xlabel("simulated flight time (s): the figure-8 at 1x, 2x, 4x its duration")
    ax.set_ylabel("wall s per flight")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax = axes[1, 1]
    w = sc["workers"]
    xs = [row["workers"] for row in w["local"]]
    ax.errorbar(xs, med(w["local"], "missions_per_min"), yerr=err(w["local"], "missions_per_min"), marker="o",
                capsize=3, label="local pairs")
    one = w["local"][0]["missions_per_min"]["median"]
    ax.plot(xs, [one * x for x in xs], ls=":", color="grey", label="linear in workers")
    if w["dask"]["missions_per_min"]:
        d = [w["dask"]]
        ax.errorbar([w["dask"]["workers"]], med(d, "missions_per_min"), yerr=err(d, "missions_per_min"),
                    marker="s", capsize=3, ls="none", label="local Dask cluster")
    ax.set_xticks(xs)
    ax.set_xlabel(f"campaign workers ({w['cores']} CPUs)")
    ax.set_ylabel("missions per minute")
    ax.set_ylim(bottom=0)
    ax.legend()
    fig.suptitle(f"quadtune bench: {r['mission']}, {r['controller']}; median, min-max bars")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def table(r: dict) -> str:
    ip, fs, c = r["in_process"], r["full_system"], r["campaign"]
    f = lambda s, fmt="{:.3f}": f"{fmt.format(s['median'])} ({fmt.format(s['min'])}–{fmt.format(s['max'])})"  # noqa: E731
    lines = [
        f"mission {r['mission']}, {r['controller']}, {r['flight_time_s']:.2f} s simulated, {r['control_steps']} control steps",
        f"{'in-process loop':<34} wall {f(ip['wall_s'])} s   real-time factor {f(ip['rtf'], '{:.1f}')}",
        f"{'full system (2 processes, UDP)':<34} wall {f(fs['wall_s'])} s   real-time factor {f(fs['rtf'], '{:.1f}')}",
        f"{'  process start-up (once a pair)':<34} {f(fs['startup_s'])} s"
        + (" (pairs forked: $QUADTUNE_FORKSERVER)" if r.get("pairs_forked") else ""),
        f"{'full / in-process':<34} {r['ratio_full_to_in_process']:.2f}",
        f"{'campaign, 1 worker':<34} {f(c['missions_per_min_1'], '{:.1f}')} missions/min",
        f"{'campaign, ' + str(c['workers']) + ' workers':<34} {f(c['missions_per_min_n'], '{:.1f}')} missions/min   "
        f"parallel efficiency {c['parallel_efficiency']:.2f}",
        f"{'  the machine, same load':<34} {c['workers']} in-process loops at once: efficiency "
        f"{c['machine_efficiency']:.2f}",
        f"{'  500 missions (paper campaign)':<34} {c['paper_campaign_500_min']:.1f} min",
        "per control step (µs): " + ", ".join(f"{k.replace('_us', '')} {v:.1f}" for k, v in r["step_breakdown_us"].items()),
    ]
    lk = r["link"]
    lines += [
        f"{'link overhead per step':<34} {f(lk['overhead_step_us'], '{:.1f}')} µs (full {f(lk['full_system_step_us'], '{:.1f}')}"
        f" - in-process {lk['in_process_step_us']['median']:.1f})",
        f"{'  bare loopback hand-over':<34} {f(lk['handover_us'], '{:.1f}')} µs per round trip, one CPU   "
        f"overhead / hand-over {lk['overhead_to_handover']:.1f} (target <= 2)",
        f"{'  CPU per step, each process':<34} " + ", ".join(f"{k.replace('_', ' ')} {v['median']:.1f}"
                                                          for k, v in lk["process_cpu_step_us"].items()) + " µs",
        f"{'  the pair unpinned, spinning':<34} {f(lk['unpinned_step_us'], '{:.1f}')} µs per step "
        f"(two CPUs for one pair; QUADTUNE_PIN=0)",
    ]
    if "fly" in r:
        ph = r["fly"]["phases_s"]
        lines.append(f"{'gcs fly end to end':<34} {f(r['fly']['command_s'])} s (target <= 1.5): "
                     + ", ".join(f"{k.removesuffix('_s').replace('_', ' ')} {v['median']:.3f}" for k, v in ph.items()))
    if "fly_forked" in r:
        ph = r["fly_forked"]["phases_s"]
        lines.append(f"{'  the pair forked (gcs forkserver)':<34} {f(r['fly_forked']['command_s'])} s: "
                     + ", ".join(f"{k.removesuffix('_s').replace('_', ' ')} {v['median']:.3f}" for k, v in ph.items()))
    if "scaling" in r:
        sc = r["scaling"]
        for row in sc["rates"]:
            lines.append(f"{'  control ' + format(row['control_hz'], 'g') + ' Hz, physics ' + format(row['physics_hz'], 'g') + ' Hz':<34} "
                         f"{f(row['full_system_step_us'], '{:.1f}')} µs per step full system, "
                         f"{row['in_process_step_us']['median']:.1f} in-process ({row['control_steps']} steps)")
        for row in sc["lengths"]:
            lines.append(f"{'  figure-8 x' + str(row['duration_factor']):<34} {f(row['wall_s'])} s for "
                         f"{row['flight_time_s']:.1f} s of flight ({row['step_us']['median']:.1f} µs per step)")
        w = sc["workers"]
        for row in w["local"]:
            lines.append(f"{'  campaign, ' + str(row['workers']) + ' local workers':<34} "
                         f"{f(row['missions_per_min'], '{:.1f}')} missions/min")
        d = w["dask"]
        lines.append(f"{'  campaign, Dask, ' + str(d['workers']) + ' workers':<34} "
                     + (f"{f(d['missions_per_min'], '{:.1f}')} missions/min" if d["missions_per_min"] else d["why"]))
    lines.append(f"bit-identical logs: yes; total IAE {r['indices']['iae']:.6f}")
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
    p.add_argument("--no-scaling", action="store_true",
                   help="leave out gcs fly end to end and how the cost grows (rates, length, workers, Dask)")
    p.add_argument("--figure", help="also draw the scaling curves to this PNG (bench.png)")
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
        r = run(mission, args.controller, args.repeat, args.campaign_missions, args.workers, Path(args.out),
                scaling=not args.no_scaling)
    except ConfigError as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 2
    except BenchError as exc:
        print(f"bench: benchmark failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("bench: interrupted (nothing written)", file=sys.stderr)
        return 130
    print(table(r))
    if args.json:
        write_json(r, Path(args.json))
    if args.figure and "scaling" in r:
        figure(r, Path(args.figure))
    return 0


if __name__ == "__main__":
    sys.exit(main())
