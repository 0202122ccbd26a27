"""GIVEN ``python -m gcs`` run as a user runs it, from any directory WHEN asked for --version
or --help THEN it answers with the project's version and a help text for every option with
its default; WHEN fly or tune run outside the checkout THEN the figure-8 they default to is
found, fly takes the law a campaign's best.yaml names (and refuses a contradiction in one
line), both claim instances from --instance up; tune off a terminal prints one progress line
per iteration; and every subcommand follows one exit-status convention: 0 done, 1 the run
failed (here: a port in use), 2 bad usage or a bad input file, 130 interrupted."""
from __future__ import annotations

import json
import re
import signal
import socket
import subprocess
import sys
import time
import tomllib

import pytest

from gcs.processes import ports
from tests.pairs import held
from tests.paths import ROOT

PID_BEST = ROOT / "results" / "campaigns" / "pid-seed0" / "best.yaml"


def gcs(*args, cwd, timeout=300):
    return subprocess.run([sys.executable, "-m", "gcs", *args], capture_output=True, text=True, timeout=timeout,
                          cwd=cwd)


def test_version_is_the_projects_version(tmp_path):
    r = gcs("--version", cwd=tmp_path)
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert r.returncode == 0 and r.stdout == f"quadtune {version}\n"


def subcommands():
    from gcs.__main__ import parser

    sub = next(a for a in parser()._actions if a.dest == "command")
    return sub.choices


@pytest.mark.parametrize("name", ["launch", "export", "upload", "fly", "tune", "report", "reproduce"])
def test_every_option_has_help_and_shows_its_default(name, tmp_path):
    p = subcommands()[name]
    text = re.sub(r"\s+", " ", gcs(name, "--help", cwd=tmp_path, timeout=60).stdout)
    for action in p._actions:
        assert action.help, f"{name} {action.option_strings or action.dest}: no help text"
        if action.default is not None and not isinstance(action.default, bool) and action.dest != "help":
            shown = action.default if isinstance(action.default, str) else f"{action.default}"
            assert f"(default: {shown})" in text, f"{name} {action.option_strings}: default {shown} not shown"


@pytest.fixture(scope="module")
def flown_elsewhere(tmp_path_factory):
    """``gcs fly --gains best.yaml --instance I`` from a directory that is not the checkout,
    with no mission and no --controller, while this test holds instance I."""
    from tests.pairs import claimed

    cwd = tmp_path_factory.mktemp("elsewhere")
    with claimed() as held:
        r = gcs("fly", "--gains", str(PID_BEST), "--instance", str(held), "--out", "run", cwd=cwd)
    return held, cwd, r


def test_fly_from_any_directory_flies_the_figure8_with_the_law_the_gains_file_names(flown_elsewhere):
    _, cwd, r = flown_elsewhere
    assert r.returncode == 0, r.stderr
    s = json.loads((cwd / "run" / "summary.json").read_text())
    committed = json.loads((PID_BEST.parent / "best" / "summary.json").read_text())
    assert s["controller"] == "pid" and s["mission"] == "missions/figure8.yaml"
    assert s["iae"] == committed["iae"]                                        # the committed flight, bit for bit
    assert {k: s["gains"][k] for k in committed["gains"]} == committed["gains"]
    assert {k: v for k, v in s["gains"].items() if k not in committed["gains"]} == \
        {"POS_FILT_W": 30.0, "POS_TILT_MAX": 0.5, "POS_REF_MODE": 0.0}         # parameters added since: defaults


def test_fly_claims_the_first_free_instance_from_its_instance_flag(flown_elsewhere):
    held, cwd, r = flown_elsewhere
    used = [int(d.name[len("instance"):]) for d in (cwd / "run" / "fc-logs").iterdir()]
    assert len(used) == 1 and used[0] > held      # I was held (claimed by this test): the next free one
    assert r.stdout.startswith(f"flying missions/figure8.yaml with pid on instance {used[0]}\n")


def test_a_gains_file_for_another_law_than_controller_is_refused_in_one_line(tmp_path):
    r = gcs("fly", "--gains", str(PID_BEST), "--controller", "smc", cwd=tmp_path, timeout=60)
    assert r.returncode == 2 and r.stdout == "" and r.stderr.count("\n") == 1
    assert "the file holds pid gains, not smc" in r.stderr


def test_tune_from_any_directory_prints_a_line_per_iteration_off_a_terminal(tmp_path, instance):
    r = gcs("tune", "--controller", "pid", "--particles", "2", "--iterations", "2", "--workers", "1",
            "--instance", str(instance), "--out", "c", cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "\r" not in r.stderr
    progress = [line for line in r.stderr.splitlines() if " trials  iteration " in line]
    assert [line.split("  best")[0] for line in progress] == ["2/4 trials  iteration 1/2", "4/4 trials  iteration 2/2"]
    best = json.loads((tmp_path / "c" / "result.json").read_text())["best_fitness"]
    assert progress[-1].split("  best ")[1].startswith(f"{best:.5g} ")
    worker = re.search(r"tune: worker 0 flies on instance (\d+)", r.stderr)
    assert worker and int(worker.group(1)) > instance
    assert json.loads((tmp_path / "c" / "campaign.json").read_text())["mission"] == "missions/figure8.yaml"


def test_the_progress_bar_redraws_in_place_on_a_terminal():
    import io

    from gcs.campaign import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    out = Terminal()
    bar = Progress(4, 0, stream=out)
    for done in (1, 2):
        bar.update(done, 0.9, 1, 2)
    bar.update(2, 0.8, 1, 2, iteration_done=True)
    bar.close()
    assert out.getvalue().count("\r") == 3 and out.getvalue().count("\n") == 1
    assert out.getvalue().endswith("2/4 trials  iteration 1/2  best 0.8  ETA  0.0 min\n")


def test_a_port_in_use_is_one_line_and_status_1(tmp_path, instance):
    port = ports(instance)[1]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))
        r = gcs("upload", str(ROOT / "missions" / "figure8.yaml"), "--connect", f"udpin:127.0.0.1:{port}",
                cwd=tmp_path, timeout=60)
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert r.stderr.startswith(f"gcs: cannot open udpin:127.0.0.1:{port}: Address already in use")


@pytest.mark.parametrize("args, words", [
    (("fly", "--speedup", "-1"), "--speedup: must be 0"),
    (("launch", "--start-ned", "1,2"), "--start-ned: expected N,E,D"),
    (("tune", "--controller", "pid", "--particles", "0", "--out", "x"), "--particles: must be at least 1"),
])
def test_bad_usage_is_status_2(args, words, tmp_path):
    r = gcs(*args, cwd=tmp_path, timeout=60)
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr


def test_a_campaign_folder_without_resume_is_status_2(tmp_path):
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "campaign.json").write_text("{}\n")
    r = gcs("tune", "--controller", "pid", "--out", "c", cwd=tmp_path, timeout=60)
    assert r.returncode == 2
    assert r.stderr == "gcs: c already holds a campaign: pass --resume to continue it, or pick a new --out\n"


def test_ctrl_c_during_a_flight_is_status_130_and_stops_the_pair(tmp_path, instance):
    proc = subprocess.Popen([sys.executable, "-m", "gcs", "fly", "--speedup", "1", "--instance", str(instance),
                             "--out", "run"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stdout.readline()           # the pair is up
    used = re.fullmatch(r"flying missions/figure8.yaml with smc on instance (\d+)\n", first)
    assert used, first
    time.sleep(3.0)                          # the figure-8 is flying, in real time (29 s)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err == "gcs: interrupted\n" and out == ""
    assert not (tmp_path / "run" / "summary.json").exists()
    from gcs.processes import _free
    with held(int(used.group(1))) as flown:      # gcs let it go: another test may claim it at once
        busy = [p for p in ports(flown) if not _free(p)]
    assert busy == [], f"instance {flown}'s udp ports {busy} are still bound after gcs exited"


def test_launch_on_a_busy_instance_prints_no_banner_and_exits_1_with_the_fcs_reason(tmp_path, instance):
    """The FC's refusal ("fc: instance I: cannot listen ...") starts like its listening line
    ("fc: instance I, smc, ..."): launch must not take it for ready and print a banner."""
    fc_port = ports(instance)[2]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", fc_port))
        r = gcs("launch", "--instance", str(instance), "--log-dir", "logs", cwd=tmp_path, timeout=120)
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.splitlines()[-1] == (f"gcs: fc: instance {instance}: cannot listen on udp 127.0.0.1:{fc_port} "
                                         "(Address already in use): is another flight controller running on it?")
