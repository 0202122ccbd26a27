"""Reference trajectories for the closed-loop tests (world z-up), analytic derivatives."""
from __future__ import annotations

import math

from fc.control import Reference


def hover(x: float, y: float, z: float, yaw: float = 0.0):
    ref = Reference(pos_m=(x, y, z), yaw_rad=yaw)
    return lambda t: ref


def step(before, after, t_step_s: float):
    """A position step from ``before`` to ``after`` at ``t_step_s``."""
    a, b = Reference(pos_m=tuple(before)), Reference(pos_m=tuple(after))
    return lambda t: a if t < t_step_s else b


def figure8(omega_rad_s: float, ax_m: float = 3.0, ay_m: float = 1.5, z_m: float = 2.0):
    """x = ax cos ωt, y = ay sin 2ωt, z constant, yaw 0: the 8 that starts at (ax, 0), with
    its derivatives up to snap."""
    w = omega_rad_s

    def ref(t: float) -> Reference:
        c, s = math.cos(w * t), math.sin(w * t)
        c2, s2 = math.cos(2 * w * t), math.sin(2 * w * t)
        return Reference(pos_m=(ax_m * c, ay_m * s2, z_m),
                         vel_m_s=(-ax_m * w * s, 2 * ay_m * w * c2, 0.0),
                         acc_m_s2=(-ax_m * w * w * c, -4 * ay_m * w * w * s2, 0.0),
                         jerk_m_s3=(ax_m * w ** 3 * s, -8 * ay_m * w ** 3 * c2, 0.0),
                         snap_m_s4=(ax_m * w ** 4 * c, 16 * ay_m * w ** 4 * s2, 0.0))
    return ref
