"""Tracking indices of eq 45–48: ISE, IAE, ITAE, ITSE of an error signal over [0, T].

Integrated by the trapezoidal rule on the control-rate samples, with t measured from the
first sample (mission start). The FC and the GCS both use this one function.
"""
from __future__ import annotations

import numpy as np

INDEX_NAMES = ("iae", "ise", "itae", "itse")


def indices(t_s, error) -> dict[str, float]:
    """{iae, ise, itae, itse} of one error signal sampled at times t_s (s)."""
    t = np.asarray(t_s, dtype=float)
    e = np.asarray(error, dtype=float)
    if t.size < 2:
        return dict.fromkeys(INDEX_NAMES, 0.0)
    t = t - t[0]
    a, s = np.abs(e), e * e
    return {"iae": float(np.trapezoid(a, t)), "ise": float(np.trapezoid(s, t)),
            "itae": float(np.trapezoid(t * a, t)), "itse": float(np.trapezoid(t * s, t))}


def axis_indices(t_s, err_xyz) -> dict[str, dict[str, float]]:
    """Per axis x, y, z (errors e9, e11, e7) and their sum under 'total'."""
    err = np.asarray(err_xyz, dtype=float)
    out = {axis: indices(t_s, err[:, i]) for i, axis in enumerate("xyz")}
    out["total"] = {k: out["x"][k] + out["y"][k] + out["z"][k] for k in INDEX_NAMES}
    return out
