"""One flight as a ground station flies it: set the gains, reset, upload, arm, start,
wait for touchdown, and turn the FC's log into a summary, a table and figures."""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

from gcs.link import Link, LinkError, link_after
from gcs.missionfile import Mission
from gcs.processes import FIRST_FLY_INSTANCE, Pair, claim_instance
from quadlib import flightlog, signing
from quadlib import mission as M
from quadlib.indices import INDEX_NAMES
from quadlib.config import load_yaml_mapping
from quadlib.params import CONTROLLERS, controller_params, gains_file_to_params

NOT_THE_GAINS = ("SIM_LOST", "DISARMED")   # the link or an operator ended it: fly again, don't score it


def set_gains(link: Link, controller: str, params: dict) -> dict:
    """CTRL_TYPE and every given gain by PARAM_SET, each echo checked; returns what the FC holds."""
    link.set_param("CTRL_TYPE", CONTROLLERS.index(controller))
    return {name: link.set_param(name, value) for name, value in params.items()}


def gains_params(controller: str, path) -> dict:
    """{param name: value} of a gains file (fc/gains/*.yaml or a campaign's best.yaml)."""
    return gains_file_to_params(controller, load_yaml_mapping(path), str(path))


def read_gains(link: Link, controller: str) -> dict:
    values = link.params()
    return {p.name: values[p.name] for p in controller_params(controller)}


def fly(link: Link, mission: Mission, controller: str, gains: dict | None = None, timeout_s: float = 600.0,
        upload: bool = True):
    """Fly ``mission`` once; returns (summary dict, log array). ``upload=False`` flies the
    mission the FC already holds (a reset keeps it): campaigns upload once per pair."""
    set_gains(link, controller, gains or {})
    flown = read_gains(link, controller)
    link.reset_vehicle()
    if upload:
        result = link.upload(mission.items)
        if result != M.ACCEPTED:
            raise LinkError(f"mission upload refused: MISSION_ACK {result} ({link.texts[-1] if link.texts else ''})")
    t0 = time.monotonic()
    report = link.fly_mission(timeout_s=timeout_s)
    wall = time.monotonic() - t0
    try:   # the FC's own file: a pair that died mid-write leaves it missing or cut short
        data, meta = flightlog.read(report.log_path)
        outcome = meta["outcome"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise LinkError(f"the flight controller's log {report.log_path} cannot be read: {exc}") from None
    if outcome in NOT_THE_GAINS:
        raise LinkError(f"flight aborted for a reason that is not the gains: {meta['outcome']}")
    idx = flightlog.log_indices(data)
    summary = {"controller": controller, "outcome": meta["outcome"], "completed": meta["outcome"] == "COMPLETED",
               "crashed": meta["outcome"] == "CRASHED",
               "diverged": meta["outcome"].startswith("DIVERGED") or meta["outcome"] == "CONTROLLER_FAULT",
               **{k: idx["total"][k] for k in INDEX_NAMES}, "per_axis": idx,
               "flight_time_s": float(data[-1, 0]) if len(data) else 0.0, "wall_time_s": wall,
               "gains": flown, "mission": mission.source, "fc_log": report.log_path}
    return summary, data


def fly_on_new_pair(mission: Mission, controller: str, gains: dict | None, log_dir: Path, speedup: float = 0.0,
                    sim_args: tuple = (), signing_key_file: str | None = None,
                    first_instance: int = FIRST_FLY_INSTANCE, on_start=None, after=None):
    """Start a pair on the first free instance from ``first_instance`` up, claimed as
    gcs.processes.claim_instance claims one (``sim_args`` for the simulator, e.g. a --vehicle;
    ``signing_key_file``: the FC requires MAVLink 2 signing with that key and the link signs),
    fly ``mission`` once, stop the pair; returns fly()'s (summary, log array). ``on_start``
    is called with the Pair once it is up, ``after`` with (summary, log array) once the
    flight is over, while the pair shuts down."""
    key = signing.read_key(signing_key_file) if signing_key_file else None
    fc_args = ("--signing-key", str(signing_key_file)) if signing_key_file else ()
    instance, claim = claim_instance(first_instance)
    try:
        pair = Pair(instance, controller, mission.start_ned, speedup, log_dir, sim_args=sim_args, fc_args=fc_args)

        def start() -> None:
            pair.start()
            if on_start is not None:
                on_start(pair)
        try:
            link = link_after(start, pair.url, timeout_s=20, signing_key=key)
            try:
                result = fly(link, mission, controller, gains)
            finally:
                link.close()
            pair.terminate()
            if after is not None:   # while the two processes exit
                after(*result)
            return result
        finally:
            pair.stop()
    finally:
        os.close(claim)


def write_outputs(out: Path, summary: dict, data, meta: dict | None = None, parallel: bool = False) -> None:
    """summary.json, flight.csv and the figures; ``meta`` defaults to the FC log's own.
    flight.csv comes after summary.json (a flight.csv marks a flown study flight:
    gcs.reproduce). ``parallel`` (gcs fly): the CSV (0.1 s of text) and the three figures at
    once: each figure drawn by a child of ``$QUADTUNE_FORKSERVER``'s server when it takes
    them (matplotlib already loaded there, its figures warmed: _drawn_by_server), else in a
    forked process of this one."""
    out.mkdir(parents=True, exist_ok=True)
    if meta is None:
        meta = flightlog.read(summary["fc_log"])[1]
    write_summary(out, summary, log=str((out / "flight.csv").resolve()))
    csv = (flightlog.write, (out / "flight.csv", data, meta))
    if parallel and _drawn_by_server(out, summary, data, csv):
        return
    _await_prefetch()
    from gcs import plots
    plots.flight_figures({summary["controller"]: data}, out, parallel=parallel, also=[csv])


FIGURES = ("path3d", "errors", "indices")   # gcs.plots.FLIGHT_FIGURES, named without importing matplotlib
FIGURE_TIMEOUT_S = 120.0                    # a server's child still drawing by then is killed, its figure drawn here


def _drawn_by_server(out: Path, summary: dict, data, job) -> bool:
    """The flight figures (out/NAME.png) drawn by children of ``$QUADTUNE_FORKSERVER``'s
    server (``python -m gcs.plots NAME ...`` of the FC's log file) while ``job`` (f, args)
    runs here; False, with nothing drawn and ``job`` not run, if there is no server or it
    refuses. A figure a child failed to draw, or was still drawing after FIGURE_TIMEOUT_S, is
    drawn here, raising as drawing it in order would; on any error or Ctrl-C here no child
    outlives the call."""
    import subprocess

    from quadlib import forkserver

    if not os.environ.get(forkserver.ENV_VAR):
        return False
    children, here = [], []
    try:
        for name in FIGURES:
            child = forkserver.spawn("gcs.plots", [name, summary["controller"], str(summary["fc_log"]),
                                                   str(out / f"{name}.png")], dict(os.environ), fallback=False)
            if child is None:
                if not children:
                    return False
                here.append(name)
            else:
                children.append((name, child))
        job[0](*job[1])
        end = time.monotonic() + FIGURE_TIMEOUT_S
        while children:
            name, child = children[0]
            try:
                child.communicate(timeout=max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                child.kill()
            children.pop(0)
            if child.wait() != 0:
                here.append(name)
        if here:
            from gcs import plots
            for name in here:
                plots.FLIGHT_FIGURES[name]({summary["controller"]: data}, out / f"{name}.png")
        return True
    finally:
        for _, child in children:
            child.kill()
            child.wait()


def write_timing(out: Path, marks: list, flight_wall_s: float) -> None:
    """``out``/timing.json: the seconds of each phase of a `gcs fly` on its own pair, from
    the command's start ([(name, perf_counter)] marks: start, pair_up, flown, written,
    stopped) and the flight's own wall time (arming to the end-of-flight report); read by
    the bench (harness.bench.fly_phases)."""
    t = dict(marks)
    phases = {"mission_and_pair_start_s": t["pair_up"] - t["start"],
              "connect_params_upload_s": t["flown"] - t["pair_up"] - flight_wall_s,
              "flight_s": flight_wall_s,
              "summary_csv_figures_s": t["written"] - t["flown"],
              "pair_exit_s": t["stopped"] - t["written"]}
    (out / "timing.json").write_text(json.dumps({"phases_s": phases, "command_s": t["stopped"] - t["start"]},
                                                indent=2) + "\n")


_prefetch = None


def prefetch_plots() -> None:
    """Import gcs.plots (matplotlib, about half a second) in a thread now, so that
    write_outputs finds it loaded: called when a flight starts, whose two processes share
    one CPU and leave the other to this. A failed import is left for write_outputs to raise."""
    import threading

    global _prefetch

    def load():
        import importlib
        try:
            importlib.import_module("gcs.plots")
        except Exception:  # noqa: BLE001 - write_outputs imports it again and says why
            pass
    _prefetch = threading.Thread(target=load, daemon=True, name="prefetch-plots")
    _prefetch.start()


def _await_prefetch() -> None:
    """No thread of ours is importing when write_outputs forks."""
    if _prefetch is not None:
        _prefetch.join()


def write_summary(out: Path, summary: dict, **extra) -> None:
    """``out``/summary.json: the summary without the FC's (removed) log path, plus ``extra``."""
    out.mkdir(parents=True, exist_ok=True)
    summary = {**{k: v for k, v in summary.items() if k != "fc_log"}, **extra}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")


def table(summary: dict) -> str:
    rows = [f"{'axis':<7}{'IAE':>10}{'ISE':>10}{'ITAE':>11}{'ITSE':>10}"]
    for axis in ("x", "y", "z", "total"):
        i = summary["per_axis"][axis]
        rows.append(f"{axis:<7}{i['iae']:>10.4f}{i['ise']:>10.4f}{i['itae']:>11.4f}{i['itse']:>10.4f}")
    return "\n".join(rows)
