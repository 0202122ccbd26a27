#!/usr/bin/env python3
"""Mutation check: which realistic bugs do the in-process tests catch?

    python tools/mutate.py [--tree DIR] [--only NAME[,NAME...]] [--list] [--json FILE]
                           [--timeout S] [--keep]

Each mutation below is (name, file, exact old text, new text, why it matters). The tree
(``--tree``, default: the checkout this script lives in) is copied ONCE to a scratch
directory; the real tree is never written. Then, one mutation at a time: write the mutated
file, run the in-process test files with ``python -m pytest -x``, and put the original
bytes and the original mtime back (os.utime), together with the ``__pycache__`` entries of
that file (bytecode and numba's cache=True index/data files). numba keys its on-disk
cache on the source file's mtime and size, so every unmutated kernel stays cached and only
the mutated file recompiles. A mutant is *killed* when pytest fails (or hangs past the
timeout, reported as such) and *survives* when every selected test passes.

The in-process test files are found at run time: test files under tests/ whose source
mentions none of PROCESS_MARKERS, excluding tests/results/ (the golden re-flights of the
committed campaigns: the point is what is caught without them).

An old text that does not occur exactly once in its file is an error naming the
mutation, so the list cannot rot silently. ``--list`` prints the list and checks it
against the tree without running anything.
"""
from __future__ import annotations

import argparse
import fnmatch
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# A test file whose source mentions any of these starts processes (or needs a pair).
PROCESS_MARKERS = ("subprocess", "tests.pairs", "tests.mavpeer", "gcs.processes", "mavsdk", "Pair(",
                   "tests.gcs.campaigns", "gcs.cluster", "multiprocessing", "Popen", "os.fork")
EXCLUDED_DIRS = ("tests/results/",)


@dataclass(frozen=True)
class Mutation:
    name: str
    file: str
    old: str
    new: str
    why: str


M = Mutation
MUTATIONS: tuple[Mutation, ...] = (
    # --- quadlib/indices.py: the fitness PSO minimises -------------------------------------
    M("indices.iae_left_riemann", "quadlib/indices.py",
      '"iae": float(np.trapezoid(a, t))', '"iae": float(np.sum(a[:-1] * np.diff(t)))',
      "IAE by a left Riemann sum instead of the trapezoid: every fitness value shifts"),
    M("indices.ise_left_riemann", "quadlib/indices.py",
      '"ise": float(np.trapezoid(s, t))', '"ise": float(np.sum(s[:-1] * np.diff(t)))',
      "ISE by a left Riemann sum instead of the trapezoid"),
    M("indices.itae_left_riemann", "quadlib/indices.py",
      '"itae": float(np.trapezoid(t * a, t))', '"itae": float(np.sum((t * a)[:-1] * np.diff(t)))',
      "ITAE by a left Riemann sum instead of the trapezoid"),
    M("indices.itse_left_riemann", "quadlib/indices.py",
      '"itse": float(np.trapezoid(t * s, t))', '"itse": float(np.sum((t * s)[:-1] * np.diff(t)))',
      "ITSE by a left Riemann sum instead of the trapezoid"),
    M("indices.t_not_from_first_sample", "quadlib/indices.py",
      "    t = t - t[0]\n", "",
      "ITAE/ITSE weight by absolute time, not time since mission start"),
    M("indices.total_forgets_z", "quadlib/indices.py",
      'out["x"][k] + out["y"][k] + out["z"][k]', 'out["x"][k] + out["y"][k]',
      "the total index (the fitness) leaves out the altitude error"),
    # --- gcs/pso.py -------------------------------------------------------------------------
    M("pso.no_velocity_clamp", "gcs/pso.py",
      "        s.v = np.clip(s.v, -self.vmax, self.vmax)\n", "",
      "velocities are no longer clamped to [vmin, vmax] (the stated choice)"),
    M("pso.no_zeroing_at_bound", "gcs/pso.py",
      "        s.v[out] = 0.0\n", "",
      "a particle put back on a bound keeps the velocity that took it out"),
    M("pso.velocity_fraction_0_5", "gcs/pso.py",
      "velocity_fraction: float = 0.2", "velocity_fraction: float = 0.5",
      "vmax default 0.5 of the range instead of 0.2"),
    M("pso.cognitive_social_swapped", "gcs/pso.py",
      "c.cognitive * r1 * (s.p - s.x) + c.social * r2 * (s.g - s.x)",
      "c.social * r1 * (s.p - s.x) + c.cognitive * r2 * (s.g - s.x)",
      "r1 (cognitive) and r2 (social) of eq 43 trade places"),
    M("pso.random_draws_swapped", "gcs/pso.py",
      "        r1 = s.rng.random(s.x.shape)\n        r2 = s.rng.random(s.x.shape)\n",
      "        r2 = s.rng.random(s.x.shape)\n        r1 = s.rng.random(s.x.shape)\n",
      "the random numbers are drawn in another order: campaigns stop being reproducible"),
    M("pso.inertia_ignored", "gcs/pso.py",
      "s.v = c.inertia * s.v + ", "s.v = s.v + ",
      "λ of eq 43 dropped (inertia 1)"),
    M("pso.gbest_aliases_pbest", "gcs/pso.py",
      "s.g, s.g_fit = s.p[i].copy(), float(s.p_fit[i])", "s.g, s.g_fit = s.p[i], float(s.p_fit[i])",
      "g is a view of one row of p: a later personal best silently moves the global best"),
    # --- fc/control/gains.py ----------------------------------------------------------------
    M("gains.max_tilt_0_3", "quadlib/params.py",
      '"clamp on the commanded |φd| and |θd|", 0.05, 1.2, 0.5)', '"clamp on the commanded |φd| and |θd|", 0.05, 1.2, 0.3)',
      "tilt clamp 0.3 rad instead of 0.5"),
    M("gains.max_tilt_100", "quadlib/params.py",
      '"clamp on the commanded |φd| and |θd|", 0.05, 1.2, 0.5)', '"clamp on the commanded |φd| and |θd|", 0.05, 100.0, 100.0)',
      "no effective tilt clamp"),
    # --- mission speeds: fc/param_store.py (MIS_* → Speeds) and fc/executor.py ----------------
    M("speeds.accel_halved", "fc/param_store.py",
      'v["MIS_LAND_SPD"], v["MIS_ACCEL"])', 'v["MIS_LAND_SPD"], v["MIS_ACCEL"] / 2)',
      "MIS_ACCEL halved on its way into the executor"),
    M("speeds.takeoff_land_swapped", "fc/param_store.py",
      'Speeds(v["MIS_TAKEOFF_SPD"], v["MIS_CRUISE_SPD"], v["MIS_LAND_SPD"], v["MIS_ACCEL"])',
      'Speeds(v["MIS_LAND_SPD"], v["MIS_CRUISE_SPD"], v["MIS_TAKEOFF_SPD"], v["MIS_ACCEL"])',
      "MIS_TAKEOFF_SPD and MIS_LAND_SPD mixed up (positional arguments)"),
    M("executor.change_speed_ignored", "fc/executor.py",
      "                speed = it.param2\n", "                speed = speeds.cruise_m_s\n",
      "DO_CHANGE_SPEED's speed ignored: paths fly at MIS_CRUISE_SPD"),
    M("executor.change_speed_reads_param1", "fc/executor.py",
      "                speed = it.param2\n", "                speed = it.param1\n",
      "DO_CHANGE_SPEED read from param1 (the speed type) instead of param2 (the speed)"),
    M("executor.cruise_speed_20pct_high", "fc/executor.py",
      "    speed = speeds.cruise_m_s\n", "    speed = 1.2 * speeds.cruise_m_s\n",
      "cruise speed off by 20 %"),
    M("executor.takeoff_at_cruise_speed", "fc/executor.py",
      "_takeoff(here, it.altitude_up(home), speeds.takeoff_m_s, seq)",
      "_takeoff(here, it.altitude_up(home), speeds.cruise_m_s, seq)",
      "a mission's takeoff climbs at the cruise speed, not MIS_TAKEOFF_SPD"),
    M("executor.land_at_takeoff_speed", "fc/executor.py",
      "legs.append(_land(here, speeds.land_m_s, speeds.accel_m_s2, seq))",
      "legs.append(_land(here, speeds.takeoff_m_s, speeds.accel_m_s2, seq))",
      "a mission's landing descends at MIS_TAKEOFF_SPD, not MIS_LAND_SPD"),
    M("executor.loiter_hold_ignored", "fc/executor.py",
      "                fly_to(it.local_enu(home), seq)\n            legs.append(_hold(here, it.param1, seq))\n",
      "                fly_to(it.local_enu(home), seq)\n            legs.append(_hold(here, 0.0, seq))\n",
      "NAV_LOITER_TIME does not hold for param1 seconds"),
    M("executor.waypoint_hold_ignored", "fc/executor.py",
      "                flush()\n                legs.append(_hold(here, it.param1, seq))\n",
      "                flush()\n                legs.append(_hold(here, 0.0, seq))\n",
      "a NAV_WAYPOINT's hold time is ignored"),
    M("executor.ramp_slowdown_sign", "fc/executor.py",
      "-k * math.sin(math.pi * tau / Ta)", "k * math.sin(math.pi * tau / Ta)",
      "the feed-forward acceleration of the slow-down ramp has the wrong sign"),
    # --- fc/control/outer.py ----------------------------------------------------------------
    M("outer.kd_term_dropped_x", "fc/control/outer.py",
      "return ad + kd * (vd - v) + kp * (pd - p)", "return ad + kp * (pd - p)",
      "no velocity damping in eq 42's acceleration command"),
    M("outer.kd_uses_position_y", "fc/control/outer.py",
      "    ay = accel_command(y, vy, yd, vyd, ayd, kp, kd)\n    k = tilt_gain",
      "    ay = accel_command(y, y, yd, vyd, ayd, kp, kd)\n    k = tilt_gain",
      "y damping against the y position (x11) instead of the y velocity (x12)"),
    M("outer.yaw_rotation_sign", "fc/control/outer.py",
      "return k * (s * ax - c * ay), k", "return k * (s * ax + c * ay), k",
      "sign in the eq 41 rotation by ψ"),
    M("outer.u1_floor_forgets_g", "fc/control/outer.py",
      "fmax(U1, MIN_U1_FRACTION_OF_WEIGHT * m * g)", "fmax(U1, MIN_U1_FRACTION_OF_WEIGHT * m)",
      "the U1 floor is half the mass, not half the weight: a thrust dip asks for a huge tilt"),
    # --- fc/control/smc.py ------------------------------------------------------------------
    M("smc.beta1_gravity_sign", "fc/control/smc.py",
      "abs(K4 * e8 - g - zd_ddot)", "abs(K4 * e8 + g - zd_ddot)",
      "sign of g in β1 of eq 38"),
    M("smc.pitch_uses_yaw_layer", "fc/control/smc.py",
      "g.K2, g.eps2, g.sigma2, md.b2)", "g.K2, g.eps3, g.sigma2, md.b2)",
      "copy-paste: the pitch surface uses the yaw boundary layer"),
    M("smc.u1_not_clamped", "fc/control/smc.py",
      "return fmax(0.0, -beta1 * sat(S7 / eps4))", "return -beta1 * sat(S7 / eps4)",
      "U1 may go negative (rotors cannot push down)"),
    # --- fc/control/backstepping.py ---------------------------------------------------------
    M("backstepping.u1_no_tilt_compensation", "fc/control/backstepping.py",
      "U1 = m / (math.cos(x1) * math.cos(x3)) * ", "U1 = m * ",
      "U1 not divided by cos φ cos θ: loses height when tilted"),
    M("backstepping.pitch_uses_alpha2", "fc/control/backstepping.py",
      "g.alpha3, g.alpha4, md.b2)", "g.alpha3, g.alpha2, md.b2)",
      "copy-paste: pitch-rate gain taken from roll"),
    # --- fc/control/pid.py ------------------------------------------------------------------
    M("pid.filter_time_constant_confused", "fc/control/pid.py",
      "a = math.exp(-N * dt)", "a = math.exp(-dt / N)",
      "N used as a time constant instead of a frequency in the derivative filter"),
    M("pid.pitch_uses_roll_memory", "fc/control/pid.py",
      "e3, memory[4], _nan(memory[5]), dt)", "e3, memory[2], _nan(memory[3]), dt)",
      "copy-paste: the pitch channel integrates from the roll channel's memory"),
    # --- fc/control/mixer.py ----------------------------------------------------------------
    M("mixer.rotors_2_4_swapped", "fc/control/mixer.py",
      "return (t - p - y, t - r + y, t + p - y, t + r + y)", "return (t - p - y, t + r + y, t + p - y, t - r + y)",
      "roll commands go to the wrong side"),
    M("mixer.yaw_sign", "fc/control/mixer.py",
      "return (t - p - y, t - r + y, t + p - y, t + r + y)", "return (t - p + y, t - r - y, t + p + y, t + r - y)",
      "yaw torque of the wrong sign"),
    # --- fc/compiled_step.py: the lockstep glue around the laws ------------------------------
    M("compiled_step.backstepping_alpha7_alpha8_swapped", "fc/compiled_step.py",
      "k[BS_GAIN.alpha7], k[BS_GAIN.alpha8], m, g)", "k[BS_GAIN.alpha8], k[BS_GAIN.alpha7], m, g)",
      "the compiled step hands backstepping α7 and α8 from each other's slot"),
    M("compiled_step.filter_state_swapped", "fc/compiled_step.py",
      "out[OFILT], out[OFILT + 1], out[OFILT + 2], out[OFILT + 3] = phid, phid_dot, thd, thd_dot",
      "out[OFILT], out[OFILT + 1], out[OFILT + 2], out[OFILT + 3] = phid, thd, phid_dot, thd_dot",
      "the command filter's state written back in the wrong slots"),
    M("compiled_step.omega_sign", "fc/compiled_step.py",
      "return k[OMAX] * (c2 + c4 - c1 - c3)", "return k[OMAX] * (c1 + c3 - c2 - c4)",
      "residual rotor speed Ω of eq 23 with the wrong sign in the compiled step"),
    # --- quadlib/frames.py ------------------------------------------------------------------
    M("frames.quat_ned_to_enu_sign", "quadlib/frames.py",
      "def quat_ned_frd_to_enu_flu(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:\n"
      "    return (_S * (w + z), _S * (x + y), _S * (x - y), _S * (w - z))",
      "def quat_ned_frd_to_enu_flu(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:\n"
      "    return (_S * (w + z), _S * (x + y), _S * (y - x), _S * (w - z))",
      "sign of one component in the NED/FRD → ENU/FLU quaternion conversion"),
    M("frames.euler_pitch_sign", "quadlib/frames.py",
      "s = 2.0 * (w * y - z * x)", "s = 2.0 * (w * y + z * x)",
      "sign in the pitch of euler_zyx_from_quat"),
    M("frames.enu_to_ned_axes", "quadlib/frames.py",
      "    return (y, x, -z)\n", "    return (x, y, -z)\n",
      "ENU → NED keeps East as the first axis"),
    # --- quadlib/flightlog.py ---------------------------------------------------------------
    M("flightlog.x_y_references_swapped", "quadlib/flightlog.py",
      'data[:, COL["x_m"]] - data[:, COL["xd_m"]], data[:, COL["y_m"]] - data[:, COL["yd_m"]]',
      'data[:, COL["x_m"]] - data[:, COL["yd_m"]], data[:, COL["y_m"]] - data[:, COL["xd_m"]]',
      "axis mapping in log_indices: x measured against the y reference"),
    # --- fc/flight.py: log rows and failsafes ------------------------------------------------
    M("flight.log_x_y_swapped", "fc/compiled_step.py",
      "row[1], row[2], row[3], row[4], row[5], row[6] = x[8], x[10], x[6],",
      "row[1], row[2], row[3], row[4], row[5], row[6] = x[10], x[8], x[6],",
      "log rows carry y in the x column: indices from the log are wrong"),
    M("flight.tilt_from_roll_only", "fc/flight.py",
      "math.cos(x[0]) * math.cos(x[2])", "math.cos(x[0])",
      "tilt failsafe ignores pitch"),
    M("flight.position_error_horizontal_only", "fc/flight.py",
      "err = math.dist((x[8], x[10], x[6]), ref_pos)", "err = math.dist((x[8], x[10]), ref_pos[:2])",
      "position failsafe blind to altitude error"),
    M("flight.time_limit_in_minutes", "fc/flight.py",
      "if t > self.limits.time_max_s:", "if t > 60 * self.limits.time_max_s:",
      "FS_TIME_MAX read as minutes"),
    M("flight.any_touchdown_completes", "fc/flight.py",
      'Outcome.COMPLETED if (self.kind == "land" and self.in_mission)', "Outcome.COMPLETED if self.in_mission",
      "an early touchdown in a mission counts as a completed mission (no penalty)"),
    # --- sitl/dynamics.py -------------------------------------------------------------------
    M("dynamics.drag_not_transposed", "sitl/dynamics.py",
      "    Dx, Dy, Dz = to_body(R, ax, ay, az)\n", "    Dx, Dy, Dz = to_world(R, ax, ay, az)\n",
      "air drag rotated with R instead of Rᵀ into the body frame"),
    M("dynamics.gyroscopic_sign", "sitl/dynamics.py",
      "K = l * (T4 - T2) - h * q", "K = l * (T4 - T2) + h * q",
      "sign of the gyroscopic moment on roll (eq 17)"),
    M("dynamics.rk4_weights", "sitl/dynamics.py",
      "h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])", "h6 * (k1[i] + 2.0 * k2[i] + k3[i] + 2.0 * k4[i])",
      "RK4 weights typo (still summing to 6): first order only"),
    # --- sitl/dynamics.py, the terms the compiled simulator inlines ---------------------------
    M("dynamics.gravity_y_copy_paste", "sitl/dynamics.py",
      "return -mg * R[6], -mg * R[7], -mg * R[8]", "return -mg * R[6], -mg * R[6], -mg * R[8]",
      "gravity's body-y component from the x row"),
    M("dynamics.quadratic_drag_without_speed", "sitl/dynamics.py",
      "k = drag_lin + drag_quad * math.sqrt(ax * ax + ay * ay + az * az)", "k = drag_lin + drag_quad",
      "quadratic drag coefficient not multiplied by the airspeed"),
    M("dynamics.gyroscopic_sign_pitch", "sitl/dynamics.py",
      "M = l * (T3 - T1) + h * p", "M = l * (T3 - T1) - h * p",
      "sign of the gyroscopic moment on pitch"),
    # --- quadlib/mission.py: frames of mission items ----------------------------------------
    M("mission.local_ned_axes", "quadlib/mission.py",
      "return self.y, self.x, -self.z", "return self.x, self.y, -self.z",
      "LOCAL_NED item read as if x were East"),
    M("mission.no_cos_latitude", "quadlib/mission.py",
      "east = math.radians(lon_deg - self.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))",
      "east = math.radians(lon_deg - self.lon_deg) * EARTH_RADIUS_M",
      "tangent plane: East not scaled by cos(latitude) (38 % too long at Ancona)"),
    # --- fc/mission_server.py ---------------------------------------------------------------
    M("mission_server.retries_3", "fc/mission_server.py",
      "RETRIES = 5\n", "RETRIES = 3\n",
      "an upload gives up after 3 re-requests instead of 5"),
    M("mission_server.timeout_5s", "fc/mission_server.py",
      "ITEM_TIMEOUT_S = 0.5\n", "ITEM_TIMEOUT_S = 5.0\n",
      "a lost item is re-requested after 5 s instead of 0.5 s"),
    # --- gcs/campaign.py --------------------------------------------------------------------
    M("campaign.no_penalty", "gcs/objective.py",
      'return float(value if summary["completed"] else PENALTY + value)', "return float(value)",
      "a crash or divergence is scored by its IAE alone: a short crash looks good"),
    M("campaign.penalty_100", "gcs/objective.py",
      "PENALTY = 1000.0 ", "PENALTY = 100.0 ",
      "the +1000 penalty becomes +100"),
)
del M

CANARY = "canary.import_breaks"


# ---------------------------------------------------------------------------------------------
def check_mutations(tree: Path, mutations) -> list[str]:
    """Errors for every mutation whose old text does not occur exactly once."""
    errors, seen = [], set()
    for m in mutations:
        if m.name in seen:
            errors.append(f"{m.name}: duplicate mutation name")
        seen.add(m.name)
        path = tree / m.file
        if not path.is_file():
            errors.append(f"{m.name}: {m.file} does not exist in {tree}")
            continue
        n = path.read_text(encoding="utf-8").count(m.old)
        if n != 1:
            errors.append(f"{m.name}: its old text occurs {n} times in {m.file} (must be exactly once): {m.old!r}")
        if m.old == m.new:
            errors.append(f"{m.name}: old and new text are the same")
    return errors


def tracked_files(tree: Path) -> list[str]:
    """Files of the tree as git sees it (tracked plus untracked, not ignored); without git,
    everything but caches."""
    try:
        out = subprocess.run(["git", "-C", str(tree), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                             capture_output=True, check=True).stdout
        return sorted({f for f in out.decode().split("\0") if f})
    except (subprocess.CalledProcessError, FileNotFoundError):
        skip = {".git", "__pycache__", ".pytest_cache", "build"}
        return sorted(str(p.relative_to(tree)) for p in tree.rglob("*")
                      if p.is_file() and not skip & set(p.relative_to(tree).parts)
                      and not any(part.endswith(".egg-info") for part in p.parts))


def copy_tree(tree: Path, dest: Path) -> int:
    n = 0
    for rel in tracked_files(tree):
        src = tree / rel
        if not (src.is_file() or src.is_symlink()):
            continue  # deleted in the working tree
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dest / rel, follow_symlinks=False)
        n += 1
    return n


def select_tests(scratch: Path) -> tuple[list[str], dict[str, str]]:
    """(in-process test files, {excluded file: why}) under scratch/tests."""
    chosen, excluded = [], {}
    for p in sorted((scratch / "tests").rglob("*.py")):
        rel = p.relative_to(scratch).as_posix()
        if not (p.name.startswith("test_") or p.name.endswith("_test.py")):
            continue
        if any(rel.startswith(d) for d in EXCLUDED_DIRS):
            excluded[rel] = "golden re-flights (tests/results/)"
            continue
        text = p.read_text(encoding="utf-8", errors="replace")
        hits = [mk for mk in PROCESS_MARKERS if mk in text]
        if hits:
            excluded[rel] = "starts processes: mentions " + ", ".join(hits)
        else:
            chosen.append(rel)
    return chosen, excluded


def child_env(scratch: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(scratch)        # the scratch copy shadows the editable install
    env.pop("NUMBA_CACHE_DIR", None)        # numba's cache beside the scratch sources
    env.pop("NUMBA_DISABLE_JIT", None)
    env.pop("PYTEST_ADDOPTS", None)
    return env


def imported_from(scratch: Path, env: dict) -> dict:
    code = ("import json, importlib; print(json.dumps({m: importlib.import_module(m).__file__ "
            "for m in ('quadlib', 'fc', 'sitl', 'gcs', 'harness')}))")
    r = subprocess.run([sys.executable, "-c", code], cwd=scratch, env=env, capture_output=True, text=True,
                       timeout=300)
    if r.returncode != 0:
        raise SystemExit(f"cannot import the packages from the scratch tree:\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------------------
@dataclass
class RunResult:
    rc: int | None          # None: timed out
    seconds: float
    output: str

    @property
    def passed(self) -> bool:
        return self.rc == 0

    @property
    def summary(self) -> str:
        """pytest's last line, e.g. '118 passed in 21.7s'."""
        lines = [ln.strip("= ") for ln in self.output.splitlines() if ln.strip()]
        return lines[-1] if lines else ""

    @property
    def n_passed(self) -> int:
        m = re.search(r"(\d+) passed", self.summary)
        return int(m.group(1)) if m else 0

    def first_failure(self) -> str:
        if self.rc is None:
            return "timeout (hang)"
        for line in self.output.splitlines():
            if line.startswith(("FAILED ", "ERROR ")):
                return line[:300]
        lines = [ln for ln in self.output.splitlines() if ln.strip()]
        for ln in lines:
            if "Error" in ln or "error" in ln:
                return f"pytest rc {self.rc}: {ln.strip()[:250]}"
        return f"pytest rc {self.rc}: {(lines[-1] if lines else '').strip()[:250]}"


def run_tests(scratch: Path, files: list[str], env: dict, timeout: float) -> RunResult:
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-n", "0", "-p", "no:cacheprovider", "-rfE",
           f"--rootdir={scratch}", *files]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=scratch, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
        return RunResult(proc.returncode, time.monotonic() - t0, out)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        return RunResult(None, time.monotonic() - t0, out or "")
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise


class Snapshot:
    """A file's bytes and times, plus the __pycache__ entries (bytecode, numba index/data)
    of it and of the numba modules that import it, restored exactly afterwards."""

    def __init__(self, path: Path, dependents: list[Path] = ()):
        self.path = path
        self.data = path.read_bytes()
        st = path.stat()
        self.times = (st.st_atime_ns, st.st_mtime_ns)
        self.caches = {}
        for src in [path, *dependents]:
            for c in self._cache_files(src):
                cs = c.stat()
                self.caches[c] = (c.read_bytes(), (cs.st_atime_ns, cs.st_mtime_ns))
        self.dependents = list(dependents)

    @staticmethod
    def _cache_files(src: Path) -> list[Path]:
        d = src.parent / "__pycache__"
        return sorted(d.glob(src.stem + ".*")) if d.is_dir() else []

    def hide_dependent_caches(self) -> None:
        """numba does not track calls across files: a caller's cache would keep the old
        callee compiled in, so the dependents recompile against the mutant."""
        for src in self.dependents:
            for c in self._cache_files(src):
                if c.suffix in (".nbi", ".nbc"):
                    c.unlink()

    def restore(self) -> None:
        self.path.write_bytes(self.data)
        os.utime(self.path, ns=self.times)
        for src in [self.path, *self.dependents]:
            for c in self._cache_files(src):
                if c not in self.caches:
                    c.unlink()
        for c, (data, times) in self.caches.items():
            c.write_bytes(data)
            os.utime(c, ns=times)
        if self.path.read_bytes() != self.data or self.path.stat().st_mtime_ns != self.times[1]:
            raise SystemExit(f"could not restore {self.path}")


def numba_dependents(scratch: Path, rel: str) -> list[Path]:
    """Other source files with @njit code that import the module ``rel``."""
    mod = rel[:-3].replace("/", ".")
    pkg, _, stem = mod.rpartition(".")
    pat = re.compile(rf"^\s*(from\s+{re.escape(pkg)}\s+import\s+[^\n]*\b{re.escape(stem)}\b|"
                     rf"import\s+{re.escape(mod)}\b|from\s+{re.escape(mod)}\s+import)", re.M)
    out = []
    for p in scratch.rglob("*.py"):
        if p == scratch / rel or "tests" in p.relative_to(scratch).parts:
            continue
        text = p.read_text(encoding="utf-8", errors="replace")
        if "njit" in text and pat.search(text):
            out.append(p)
    return out


def run_mutant(scratch: Path, m: Mutation | None, files, env, timeout) -> RunResult:
    """Apply one mutation (None: the canary), run the tests, restore everything."""
    rel = m.file if m else "quadlib/__init__.py"
    path = scratch / rel
    snap = Snapshot(path, numba_dependents(scratch, rel) if m else [])
    try:
        text = snap.data.decode("utf-8")
        if m is None:
            mutated = 'raise ImportError("tools/mutate.py canary: the scratch tree is what is imported")\n' + text
        else:
            if text.count(m.old) != 1:
                raise SystemExit(f"{m.name}: its old text occurs {text.count(m.old)} times in {m.file}")
            mutated = text.replace(m.old, m.new)
        path.write_bytes(mutated.encode("utf-8"))
        if path.stat().st_mtime_ns == snap.times[1]:
            os.utime(path, ns=(snap.times[0], snap.times[1] + 1_000_000_000))
        snap.hide_dependent_caches()
        return run_tests(scratch, files, env, timeout)
    finally:
        snap.restore()


# ---------------------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tree", type=Path, default=REPO, help="tree to copy and mutate (default: %(default)s)")
    ap.add_argument("--only", action="append", default=[],
                    help="mutation name or glob (repeatable, or comma-separated), e.g. 'pso.*'")
    ap.add_argument("--list", action="store_true", help="list the mutations, check them against the tree, exit")
    ap.add_argument("--json", type=Path, help="write the report here")
    ap.add_argument("--timeout", type=float, help="seconds per mutant (default: max(240, 4 x the baseline))")
    ap.add_argument("--keep", action="store_true", help="keep the scratch copy")
    args = ap.parse_args(argv)
    tree = args.tree.resolve()

    mutations = list(MUTATIONS)
    if args.only:
        pats = [p for arg in args.only for p in arg.split(",") if p]
        mutations = [m for m in MUTATIONS if any(fnmatch.fnmatchcase(m.name, p) for p in pats)]
        if not mutations:
            print(f"--only {' '.join(pats)}: no mutation matches", file=sys.stderr)
            return 2

    errors = check_mutations(tree, mutations)
    if args.list:
        for m in mutations:
            print(f"{m.name:45s} {m.file:28s} {m.why}")
        print(f"{len(mutations)} mutations")
    if errors:
        print("\n".join(["mutation list does not fit the tree " + str(tree) + ":", *errors]), file=sys.stderr)
        return 2
    if args.list:
        return 0

    t_start = time.monotonic()
    scratch = Path(tempfile.mkdtemp(prefix="quadtune-mutate-"))
    report: dict = {"tree": str(tree), "scratch": str(scratch), "python": sys.executable,
                    "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    try:
        n = copy_tree(tree, scratch)
        print(f"copied {n} files of {tree} to {scratch}", flush=True)
        env = child_env(scratch)
        where = imported_from(scratch, env)
        print("packages import from: " + ", ".join(f"{k} {v}" for k, v in where.items()), flush=True)
        if not all(Path(v).resolve().is_relative_to(scratch.resolve()) for v in where.values()):
            print("the scratch tree does not shadow the installed packages", file=sys.stderr)
            return 2
        files, excluded = select_tests(scratch)
        report.update(selected_files=files, excluded_files=excluded)
        print(f"in-process test files ({len(files)}):")
        for f in files:
            print(f"  {f}")
        print(f"left out ({len(excluded)}):")
        for f, why in excluded.items():
            print(f"  {f}: {why}")
        if not files:
            print("no in-process test files found", file=sys.stderr)
            return 2

        print("baseline: the unmutated tree (numba compiles every kernel once) ...", flush=True)
        base = run_tests(scratch, files, env, timeout=args.timeout or 3600)
        report["baseline"] = {"passed": base.passed, "seconds": round(base.seconds, 1), "pytest": base.summary}
        if not base.passed:
            print(base.output[-6000:])
            print(f"STOP: the unmutated tree does not pass its in-process tests ({base.first_failure()}); "
                  "mutants would be meaningless", file=sys.stderr)
            return 1
        print(f"baseline passed in {base.seconds:.1f} s: {base.summary}", flush=True)
        timeout = args.timeout or max(240.0, 4 * base.seconds)
        report["timeout_s"] = timeout

        canary = run_mutant(scratch, None, files, env, timeout)
        report["canary"] = {"name": CANARY, "killed": not canary.passed, "by": canary.first_failure() if not canary.passed else None,
                            "seconds": round(canary.seconds, 1)}
        if canary.passed:
            print("STOP: the canary (quadlib/__init__.py raises on import) survived: the tests do not import "
                  "the scratch tree", file=sys.stderr)
            return 1
        print(f"canary killed as it must be ({canary.first_failure()[:120]}), {canary.seconds:.1f} s", flush=True)

        results = []
        for i, m in enumerate(mutations, 1):
            r = run_mutant(scratch, m, files, env, timeout)
            status = "survived" if r.passed else ("killed (timeout: a hang)" if r.rc is None else "killed")
            by = None if r.passed else r.first_failure()
            note = None
            if r.passed and r.n_passed != base.n_passed:
                note = f"passed {r.n_passed} tests, the baseline {base.n_passed}"
            results.append({"name": m.name, "file": m.file, "why": m.why, "old": m.old, "new": m.new,
                            "status": "survived" if r.passed else ("timeout" if r.rc is None else "killed"),
                            "killed_by": by, "rc": r.rc, "seconds": round(r.seconds, 1), "pytest": r.summary,
                            **({"note": note} if note else {})})
            print(f"[{i:2d}/{len(mutations)}] {status:9s} {m.name:45s} {r.seconds:6.1f} s"
                  + (f"  by {by}" if by else "") + (f"  NOTE: {note}" if note else ""), flush=True)
        killed = [r for r in results if r["status"] != "survived"]
        survivors = [r for r in results if r["status"] == "survived"]
        total_s = time.monotonic() - t_start
        report.update(mutants=results, score={"killed": len(killed), "total": len(results)},
                      survivors=[r["name"] for r in survivors], total_seconds=round(total_s, 1))
        print(f"\nscore: {len(killed)}/{len(results)} killed "
              f"({sum(r['status'] == 'timeout' for r in results)} by timeout); total {total_s / 60:.1f} min")
        if survivors:
            print(f"survivors ({len(survivors)}):")
            for r in survivors:
                print(f"  {r['name']:45s} {r['file']:28s} {r['why']}")
        return 0
    finally:
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(report, indent=1, ensure_ascii=False) + "\n")
            print(f"report: {args.json}")
        if args.keep:
            print(f"scratch copy kept: {scratch}")
        else:
            shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
