"""PNG figures of a flight in the style of the paper's Figs. 4–8: the 3-D path against the
reference, the x, y, z errors over time, and the cumulative indices."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from quadlib.flightlog import COL  # noqa: E402
from quadlib.indices import INDEX_NAMES  # noqa: E402


def _save(fig, out: Path, margins: dict | None = None) -> Path:
    """``margins``: the figure's fixed subplot parameters (fig.subplots_adjust), else
    matplotlib's tight layout, which draws the whole figure once more to measure it (a third of
    a flight figure's time; tests/gcs/test_plots.py checks that the fixed ones clip no text)."""
    if margins is None:
        fig.tight_layout()
    else:
        fig.subplots_adjust(**margins)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


# the flight figures' fixed margins (_save): what tight_layout chose for a figure-8, with room
# for wider tick labels (a diverged flight's cumulative indices, millimetre errors)
PATH_MARGINS = dict(left=0.02, right=0.98, bottom=0.04, top=0.93)
ERRORS_MARGINS = dict(left=0.13, right=0.98, bottom=0.085, top=0.945, hspace=0.11)
INDICES_MARGINS = dict(left=0.08, right=0.98, bottom=0.1, top=0.94, wspace=0.24, hspace=0.18)


def _cols(data, *names):
    return [data[:, COL[n]] for n in names]


def path_3d(flights: dict, out: Path) -> Path:
    """``flights``: {label: log array}. The first flight's reference is drawn dashed."""
    fig = plt.figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    first = next(iter(flights.values()))
    xd, yd, zd = _cols(first, "xd_m", "yd_m", "zd_m")
    zd = np.maximum(zd, 0.0)
    ax.plot(xd, yd, zd, "k--", lw=1, label="reference")
    for label, d in flights.items():
        x, y, z = _cols(d, "x_m", "y_m", "z_m")
        ax.plot(x, y, z, lw=1.2, label=label)
    ax.set_xlabel("x (m, East)")
    ax.set_ylabel("y (m, North)")
    ax.set_zlabel("z (m, up)")
    ax.set_title("Figure-8: path against the reference")
    ax.legend(loc="upper left")
    return _save(fig, out, PATH_MARGINS)


def errors(flights: dict, out: Path, title: str = "Tracking errors (paper Figs. 5–7)") -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for label, d in flights.items():
        t = d[:, COL["t_s"]]
        for ax, (a, b, name) in zip(axes, (("x_m", "xd_m", "x"), ("y_m", "yd_m", "y"), ("z_m", "zd_m", "z"))):
            ax.plot(t, d[:, COL[a]] - d[:, COL[b]], lw=1, label=label)
            ax.set_ylabel(f"e_{name} (m)")
            ax.grid(True, alpha=0.3)
    axes[0].set_title(title, y=1.0)
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("t (s)")
    return _save(fig, out, ERRORS_MARGINS)


def cumulative_indices(flights: dict, out: Path) -> Path:
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for label, d in flights.items():
        t = d[:, COL["t_s"]] - d[0, COL["t_s"]]
        e = np.stack([d[:, COL["x_m"]] - d[:, COL["xd_m"]], d[:, COL["y_m"]] - d[:, COL["yd_m"]],
                      d[:, COL["z_m"]] - d[:, COL["zd_m"]]], axis=1)
        a, s = np.abs(e).sum(axis=1), (e * e).sum(axis=1)
        dt = np.diff(t, prepend=t[0])
        mid = lambda f: np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * dt[1:])])  # noqa: E731
        for ax, (f, name) in zip(axes.ravel(), ((a, "IAE"), (s, "ISE"), (t * a, "ITAE"), (t * s, "ITSE"))):
            ax.plot(t, mid(f), lw=1.2, label=label)
            ax.set_title(f"cumulative {name} (x + y + z)", y=1.0)   # y given: no search for a place (same picture)
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))   # 2.5 ×1e−5, not 0.000025
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="upper left")
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    return _save(fig, out, INDICES_MARGINS)


FLIGHT_FIGURES = {"path3d": path_3d, "errors": errors, "indices": cumulative_indices}   # each NAME.png


def warm_up() -> None:
    """Draw each flight figure once, of a short made-up flight, into memory: a fork server
    does this once (gcs.processes.PRELOAD), so that the children it forks to draw a flight's
    figures (main) find matplotlib's fonts, the 3-D axes and the PNG writer loaded."""
    import io

    t = np.linspace(0.0, 2.0, 200)
    d = np.zeros((t.size, len(COL)))
    d[:, COL["t_s"]] = t
    d[:, COL["xd_m"]], d[:, COL["yd_m"]], d[:, COL["zd_m"]] = np.cos(t), np.sin(2 * t), 1.0
    d[:, COL["x_m"]], d[:, COL["y_m"]], d[:, COL["z_m"]] = np.cos(t) + 1e-3, np.sin(2 * t), 1.0 - 1e-3 * t
    for draw in FLIGHT_FIGURES.values():
        draw({"warm-up": d}, io.BytesIO())


def main(argv=None) -> int:
    """``python -m gcs.plots NAME LABEL LOG OUT``: the flight figure NAME (a key of
    FLIGHT_FIGURES) of the FC log LOG (.npy), its line labelled LABEL, to OUT: what `gcs fly`
    asks a fork server's child for (gcs.fly.write_outputs)."""
    import sys

    from quadlib import flightlog

    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 4 or argv[0] not in FLIGHT_FIGURES:
        print(f"usage: python -m gcs.plots {{{','.join(FLIGHT_FIGURES)}}} LABEL LOG.npy OUT.png", file=sys.stderr)
        return 2
    name, label, log, out = argv
    try:
        data, _ = flightlog.read(log)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        print(f"gcs.plots: {log}: {exc}", file=sys.stderr)
        return 1
    FLIGHT_FIGURES[name]({label: data}, Path(out))
    return 0


def flight_figures(flights: dict, out_dir: Path, parallel: bool = False, also=()) -> list[Path]:
    """path3d.png, errors.png, indices.png; ``parallel``: each drawn in a process of its own
    at once (render_forked), the same files as drawn one after the other, with the ``also``
    jobs ((f, args), each writing a file) among them."""
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = [(draw, out_dir / f"{name}.png") for name, draw in FLIGHT_FIGURES.items()]
    jobs = [*also, *((f, (flights, p)) for f, p in figures)]
    if parallel:
        render_forked(jobs)
    else:
        for f, a in jobs:
            f(*a)
    return [p for _, p in figures]


CHILD_TIMEOUT_S = 120.0   # a forked child that has not finished by then is killed and its job run here


def render_forked(jobs: list, timeout_s: float = CHILD_TIMEOUT_S) -> int:
    """Run each f(*args) of ``jobs`` (each writes a file of its own), all but the last in
    forked children at once, the last here. A child that fails, or is still running after
    ``timeout_s``, is killed and its job run again here, so an error is raised as running the
    jobs in order would raise it; on any error or Ctrl-C here every child is killed and
    reaped. Returns how many jobs ran again here (0 when every child did its own). Where the
    system cannot fork (or fork fails): all in order. For a process whose other threads take
    no locks a child needs (``gcs fly``: the pair's stderr readers); not for one with an event
    loop thread (a Dask client)."""
    import os
    import signal
    import time

    if not hasattr(os, "fork") or len(jobs) < 2:
        for f, a in jobs:
            f(*a)
        return 0
    children = []   # (pid, job)
    try:
        for f, a in jobs[:-1]:
            # SIGINT blocked across fork: a Ctrl-C never raises in the child before its try
            mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            try:
                pid = os.fork()
            except OSError:
                pid = -1
            if pid == 0:   # the child: its job, and out without the parent's exit handlers
                code = 1
                try:
                    signal.signal(signal.SIGINT, signal.SIG_DFL)
                    signal.pthread_sigmask(signal.SIG_SETMASK, mask)
                    f(*a)
                    code = 0
                finally:
                    os._exit(code)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
            if pid < 0:
                break
            children.append((pid, (f, a)))
        for f, a in jobs[len(children):]:   # the last, and any a failed fork left here
            f(*a)
        reruns = 0
        end = time.monotonic() + timeout_s
        while children:
            pid, (f, a) = children[0]
            done, status = os.waitpid(pid, os.WNOHANG)
            if done == 0 and time.monotonic() < end:
                time.sleep(0.005)
                continue
            if done == 0:   # hung: killed, reaped, and done here
                os.kill(pid, signal.SIGKILL)
                _, status = os.waitpid(pid, 0)
            children.pop(0)
            if done == 0 or os.waitstatus_to_exitcode(status) != 0:
                reruns += 1
                f(*a)
        return reruns
    finally:
        for pid, _ in children:   # an error or Ctrl-C here: no child outlives the call
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass


def convergence(best_per_iteration: dict, out: Path) -> Path:
    """{label: [best fitness after each iteration]}."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, best in best_per_iteration.items():
        ax.plot(range(1, len(best) + 1), best, marker=".", label=label)
    ax.set_xlabel("iteration")
    ax.set_ylabel("best fitness (total IAE)")
    ax.set_title("PSO convergence")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return _save(fig, out)


def convergence_by_controller(histories: dict, out: Path) -> Path:
    """{controller: {seed: [best fitness after each iteration]}}: one panel per controller."""
    fig, axes = plt.subplots(1, len(histories), figsize=(4 * len(histories), 3.8), sharey=True, squeeze=False)
    for ax, (c, by_seed) in zip(axes[0], histories.items()):
        for seed, best in by_seed.items():
            ax.plot(range(1, len(best) + 1), best, lw=1.2, label=f"seed {seed}")
        ax.set_title(f"{c}: PSO convergence")
        ax.set_yscale("log")
        ax.set_xlabel("iteration")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[0, 0].set_ylabel("best fitness (total IAE)")
    return _save(fig, out)


def optimizer_convergence(law: str, curves: dict, target: float, out: Path) -> Path:
    """{method: {budget: (candidates per iteration, [best after each iteration, one list per seed])}}:
    best fitness against missions flown, the median over seeds as a line and min–max as a band
    where there is more than one seed (the first budget solid, the others dashed with a
    lighter band), the 1 % target dotted."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for i, (method, by_budget) in enumerate(curves.items()):
        for k, (budget, (n, runs)) in enumerate(by_budget.items()):
            y = np.array(runs, float)
            x = n * np.arange(1, y.shape[1] + 1)
            ax.plot(x, np.median(y, axis=0), color=f"C{i}", ls="-" if k == 0 else "--", lw=1.5 if k == 0 else 1.2,
                    label=f"{method}, {budget} missions ({len(runs)} seed{'s' if len(runs) > 1 else ''})")
            if len(runs) > 1:
                ax.fill_between(x, y.min(axis=0), y.max(axis=0), color=f"C{i}", alpha=0.15 if k == 0 else 0.07, lw=0)
    ax.axhline(target, color="k", ls=":", lw=1, label="1 % above the best found")
    ax.set_yscale("log")
    ax.set_xlabel("missions flown")
    ax.set_ylabel("best fitness so far (total IAE)")
    ax.set_title(f"{law}: optimizers at equal budget (median and min–max over seeds)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out)


def index_bars(mean_std: dict, out: Path) -> Path:
    """{controller: {"total": {index: (mean, std)}}}: the four total indices as bars with ±1 std."""
    fig, axes = plt.subplots(1, 4, figsize=(12, 3.5))
    cs = list(mean_std)
    for ax, k in zip(axes, INDEX_NAMES):
        m = [mean_std[c]["total"][k][0] for c in cs]
        s = [mean_std[c]["total"][k][1] for c in cs]
        ax.bar(cs, m, yerr=s, capsize=4, color=[f"C{i}" for i in range(len(cs))])
        ax.set_title(f"total {k.upper()}")
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle("Tuned controllers: mean ± std over seeds")
    return _save(fig, out)


if __name__ == "__main__":
    raise SystemExit(main())
