"""What the simulator reports: the true state in NED/FRD, noisy if the vehicle file says
so, rounded to float32 exactly as the ODOMETRY message carries it."""
from __future__ import annotations

import math

import numpy as np

from quadlib import frames
from quadlib.simlink import VehicleSample, f32s
from sitl import kernel
from sitl.world import Contact, SimVehicle


def noise_generator(vehicle: SimVehicle) -> np.random.Generator:
    """The sensor-noise stream, seeded apart from the gusts (seed + 1)."""
    return np.random.Generator(np.random.PCG64(int(vehicle.params.disturbances.seed) + 1))


def noisy(vehicle: SimVehicle) -> bool:
    """Whether the vehicle file asks for sensor noise."""
    dist = vehicle.params.disturbances
    return bool(dist.noise_position_std_m or dist.noise_velocity_std_m_s
                or dist.noise_attitude_std_rad or dist.noise_rate_std_rad_s)


def sample(vehicle: SimVehicle, time_usec: int, rng: np.random.Generator | None = None) -> VehicleSample:
    """The report of the state at ``time_usec``; compiled (sitl.kernel.state_sample, the
    same bits as sample_plain) unless the vehicle file asks for noise."""
    if rng is not None and noisy(vehicle):
        return sample_plain(vehicle, time_usec, rng)
    out = np.empty(13)
    kernel.state_sample(vehicle.x, out)
    return _report(vehicle, time_usec, tuple(out.tolist()))


def sample_plain(vehicle: SimVehicle, time_usec: int, rng: np.random.Generator | None = None) -> VehicleSample:
    x = vehicle.x.tolist()
    R = frames.rotation_from_quat(*x[6:10])
    u, v, w = x[3], x[4], x[5]
    vel = (R[0] * u + R[1] * v + R[2] * w, R[3] * u + R[4] * v + R[5] * w, R[6] * u + R[7] * v + R[8] * w)
    pos = (x[0], x[1], x[2])
    q = (x[6], x[7], x[8], x[9])
    rates = (x[10], x[11], x[12])
    dist = vehicle.params.disturbances
    if rng is not None and noisy(vehicle):
        n = rng.standard_normal(12)
        pos = tuple(a + dist.noise_position_std_m * float(b) for a, b in zip(pos, n[0:3]))
        vel = tuple(a + dist.noise_velocity_std_m_s * float(b) for a, b in zip(vel, n[3:6]))
        rates = tuple(a + dist.noise_rate_std_rad_s * float(b) for a, b in zip(rates, n[9:12]))
        q = _perturb(q, [dist.noise_attitude_std_rad * float(b) for b in n[6:9]])
    return _report(vehicle, time_usec, f32s((*frames.pos_enu_to_ned(*pos), *frames.pos_enu_to_ned(*vel),
                                             *frames.quat_enu_flu_to_ned_frd(*q), *frames.rates_flu_to_frd(*rates))))


def _report(vehicle: SimVehicle, time_usec: int, v: tuple) -> VehicleSample:
    """The sample of 13 float32 values: NED position, NED velocity, NED/FRD quaternion, FRD rates."""
    return VehicleSample(time_usec=time_usec, pos_ned_m=v[0:3], vel_ned_m_s=v[3:6], q_ned_frd=v[6:10],
                         rates_frd_rad_s=v[10:13], landed=vehicle.contact is not Contact.AIRBORNE,
                         crashed=vehicle.contact is Contact.CRASHED)


def _perturb(q, rotvec):
    """q ⊗ exp(δ/2): a small body-frame rotation δ (rad) applied to q."""
    a = math.sqrt(sum(r * r for r in rotvec))
    if a == 0.0:
        return q
    s = math.sin(a / 2) / a
    dw, dx, dy, dz = math.cos(a / 2), rotvec[0] * s, rotvec[1] * s, rotvec[2] * s
    w, x, y, z = q
    return (w * dw - x * dx - y * dy - z * dz, w * dx + x * dw + y * dz - z * dy,
            w * dy - x * dz + y * dw + z * dx, w * dz + x * dy - y * dx + z * dw)


def rotor_command(vehicle: SimVehicle, controls) -> tuple:
    """Ω_j in rad/s from normalised controls; NaN/inf → 0, clamped to [0, 1]."""
    top = vehicle.body.omega_max
    return tuple(top * (0.0 if not (c > 0.0) else (1.0 if c > 1.0 else float(c))) for c in controls)
