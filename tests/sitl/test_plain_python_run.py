"""GIVEN the one text of the model (sitl.dynamics) and of the lockstep glue (sitl.kernel),
compiled by numba WHEN the same flights run as plain Python (NUMBA_DISABLE_JIT=1, in a
subprocess) THEN they give the compiled run's numbers to the last bit: the whole
figure-8 flown in process (the FC's log rows), a tumbling vehicle with every term of the
model on (its float64 state) and the lockstep server's compiled period (the bytes it
sends, tests/sitl/test_compiled_period.py's script)."""
from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np

from tests.paths import FIGURE8, ROOT


def figure8_log() -> np.ndarray:
    """The FC's log of the figure-8 flown in process with the default SMC gains."""
    from fc.param_store import ParamStore
    from gcs import missionfile
    from harness.closed_loop import fly_mission
    from quadlib.vehicle import load_vehicle

    mission = missionfile.load(FIGURE8)
    v = load_vehicle()
    flight = fly_mission(v, v, ParamStore("smc"), mission.items, mission.home, start_position_m=(*mission.start_m, 0.0))
    assert flight.summary()["completed"]
    return flight.log_array()


def tumbling_state() -> np.ndarray:
    """The true state after 1 s of uneven rotor commands with products of inertia, CoG
    offset, motor lag, wind, gusts and both drags on (SimVehicle.advance, 1 kHz RK4)."""
    from quadlib.vehicle import Disturbances, load_vehicle
    from sitl.world import SimVehicle

    p = load_vehicle().replace(Ixy_kg_m2=4e-4, Ixz_kg_m2=-1e-4, Iyz_kg_m2=2e-4, cog_offset_m=(0.01, -0.02, 0.03),
                               motor_time_constant_s=0.03,
                               disturbances=Disturbances(wind_ned_m_s=(1.0, -0.5, 0.2), gust_std_m_s=0.5,
                                                         drag_linear_n_s_m=0.1, drag_quadratic_n_s2_m2=0.05, seed=4))
    v = SimVehicle(p, start_position_m=(0.0, 0.0, 20.0))
    hover = p.hover_rotor_speed_rad_s
    for k in range(250):
        t = 0.004 * k
        v.advance((hover * (1.05 + 0.05 * math.sin(9 * t)), hover * 0.98, hover * (1.0 + 0.03 * math.cos(5 * t)),
                   hover * 1.02), 0.004)
    assert v.x[2] > 0.0 and abs(v.x[10]) > 0.1          # still flying, and tumbling
    return v.x.copy()


def served_bytes() -> bytes:
    """Everything the lockstep server sends, and its final state, over the compiled-period
    script (lift-off, flight, duplicates, bad commands, a touchdown and a crash)."""
    from tests.sitl.test_compiled_period import drive

    sent, x, *_ = drive(True)
    return b"".join(len(d).to_bytes(2, "little") + d for d in sent) + x.tobytes()


PLAIN = """
import sys
import numba
import numpy as np
import sitl
from sitl import dynamics, kernel
from tests.sitl.test_plain_python_run import figure8_log, served_bytes, tumbling_state
assert numba.config.DISABLE_JIT
assert not hasattr(kernel.lockstep_step, "signatures") and not hasattr(dynamics.derivative_into, "signatures")
np.save(sys.argv[1], figure8_log())
np.save(sys.argv[2], tumbling_state())
open(sys.argv[3], "wb").write(served_bytes())
print(sitl.__file__)
"""


def test_plain_python_flies_the_compiled_runs_bits(tmp_path):
    import sitl

    log, state, served = tmp_path / "log.npy", tmp_path / "state.npy", tmp_path / "served.bin"
    r = subprocess.run([sys.executable, "-c", PLAIN, str(log), str(state), str(served)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300, env={**os.environ, "NUMBA_DISABLE_JIT": "1"})
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == sitl.__file__          # the subprocess flew this checkout's simulator
    plain_log, compiled_log = np.load(log), figure8_log()
    assert plain_log.shape == compiled_log.shape and len(compiled_log) > 5000
    assert np.array_equal(plain_log, compiled_log)
    plain_x, compiled_x = np.load(state), tumbling_state()
    assert np.array_equal(plain_x, compiled_x) and plain_x.tobytes() == compiled_x.tobytes()
    assert served.read_bytes() == served_bytes()
