"""GIVEN a flight log whose errors are known THEN each figure draws them: the error panels
plot x − xd, y − yd, z − zd against t, the cumulative-index panels end at the indices
scipy's cumulative trapezoid gives, the 3-D path draws the path and its reference, and
the PNGs are real pictures of the stated size, not merely files over some size."""
from __future__ import annotations

import matplotlib.image
import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from gcs import plots
from quadlib import flightlog

C = flightlog.COL


@pytest.fixture
def log():
    t = np.arange(0, 2501) * 0.004 + 3.0          # a flight whose first sample is stamped 3 s
    d = np.zeros((t.size, len(flightlog.COLUMNS)))
    d[:, C["t_s"]] = t
    tau = t - t[0]
    d[:, C["xd_m"]], d[:, C["yd_m"]], d[:, C["zd_m"]] = 3 * np.cos(tau / 2), 1.5 * np.sin(tau), 2.0
    d[:, C["x_m"]] = d[:, C["xd_m"]] + 0.1 * np.sin(2 * tau)
    d[:, C["y_m"]] = d[:, C["yd_m"]] - 0.05
    d[:, C["z_m"]] = d[:, C["zd_m"]] + 0.01 * tau
    return d


@pytest.fixture
def figures(monkeypatch):
    """Every figure the module saves, kept open for inspection (and still written)."""
    kept, save, close = [], plots._save, plots.plt.close

    def keep(fig, out, margins=None):   # the module's own layout and save; only its close is held back
        kept.append(fig)
        return save(fig, out, margins)
    monkeypatch.setattr(plots, "_save", keep)
    monkeypatch.setattr(plots.plt, "close", lambda fig: None)
    yield kept
    for fig in kept:
        close(fig)


def test_the_error_panels_draw_the_logs_errors(log, figures, tmp_path):
    plots.errors({"smc": log}, tmp_path / "e.png")
    axes = figures[0].axes
    tau = log[:, C["t_s"]]
    want = (0.1 * np.sin(2 * (tau - tau[0])), np.full(tau.size, -0.05), 0.01 * (tau - tau[0]))
    for ax, e in zip(axes, want):
        (line,) = ax.get_lines()
        x, y = line.get_data()
        assert np.array_equal(x, tau) and y == pytest.approx(e, abs=1e-12)


def test_the_cumulative_panels_end_at_the_indices(log, figures, tmp_path):
    plots.cumulative_indices({"smc": log}, tmp_path / "i.png")
    tau = log[:, C["t_s"]] - log[0, C["t_s"]]
    e = np.stack([log[:, C[a]] - log[:, C[a[0] + "d_m"]] for a in ("x_m", "y_m", "z_m")], axis=1)
    a, s = np.abs(e).sum(axis=1), (e * e).sum(axis=1)
    want = [cumulative_trapezoid(f, tau, initial=0.0) for f in (a, s, tau * a, tau * s)]
    for ax, w, name in zip(figures[0].axes, want, ("IAE", "ISE", "ITAE", "ITSE")):
        (line,) = ax.get_lines()
        x, y = line.get_data()
        assert np.array_equal(x, tau) and y == pytest.approx(w, rel=1e-9, abs=1e-15)
        assert name in ax.get_title()
    total = flightlog.log_indices(log)["total"]
    assert want[0][-1] == pytest.approx(total["iae"], rel=1e-12)


def test_the_path_figure_draws_reference_and_flight(log, figures, tmp_path):
    plots.path_3d({"smc": log}, tmp_path / "p.png")
    ref, flown = figures[0].axes[0].get_lines()
    assert ref.get_linestyle() == "--"
    assert np.array_equal(ref.get_data_3d()[0], log[:, C["xd_m"]])
    assert np.array_equal(flown.get_data_3d()[1], log[:, C["y_m"]])


@pytest.mark.parametrize("scale", [1.0, 1e5, 1e-4])
@pytest.mark.parametrize("draw", [plots.path_3d, plots.errors, plots.cumulative_indices])
def test_the_fixed_margins_clip_no_text_and_no_panel_s_text_overlaps_another_s(log, figures, tmp_path, draw, scale):
    """The flight figures are laid out by fixed margins, not matplotlib's tight layout (which
    draws each figure twice): every title, label and tick label lies inside the picture and
    clear of the other panels' text, for the figure-8's millimetre errors and for a diverged
    flight's (errors 1e5 times as large: wide tick labels, an offset exponent) or tiny ones."""
    d = log.copy()
    for a in ("x_m", "y_m", "z_m"):
        d[:, C[a]] = d[:, C[a[0] + "d_m"]] + scale * (d[:, C[a]] - d[:, C[a[0] + "d_m"]])
    draw({"smc": d, "pid": d + 0.01 * scale}, tmp_path / "f.png")
    fig = figures[0]
    fig.set_dpi(110)                                 # as saved
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    page = fig.bbox
    boxes = [ax.get_tightbbox(renderer) for ax in fig.axes]   # each panel with all its drawn text
    for k, b in enumerate(boxes):
        assert page.x0 - 1 <= b.x0 and b.x1 <= page.x1 + 1 and page.y0 - 1 <= b.y0 and b.y1 <= page.y1 + 1, \
            f"{draw.__name__}: panel {k}'s text reaches {b}, outside the picture {page}"
        for k2, b2 in enumerate(boxes[k + 1:], k + 1):
            assert not b.overlaps(b2), f"{draw.__name__}: panels {k} and {k2} overlap: {b} and {b2}"


def test_the_pngs_are_pictures_of_the_stated_size_with_something_drawn(log, tmp_path):
    paths = plots.flight_figures({"smc": log, "pid": log + 0.01}, tmp_path)
    for path, inches in zip(paths, ((7, 5.5), (8, 7), (9, 6))):
        img = matplotlib.image.imread(path)
        assert img.shape[:2] == (round(inches[1] * 110), round(inches[0] * 110))
        colours = np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
        assert len(colours) > 50          # lines, text and anti-aliasing, not a blank canvas
        ink = np.mean(img[..., :3].min(axis=2) < 0.9)
        assert 0.01 < ink < 0.6          # some of the picture is drawn, most is background


def test_figures_drawn_at_once_in_forked_processes_are_the_files_drawn_in_order(log, tmp_path):
    """gcs fly draws its three figures (and writes its CSV) in forked children at once: the
    files are byte for byte those drawn one after the other."""
    from quadlib import flightlog

    flights = {"smc": log, "pid": log + 0.01}
    seq, par = tmp_path / "seq", tmp_path / "par"
    a = plots.flight_figures(flights, seq, also=[(flightlog.write, (seq / "flight.csv", log, {"k": 1}))])
    b = plots.flight_figures(flights, par, parallel=True, also=[(flightlog.write, (par / "flight.csv", log, {"k": 1}))])
    assert [p.name for p in a] == [p.name for p in b] == ["path3d.png", "errors.png", "indices.png"]
    for name in ("path3d.png", "errors.png", "indices.png", "flight.csv"):
        assert (seq / name).read_bytes() == (par / name).read_bytes(), name
    # and the children drew them: none of the jobs had to be run again in this process
    again = tmp_path / "again"
    again.mkdir()
    jobs = [(plots.path_3d, (flights, again / "path3d.png")), (plots.errors, (flights, again / "errors.png")),
            (flightlog.write, (again / "flight.csv", log, {"k": 1}))]
    assert plots.render_forked(jobs) == 0
    assert (again / "errors.png").read_bytes() == (seq / "errors.png").read_bytes()


def test_a_job_that_fails_in_a_forked_child_raises_here_as_in_order(tmp_path):
    calls = []

    def bad(path):
        calls.append(path)
        raise ValueError(f"cannot draw {path.name}")

    def good(path):
        path.write_text("ok")

    with pytest.raises(ValueError, match="cannot draw a.png"):
        plots.render_forked([(bad, (tmp_path / "a.png",)), (good, (tmp_path / "b.png",))])
    assert (tmp_path / "b.png").read_text() == "ok"     # the others were drawn
    assert calls == [tmp_path / "a.png"]                # the child's own call is not seen here: rerun once


def test_a_forked_child_that_hangs_is_killed_and_its_job_run_here(tmp_path):
    import os
    import time

    parent = os.getpid()

    def slow(path):
        if os.getpid() != parent:
            time.sleep(60)              # the child hangs
        path.write_text("here")

    def good(path):
        path.write_text("ok")

    t0 = time.monotonic()
    assert plots.render_forked([(slow, (tmp_path / "a",)), (good, (tmp_path / "b",))], timeout_s=0.5) == 1
    assert time.monotonic() - t0 < 30
    assert (tmp_path / "a").read_text() == "here" and (tmp_path / "b").read_text() == "ok"


DRAW_BY_SERVER = """
import json, sys
from pathlib import Path
from gcs import fly
from quadlib import flightlog
out, log, named = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
data, meta = flightlog.read(log)
drawn = fly._drawn_by_server(out, {"controller": "smc", "fc_log": named}, data,
                             (flightlog.write, (out / "flight.csv", data, meta)))
print(json.dumps({"drawn": drawn, "matplotlib": "matplotlib" in sys.modules}))
"""


def _draw_by_server(tmp_path, name, log_file, named, env):
    import json
    import subprocess
    import sys

    from tests.paths import ROOT

    out = tmp_path / name
    out.mkdir()
    r = subprocess.run([sys.executable, "-c", DRAW_BY_SERVER, str(out), str(log_file), str(named)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT, env=env)
    assert r.returncode == 0, r.stderr
    return out, json.loads(r.stdout)


@pytest.mark.parametrize("case", ["server", "its children fail", "no server", "refused"])
def test_gcs_fly_s_figures_drawn_by_the_fork_server_are_the_files_drawn_in_order(log, tmp_path, case):
    """`gcs fly` with a fork server (``$QUADTUNE_FORKSERVER``, the suite's own: conftest)
    asks it to draw the three figures (gcs.plots preloaded and warmed there) and writes its
    CSV meanwhile, never importing matplotlib itself: the files are byte for byte those drawn
    one after the other here. Children that fail (a log file they cannot read) leave their
    figures to be drawn here, the same files; no server, or one that refuses (another
    QUADTUNE_ setting than it was started with), draws nothing and writes nothing, so that
    the caller draws them as before."""
    import os

    from quadlib import forkserver
    from tests.pairs import OWN_CHILDREN_ENV

    from gcs import fly

    assert fly.FIGURES == tuple(plots.FLIGHT_FIGURES)     # gcs fly names them without importing matplotlib
    log_file = tmp_path / "flight-0001.npy"
    flightlog.write(log_file, log, {"outcome": "COMPLETED"})
    seq = tmp_path / "seq"
    plots.flight_figures({"smc": log}, seq, also=[(flightlog.write, (seq / "flight.csv", log,
                                                                     {"outcome": "COMPLETED"}))])
    env = {"server": dict(os.environ), "its children fail": dict(os.environ), "no server": OWN_CHILDREN_ENV,
           "refused": {**os.environ, "QUADTUNE_NOT_THE_SERVERS": "1"}}[case]
    assert env.get(forkserver.ENV_VAR) or case == "no server"
    named = tmp_path / "missing.npy" if case == "its children fail" else log_file
    out, said = _draw_by_server(tmp_path, "out", log_file, named, env)
    names = ("path3d.png", "errors.png", "indices.png", "flight.csv")
    if case in ("no server", "refused"):
        assert said == {"drawn": False, "matplotlib": False}
        assert not any((out / n).exists() for n in names)
        return
    assert said == {"drawn": True, "matplotlib": case == "its children fail"}
    for n in names:
        assert (out / n).read_bytes() == (seq / n).read_bytes(), n
