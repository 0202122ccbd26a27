"""The per-flight log the FC writes and the GCS reads: one row per control period.

Two encodings of the same table: ``.npy`` (float64 as is, with the metadata in a
``.json`` beside it), which the FC writes because it costs 2 ms instead of 150; and
``.csv`` with a '# ' JSON header line and 17 significant digits, which ``gcs fly`` writes
for people. Either way, indices re-computed from the file equal the FC's to the last bit.
"""
from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from quadlib.indices import axis_indices, indices

COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "phi_rad", "theta_rad", "psi_rad",
           "p_rad_s", "q_rad_s", "r_rad_s", "xd_m", "yd_m", "zd_m", "vxd_m_s", "vyd_m_s", "vzd_m_s",
           "axd_m_s2", "ayd_m_s2", "azd_m_s2", "psid_rad", "U1_n", "U2_n", "U3_n", "U4_n_m",
           "c1", "c2", "c3", "c4", "seq")
COL = {name: i for i, name in enumerate(COLUMNS)}


def write(path: Path, rows, meta: dict) -> None:
    """By suffix: .npy (+ .json metadata) or .csv; written to a temp file, then renamed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = np.asarray(rows, dtype=float).reshape(-1, len(COLUMNS))
    if path.suffix == ".npy":
        meta_tmp = path.with_suffix(".json.tmp")
        meta_tmp.write_text(json.dumps({**meta, "columns": list(COLUMNS)}, sort_keys=True) + "\n")
        meta_tmp.replace(path.with_suffix(".json"))
        with open(path.with_suffix(".npy.tmp"), "wb") as f:
            np.save(f, data)
        path.with_suffix(".npy.tmp").replace(path)
        return
    buf = io.StringIO()
    buf.write("# " + json.dumps(meta, sort_keys=True) + "\n")
    buf.write(",".join(COLUMNS) + "\n")
    np.savetxt(buf, data, fmt="%.17g", delimiter=",")
    tmp = path.with_suffix(".tmp")
    tmp.write_text(buf.getvalue())
    tmp.replace(path)


def read(path: Path) -> tuple[np.ndarray, dict]:
    path = Path(path)
    if path.suffix == ".npy":
        meta = json.loads(path.with_suffix(".json").read_text())
        meta.pop("columns", None)
        return np.load(path), meta
    with path.open() as f:
        meta = json.loads(f.readline()[2:])
        f.readline()
        data = np.loadtxt(f, delimiter=",", ndmin=2)
    return data.reshape(-1, len(COLUMNS)), meta


def log_indices(data: np.ndarray) -> dict:
    """Per-axis and total IAE, ISE, ITAE, ITSE of e9, e11, e7, plus yaw."""
    t = data[:, COL["t_s"]]
    err = np.stack([data[:, COL["x_m"]] - data[:, COL["xd_m"]], data[:, COL["y_m"]] - data[:, COL["yd_m"]],
                    data[:, COL["z_m"]] - data[:, COL["zd_m"]]], axis=1)
    out = axis_indices(t, err)
    yaw_err = np.angle(np.exp(1j * (data[:, COL["psi_rad"]] - data[:, COL["psid_rad"]])))
    out["yaw"] = indices(t, yaw_err)
    return out


def flight_metrics(data: np.ndarray) -> dict:
    """What a campaign may score or limit besides the indices, from one flight's log:
    the largest tilt acos(cos φ cos θ) (rad) and tilt rate √(p² + q²) (rad/s), the fraction of
    control periods with a rotor command at 0 or at Ω_max (saturated), the control effort —
    the mean over the flight of Σ_j ċ_j² with c_j = Ω_j/Ω_max and ċ by finite difference
    (1/s²; chattering makes it large) — and the 3-D position RMSE (m) over the flight."""
    if len(data) == 0:
        return {"tilt_max_rad": 0.0, "tilt_rate_max_rad_s": 0.0, "saturated": 0.0, "effort": 0.0, "rmse_3d_m": 0.0}
    c = data[:, [COL["c1"], COL["c2"], COL["c3"], COL["c4"]]]
    tilt = np.arccos(np.clip(np.cos(data[:, COL["phi_rad"]]) * np.cos(data[:, COL["theta_rad"]]), -1.0, 1.0))
    rate = np.hypot(data[:, COL["p_rad_s"]], data[:, COL["q_rad_s"]])
    if len(data) > 1:
        rates = np.diff(c, axis=0) / np.diff(data[:, COL["t_s"]])[:, None]
        effort = float(np.mean(np.sum(rates * rates, axis=1)))
    else:
        effort = 0.0
    err = data[:, [COL["x_m"], COL["y_m"], COL["z_m"]]] - data[:, [COL["xd_m"], COL["yd_m"], COL["zd_m"]]]
    return {"tilt_max_rad": float(np.max(tilt)), "tilt_rate_max_rad_s": float(np.max(rate)),
            "saturated": float(np.mean(np.any((c <= 0.0) | (c >= 1.0), axis=1))), "effort": effort,
            "rmse_3d_m": float(np.sqrt(np.mean(np.sum(err * err, axis=1))))}
