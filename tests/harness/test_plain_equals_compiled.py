"""GIVEN the figure-8 flown in-process (simulator world + FC flight core) THEN the run with
numba switched off (NUMBA_DISABLE_JIT=1: every @njit text runs as plain Python, the test
oracle of STYLE.md point 10) gives the compiled run's log bit for bit, for all three laws,
with the command filter (POS_REF_MODE 0) and with the analytic references (1).
Each formula exists once, so this checks that numba compiles it to the same arithmetic."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from fc.param_store import ParamStore
from gcs import missionfile
from harness.closed_loop import fly_mission
from quadlib.vehicle import load_vehicle
from tests.paths import FIGURE8

LAWS = ("pid", "backstepping", "smc")
FLY = """
import sys
import numpy as np
from fc import compiled_step as kernel
from fc.param_store import ParamStore
from gcs import missionfile
from harness.closed_loop import fly_mission
from quadlib.vehicle import load_vehicle
from sitl import kernel as sim_kernel
assert not hasattr(kernel.step, "py_func") and not hasattr(sim_kernel.lockstep_step, "py_func"), "numba is on"
m = missionfile.load(sys.argv[1])
v = load_vehicle()
for law, out in zip(sys.argv[3::2], sys.argv[4::2]):
    store = ParamStore(law)
    assert store.set("POS_REF_MODE", int(sys.argv[2])) is None
    f = fly_mission(v, v, store, m.items, m.home, start_position_m=(*m.start_m, 0.0))
    np.save(out, np.array(f.rows))
"""


@pytest.mark.parametrize("ref_mode", [0, 1])
def test_the_plain_python_figure8_equals_the_compiled_one_bit_for_bit(tmp_path, ref_mode):
    outs = {law: tmp_path / f"{law}.npy" for law in LAWS}
    args = [a for law in LAWS for a in (law, str(outs[law]))]
    r = subprocess.run([sys.executable, "-c", FLY, str(FIGURE8), str(ref_mode), *args], capture_output=True, text=True,
                       timeout=600, env={**os.environ, "NUMBA_DISABLE_JIT": "1"})
    assert r.returncode == 0, r.stderr
    m = missionfile.load(FIGURE8)
    v = load_vehicle()
    for law in LAWS:
        store = ParamStore(law)
        assert store.set("POS_REF_MODE", ref_mode) is None
        compiled = np.array(fly_mission(v, v, store, m.items, m.home, start_position_m=(*m.start_m, 0.0)).rows)
        plain = np.load(outs[law])
        assert compiled.shape == plain.shape and compiled.shape[0] > 7000     # the whole 29 s figure-8
        assert np.array_equal(compiled, plain), f"{law}: first difference at row {np.argmax((compiled != plain).any(axis=1))}"
