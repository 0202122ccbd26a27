"""The mission executor: mission items → a smooth, time-parameterised reference.

How the reference is built (t = 0 at mission start, world z-up, yaw held at 0 — the
paper's task; item yaw fields are ignored):
- NAV_TAKEOFF: straight up from where the vehicle stands to the item's altitude, on a
  minimum-jerk (quintic) profile lasting Δz / MIS_TAKEOFF_SPD. Its lat/lon are ignored,
  as multicopters do.
- A run of NAV_WAYPOINTs: one path through the leg's start point and every waypoint,
  a cubic spline in chord length s (not-a-knot ends), flown along s at the speed in
  force (MIS_CRUISE_SPD, or the last DO_CHANGE_SPEED) with raised-cosine speed-up and
  slow-down ramps whose peak acceleration is MIS_ACCEL, so the vehicle starts and ends
  the run at rest. Position, velocity P'(s) ṡ and acceleration P''(s) ṡ² + P'(s) s̈ are
  analytic, and so are jerk P''' ṡ³ + 3 P'' ṡ s̈ + P' s⃛ and snap
  6 P''' ṡ² s̈ + 3 P'' s̈² + 4 P'' ṡ s⃛ + P' s⁗ (P'''' = 0 within a cubic piece). A waypoint hold time, a NAV_LOITER_TIME or a DO_CHANGE_SPEED ends the run.
- NAV_LOITER_TIME: fly to its point as above, then hold for param1 seconds.
- NAV_LAND: fly to its point at the current height if it has one, then descend at
  MIS_LAND_SPD (raised-cosine ramp in) and keep descending until touchdown.

Outside a mission (the modes and commands of fc.state_machine): a goto (DO_REPOSITION,
an offboard position setpoint) is a one-segment path at the speed in force, then a hold;
RTL climbs to its height if lower (the takeoff profile), flies home level and lands; an
offboard velocity setpoint ramps the reference velocity to it at MIS_ACCEL and integrates it.

Every leg gives position, velocity, acceleration, jerk and snap (m, m/s, m/s², m/s³, m/s⁴)
in closed form. Where a derivative jumps (the ends of a takeoff, the start and end of a
speed ramp, the end of a velocity plan's ramp) the value given is the one just after the
instant: the derivative of what is flown next.
"""
from __future__ import annotations

import bisect
import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.interpolate import CubicSpline

from fc.control import Reference, types
from quadlib import mission as M
from quadlib.jit import cache_follows, njit

ZERO = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Speeds:
    takeoff_m_s: float = 0.5
    cruise_m_s: float = 1.0
    land_m_s: float = 0.4
    accel_m_s2: float = 1.0


@dataclass
class Leg:
    duration_s: float
    fn: Callable[[float], tuple]           # τ → (pos, vel, acc, jerk, snap)
    seq: int | Callable[[float], int]      # mission item being flown
    kind: str
    end: tuple = ZERO                      # position at the end (for the next leg)
    fill: Callable | None = None           # (τ, buf, at) → seq, fn's values written to buf[at:at + 15]
    # (shape, ramp or the shape's constants, knots, coef, seqs as int64): what leg_fill takes, for fc.lockstep
    compiled: tuple | None = None

    def seq_at(self, tau: float) -> int:
        return self.seq(tau) if callable(self.seq) else self.seq


# the shapes of leg the FC's compiled answer flies (Leg.compiled's first item, fc.lockstep):
# their fills below write what the leg's fn gives, bit for bit (tests/fc/test_executor_compiled.py)
SPLINE, TAKEOFF, LAND, HOLD = range(4)
_NO_KNOTS, _NO_COEF = np.zeros(1), np.zeros((1, 3, 4))


def _compiled(shape: int, constants, seq: int) -> tuple | None:
    """Leg.compiled for a leg of one ``shape`` flying mission item ``seq``: (shape, its seven
    constants, knots, coefficients, seqs) as fc.lockstep takes a spline's; None unless every
    constant is a Python float or int (the fill computes in float64, the leg's fn in the
    constants' own type: a numpy float32 start would round otherwise)."""
    if not all(isinstance(v, (float, int)) and not isinstance(v, bool) for v in constants):
        return None
    c = tuple(float(v) for v in constants)
    return shape, c + (0.0,) * (7 - len(c)), _NO_KNOTS, _NO_COEF, np.array([seq], np.int64)


def _hold(point, duration, seq, kind="hold") -> Leg:
    p = tuple(point)
    return Leg(duration, lambda tau: (p, ZERO, ZERO, ZERO, ZERO), seq, kind, p, compiled=_compiled(HOLD, p, seq))


def _takeoff(start, altitude, speed, seq) -> Leg:
    x0, y0, z0 = start
    dz = altitude - z0
    T = max(abs(dz) / speed, 1.0)
    c = (T, x0, y0, z0, dz, 2.0, 3.0)
    return Leg(T, _read_in_python(_takeoff_fill, c), seq, "takeoff", (x0, y0, altitude),
               compiled=_compiled(TAKEOFF, c, seq))


def _read_in_python(fill, c):
    """A leg's fn(tau) → (pos, vel, acc, jerk, snap) from the text of its compiled ``fill``
    (_takeoff_fill, _land_fill) run by the interpreter: the shape's expressions are written
    once, compiled for the FC's answer (leg_fill) and read as Python here, for Plan.reference
    and the readable path (tests/fc/test_executor_compiled.py holds the two to the same bits)."""
    text = getattr(fill, "py_func", fill)   # numba's dispatcher keeps the Python function

    def fn(tau):
        b = np.empty(15)
        text(tau, c, b, 0)
        v = b.tolist()
        return tuple(v[0:3]), tuple(v[3:6]), tuple(v[6:9]), tuple(v[9:12]), tuple(v[12:15])
    return fn


def _ramp_profile(length, speed, accel):
    """The constants of a ramp along a path of ``length`` starting and ending at rest:
    (T, (v, Ta, Tc, T, k, s_ramp, length)) for _ramp."""
    v = min(speed, math.sqrt(2 * accel * length / math.pi))
    Ta = math.pi * v / (2 * accel)
    s_ramp = v * Ta / 2
    Tc = (length - 2 * s_ramp) / v
    T = 2 * Ta + Tc
    k = v * math.pi / (2 * Ta)
    return T, tuple(float(c) for c in (v, Ta, Tc, T, k, s_ramp, length))


@njit(cache=True)
def _ramp(t, ramp):
    """s(t), ṡ, s̈ of the raised-cosine speed-up, cruise and slow-down of _ramp_profile."""
    v, Ta, Tc, T, k, s_ramp, length = ramp
    if t <= 0:
        return 0.0, 0.0, 0.0
    if t < Ta:
        return (v / 2 * (t - Ta / math.pi * math.sin(math.pi * t / Ta)), v / 2 * (1 - math.cos(math.pi * t / Ta)),
                k * math.sin(math.pi * t / Ta))
    if t <= Ta + Tc:
        return s_ramp + v * (t - Ta), v, 0.0
    if t < T:
        tau = T - t
        return (length - v / 2 * (tau - Ta / math.pi * math.sin(math.pi * tau / Ta)),
                v / 2 * (1 - math.cos(math.pi * tau / Ta)), -k * math.sin(math.pi * tau / Ta))
    return length, 0.0, 0.0


@njit(cache=True)
def _ramp_higher(t, ramp):
    """s⃛(t), s⁗ of _ramp: k (π/Ta) cos, −k (π/Ta)² sin while speeding up; k (π/Ta) cos and
    +k (π/Ta)² sin of the time left while slowing down; 0 at cruise and at rest."""
    v, Ta, Tc, T, k, s_ramp, length = ramp
    w = math.pi / Ta
    if t < 0:
        return 0.0, 0.0
    if t < Ta:
        return k * w * math.cos(w * t), -k * w * w * math.sin(w * t)
    if t < Ta + Tc:
        return 0.0, 0.0
    if t < T:
        tau = T - t
        return k * w * math.cos(w * tau), k * w * w * math.sin(w * tau)
    return 0.0, 0.0


@njit(cache=True)
def _axis(c, u, ds, dds):
    """Position, velocity and acceleration along one axis of a cubic c = (c3, c2, c1, c0) at
    u past its knot, flown at ṡ = ds, s̈ = dds (Horner)."""
    c3, c2, c1, c0 = c[0], c[1], c[2], c[3]
    t1 = (3.0 * c3 * u + 2.0 * c2) * u + c1
    t2 = 6.0 * c3 * u + 2.0 * c2
    return ((c3 * u + c2) * u + c1) * u + c0, t1 * ds, t2 * ds * ds + t1 * dds


@njit(cache=True)
def _axis_higher(c, u, ds, dds, d3s, d4s):
    """Jerk and snap along one axis of the cubic c at u past its knot (chain rule; the
    fourth derivative of a cubic is 0): P3 ṡ³ + 3 P2 ṡ s̈ + P1 s⃛ and
    6 P3 ṡ² s̈ + 3 P2 s̈² + 4 P2 ṡ s⃛ + P1 s⁗, Pn the n-th derivative in s."""
    c3, c2, c1 = c[0], c[1], c[2]
    t1 = (3.0 * c3 * u + 2.0 * c2) * u + c1
    t2 = 6.0 * c3 * u + 2.0 * c2
    t3 = 6.0 * c3
    jerk = t3 * ds * ds * ds + 3.0 * t2 * ds * dds + t1 * d3s
    snap = 6.0 * t3 * ds * ds * dds + 3.0 * t2 * dds * dds + 4.0 * t2 * ds * d3s + t1 * d4s
    return jerk, snap


@njit(cache=True)
def _spline_fill(tau, ramp, knots, coef, buf, at):
    """Position, velocity, acceleration, jerk and snap (x, y, z each) at time tau on the
    spline with coef[i, axis] = (c3, c2, c1, c0) on [knots[i], knots[i+1]], flown along its
    ramp, into buf[at:at + 15]; returns how many knots lie at or before the point. Compiled:
    scipy's per-call overhead was a third of a control step, and this loop in Python a sixth."""
    s, ds, dds = _ramp(tau, ramp)
    d3s, d4s = _ramp_higher(tau, ramp)
    passed = np.searchsorted(knots, s, side="right")
    i = min(max(passed - 1, 0), coef.shape[0] - 1)
    u = s - knots[i]
    for a in range(3):
        buf[at + a], buf[at + 3 + a], buf[at + 6 + a] = _axis(coef[i, a], u, ds, dds)
        buf[at + 9 + a], buf[at + 12 + a] = _axis_higher(coef[i, a], u, ds, dds, d3s, d4s)
    return passed


@njit(cache=True)
def _takeoff_fill(tau, c, buf, at):
    """A take-off's reference at tau into buf[at:at + 15] (c: T, x0, y0, z0, dz, 2.0, 3.0): the
    quintic s(u) = u³ (10 − 15u + 6u²), u = τ/T, its derivatives (s⃛, s⁗ only during it; the
    hold after it has none), along z. Its powers are libm's pow, as Python's ``**`` (the
    readable text before session 15) and math.pow are, compiled too only because the exponents
    come in with the constants: LLVM makes pow(x, 2.0) x * x, which differs from libm's in
    79 of 100,000 x in [0, 1]."""
    T, x0, y0, z0, dz, two, three = c
    u = types.fmin(types.fmax(tau / T, 0.0), 1.0)
    s = math.pow(u, three) * (10 - 15 * u + 6 * u * u)
    ds = 30 * u * u * math.pow(1 - u, two) / T
    dds = 60 * u * (1 - u) * (1 - 2 * u) / (T * T)
    if 0.0 <= tau < T:
        d3s = (60 - 360 * u + 360 * u * u) / (T * T * T)
        d4s = (720 * u - 360) / (T * T * T * T)
    else:
        d3s = d4s = 0.0
    vals = (x0, y0, z0 + dz * s, 0.0, 0.0, dz * ds, 0.0, 0.0, dz * dds, 0.0, 0.0, dz * d3s, 0.0, 0.0, dz * d4s)
    for j in range(15):
        buf[at + j] = vals[j]


@njit(cache=True)
def _land_fill(tau, c, buf, at):
    """A landing's reference at tau into buf[at:at + 15] (c: speed, Ta, x0, y0, z0): the
    raised-cosine speed-up to ``speed`` over Ta, then a constant descent, down z."""
    speed, Ta, x0, y0, z0 = c[0], c[1], c[2], c[3], c[4]
    if tau < Ta:
        s = speed / 2 * (tau - Ta / math.pi * math.sin(math.pi * tau / Ta))
        v = speed / 2 * (1 - math.cos(math.pi * tau / Ta))
        a = speed * math.pi / (2 * Ta) * math.sin(math.pi * tau / Ta)
        w = math.pi / Ta
        j = speed * math.pi / (2 * Ta) * w * math.cos(w * tau)
        sn = -speed * math.pi / (2 * Ta) * w * w * math.sin(w * tau)
    else:
        s, v, a = speed * Ta / 2 + speed * (tau - Ta), speed, 0.0
        j = sn = 0.0
    vals = (x0, y0, z0 - s, 0.0, 0.0, -v, 0.0, 0.0, -a, 0.0, 0.0, -j, 0.0, 0.0, -sn)
    for k in range(15):
        buf[at + k] = vals[k]


@njit(cache=True)
def leg_fill(shape, tau, ramp, knots, coef, buf, at):
    """The reference of a leg of ``shape`` at its time tau into buf[at:at + 15] (its fill's,
    or its fn's, values); returns how many knots lie at or before the point (0 off a spline),
    or −1, buf untouched, for a shape it does not know."""
    if shape == SPLINE:
        return _spline_fill(tau, ramp, knots, coef, buf, at)
    if shape == TAKEOFF:
        _takeoff_fill(tau, ramp, buf, at)
    elif shape == LAND:
        _land_fill(tau, ramp, buf, at)
    elif shape == HOLD:
        for j in range(15):
            buf[at + j] = ramp[j] if j < 3 else 0.0
    else:
        return -1
    return 0


@njit(cache=True)
def _spline_point(tau, ramp, knots, coef):
    """_spline_fill's values as (pos, vel, acc, jerk, snap)."""
    b = np.empty(15)
    _spline_fill(tau, ramp, knots, coef, b, 0)
    return ((b[0], b[1], b[2]), (b[3], b[4], b[5]), (b[6], b[7], b[8]), (b[9], b[10], b[11]),
            (b[12], b[13], b[14]))


@njit(cache=True)
def _spline_knot(tau, ramp, knots):
    """How many knots lie at or before the point flown at time tau."""
    return np.searchsorted(knots, _ramp(tau, ramp)[0], side="right")


def _path(points, seqs, speed, accel) -> Leg | None:
    """A spline through ``points`` (the first is where the leg starts)."""
    pts, sq = [np.asarray(points[0], float)], [seqs[0]]
    for p, s in zip(points[1:], seqs[1:]):
        p = np.asarray(p, float)
        if np.linalg.norm(p - pts[-1]) > 1e-6:
            pts.append(p)
            sq.append(s)
    if len(pts) < 2:
        return None
    P = np.array(pts)
    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    spline = CubicSpline(knots, P, bc_type="not-a-knot" if len(P) > 3 else "natural", axis=0)
    coef = np.ascontiguousarray(np.transpose(spline.c, (1, 2, 0)))   # [segment, axis, power 3..0]
    T, ramp = _ramp_profile(knots[-1], speed, accel)

    def fn(tau):
        return _spline_point(tau, ramp, knots, coef)

    def seq(tau):
        return sq[min(_spline_knot(tau, ramp, knots), len(sq) - 1)]

    def fill(tau, buf, at):
        return sq[min(_spline_fill(tau, ramp, knots, coef, buf, at), len(sq) - 1)]
    return Leg(T, fn, seq, "path", tuple(P[-1].tolist()), fill, (SPLINE, ramp, knots, coef, np.array(sq, np.int64)))


def warm_up() -> Leg:
    """Compile (or load from numba's cache) the spline evaluation before the first flight;
    the small path leg it flew (fc.lockstep's warm-up flies it too)."""
    leg = _path([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 1.0)], [0, 1, 2, 3], 1.0, 1.0)
    leg.fn(0.5)
    leg.seq(0.5)
    leg.fill(0.5, np.zeros(15), 0)
    return leg


def _land(start, speed, accel, seq) -> Leg:
    x0, y0, z0 = start
    Ta = math.pi * speed / (2 * accel)
    c = (speed, Ta, x0, y0, z0)
    return Leg(math.inf, _read_in_python(_land_fill, c), seq, "land", (x0, y0, -math.inf),
               compiled=_compiled(LAND, c, seq))


@dataclass
class Plan:
    """Legs flown one after another; ``reference(t)`` for t ≥ 0 s since the plan began."""

    legs: list = field(default_factory=list)

    def __post_init__(self):
        self.starts = []
        t = 0.0
        for leg in self.legs:
            self.starts.append(t)
            t += leg.duration_s
        self.duration_s = t

    def _index(self, t: float) -> int:
        """The leg flown at t, before the plan's end."""
        return max(0, bisect.bisect_right(self.starts, t) - 1)

    def locate(self, t: float):
        i = self._index(t)
        if t >= self.duration_s and self.legs and math.isfinite(self.duration_s):
            i = len(self.legs) - 1
        return self.legs[i], min(t - self.starts[i], self.legs[i].duration_s)

    def window(self, t: float):
        """(start, duration, Leg.compiled) of the leg ``locate(t)`` finds, if it has a compiled
        fill: every t' in [start, start + duration) finds it too, at min(t' − start, duration);
        None for any other leg."""
        if t >= self.duration_s or not self.legs:
            return None
        i = self._index(t)
        leg = self.legs[i]
        return None if leg.compiled is None else (self.starts[i], leg.duration_s, leg.compiled)

    def reference(self, t: float) -> tuple[Reference, int, str]:
        """(reference, current mission item seq, leg kind) at time t."""
        leg, tau = self.locate(t)
        pos, vel, acc, jerk, snap = leg.fn(tau)
        return (Reference(pos_m=pos, vel_m_s=vel, acc_m_s2=acc, jerk_m_s3=jerk, snap_m_s4=snap), leg.seq_at(tau),
                leg.kind)

    def fill(self, t: float, buf, at: int) -> tuple[int, str]:
        """reference(t)'s position, velocity, acceleration, jerk and snap into buf[at:at + 15]
        (a flight's compiled step reads them there); returns (seq, leg kind)."""
        leg, tau = self.locate(t)
        if leg.fill is not None:
            return leg.fill(tau, buf, at), leg.kind
        pos, vel, acc, jerk, snap = leg.fn(tau)
        buf[at:at + 15] = (*pos, *vel, *acc, *jerk, *snap)
        return leg.seq_at(tau), leg.kind


def hold_plan(point) -> Plan:
    return Plan([_hold(point, math.inf, -1)])


def land_plan(point, speeds: Speeds) -> Plan:
    return Plan([_land(point, speeds.land_m_s, speeds.accel_m_s2, -1)])


def takeoff_plan(point, altitude, speeds: Speeds) -> Plan:
    leg = _takeoff(point, altitude, speeds.takeoff_m_s, -1)
    return Plan([leg, _hold(leg.end, math.inf, -1)])


def goto_plan(start, target, speeds: Speeds) -> Plan:
    """From ``start`` to ``target`` (x, y, z up, m) at MIS_CRUISE_SPD (or the speed in force)
    on one path starting and ending at rest, then hold there."""
    leg = _path([start, target], [-1, -1], speeds.cruise_m_s, speeds.accel_m_s2)
    legs = [dataclasses.replace(leg, kind="goto")] if leg is not None else []
    return Plan(legs + [_hold(tuple(float(c) for c in target), math.inf, -1)])


def rtl_plan(start, home, return_alt_m: float, speeds: Speeds) -> Plan:
    """Return to launch from ``start``: climb to ``return_alt_m`` if lower, fly level to
    above ``home`` (x, y, m), land there."""
    legs, here = [], tuple(start)
    if here[2] < return_alt_m:
        climb = _takeoff(here, return_alt_m, speeds.takeoff_m_s, -1)
        legs.append(dataclasses.replace(climb, kind="rtl"))
        here = climb.end
    above = (float(home[0]), float(home[1]), here[2])
    leg = _path([here, above], [-1, -1], speeds.cruise_m_s, speeds.accel_m_s2)
    if leg is not None:
        legs.append(dataclasses.replace(leg, kind="rtl"))
    legs.append(_land(above, speeds.land_m_s, speeds.accel_m_s2, -1))
    return Plan(legs)


def velocity_plan(start, vel_start, vel, accel_m_s2: float) -> Plan:
    """An offboard velocity setpoint ``vel`` (m/s, z up) from ``start`` (m) with the reference
    moving at ``vel_start``: the velocity ramps linearly to ``vel`` at ``accel_m_s2`` over
    T = |Δv| / a, the position is its integral (closed form), then constant velocity; jerk
    and snap are 0 throughout (the acceleration steps at 0 and at T)."""
    p0, v0, v1 = (tuple(float(c) for c in t) for t in (start, vel_start, vel))
    dv = tuple(b - a for a, b in zip(v0, v1))
    T = math.sqrt(sum(c * c for c in dv)) / accel_m_s2
    a = tuple(c / T for c in dv) if T > 0 else ZERO

    def fn(tau):
        if tau < T:
            return (tuple(p + u * tau + 0.5 * c * tau * tau for p, u, c in zip(p0, v0, a)),
                    tuple(u + c * tau for u, c in zip(v0, a)), a, ZERO, ZERO)
        return (tuple(p + (u + w) / 2 * T + w * (tau - T) for p, u, w in zip(p0, v0, v1)), v1, ZERO, ZERO, ZERO)
    return Plan([Leg(math.inf, fn, -1, "velocity", p0)])


def mission_plan(items: list[M.Item], home: M.Home, start, speeds: Speeds, first: int = 0) -> Plan:
    """The legs of ``items[first:]`` flown from ``start`` (x, y, z up, m); a home item 0
    (quadlib.mission.home_item, ArduPilot's convention) is not flown."""
    if first == 0 and M.home_item(items, home):
        first = 1
    legs: list[Leg] = []
    here = tuple(start)
    speed = speeds.cruise_m_s
    run_pts, run_seq = [], []

    def flush():
        nonlocal here
        if run_pts:
            leg = _path([here] + run_pts, [run_seq[0]] + run_seq, speed, speeds.accel_m_s2)
            if leg is not None:
                legs.append(leg)
                here = leg.end
            run_pts.clear()
            run_seq.clear()

    def fly_to(point, seq):
        nonlocal here
        leg = _path([here, point], [seq, seq], speed, speeds.accel_m_s2)
        if leg is not None:
            legs.append(leg)
            here = leg.end

    for seq in range(first, len(items)):
        it = items[seq]
        if it.command == M.DO_CHANGE_SPEED:
            flush()
            if it.param2 > 0:
                speed = it.param2
        elif it.command == M.NAV_TAKEOFF:
            flush()
            leg = _takeoff(here, it.altitude_up(home), speeds.takeoff_m_s, seq)
            legs.append(leg)
            here = leg.end
        elif it.command == M.NAV_WAYPOINT:
            run_pts.append(it.local_enu(home))
            run_seq.append(seq)
            if it.param1 > 0:
                flush()
                legs.append(_hold(here, it.param1, seq))
        elif it.command == M.NAV_LOITER_TIME:
            flush()
            if it.has_position():
                fly_to(it.local_enu(home), seq)
            legs.append(_hold(here, it.param1, seq))
        elif it.command == M.NAV_LAND:
            flush()
            if it.has_position():
                e, n, _ = it.local_enu(home)
                fly_to((e, n, here[2]), seq)
            legs.append(_land(here, speeds.land_m_s, speeds.accel_m_s2, seq))
            break
    flush()
    if not legs or math.isfinite(sum(leg.duration_s for leg in legs)):
        legs.append(_hold(here, math.inf, len(items) - 1))
    return Plan(legs)


cache_follows(__name__, types)   # the fills inline CPython's min and max
