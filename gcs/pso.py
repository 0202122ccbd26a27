"""Particle Swarm Optimization as in Baldini et al. (2017) §4, eq 43–44 and Algorithm 1.

    v(t+1) = λ v(t) + r1 rand(0,1) (p(t) − x(t)) + r2 rand(0,1) (g(t) − x(t))    (43)
    x(t+1) = x(t) + v(t+1)                                                      (44)

Particles start uniformly at random in the bounds, velocities uniformly in [vmin, vmax]
with vmax = −vmin = velocity_fraction · (upper − lower). Choices the paper leaves open,
stated: rand(0,1) is drawn per particle and per dimension; velocities are clamped to
[vmin, vmax]; a particle leaving the bounds is put back on the bound it crossed and that
velocity component is zeroed. Defaults λ = 0.6, r1 = r2 = 1.8 (the setting usually
attributed to Karaboga & Akay 2009, not checked against the original; override them).

The swarm is synchronous: a whole iteration is evaluated (in any order, in parallel),
then p, g, v, x are updated. All randomness comes from one seeded generator, drawn in a
fixed order, so a campaign is a pure function of its seed and its fitness values.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class PSOConfig:
    particles: int = 10
    iterations: int = 50
    inertia: float = 0.6        # λ
    cognitive: float = 1.8      # r1
    social: float = 1.8         # r2
    velocity_fraction: float = 0.2
    seed: int = 0

    def __post_init__(self):
        if self.particles < 1 or self.iterations < 1:
            raise ValueError("PSO needs at least one particle and one iteration")


@dataclass
class Swarm:
    """The state between iterations: enough to continue a campaign exactly."""

    x: np.ndarray
    v: np.ndarray
    p: np.ndarray
    p_fit: np.ndarray
    g: np.ndarray
    g_fit: float
    rng: np.random.Generator
    history: list = field(default_factory=list)   # best fitness after each iteration


class PSO:
    def __init__(self, lower, upper, config: PSOConfig = PSOConfig()):
        self.lo, self.hi = np.asarray(lower, float), np.asarray(upper, float)
        if self.lo.shape != self.hi.shape or np.any(self.hi <= self.lo):
            raise ValueError("every upper bound must be above its lower bound")
        self.cfg = config
        self.vmax = config.velocity_fraction * (self.hi - self.lo)

    def start(self) -> Swarm:
        rng = np.random.Generator(np.random.PCG64(self.cfg.seed))
        n, d = self.cfg.particles, self.lo.size
        x = self.lo + rng.random((n, d)) * (self.hi - self.lo)
        v = -self.vmax + rng.random((n, d)) * 2 * self.vmax
        return Swarm(x=x, v=v, p=x.copy(), p_fit=np.full(n, np.inf), g=x[0].copy(), g_fit=np.inf, rng=rng)

    def tell(self, s: Swarm, fitness) -> None:
        """Algorithm 1 steps 4–7 after the fitness of every particle at s.x is known."""
        f = np.asarray(fitness, float)
        if f.shape != (self.cfg.particles,) or not np.all(np.isfinite(f)):
            raise ValueError("fitness must be one finite number per particle")
        better = f < s.p_fit
        s.p[better], s.p_fit[better] = s.x[better], f[better]
        i = int(np.argmin(s.p_fit))
        if s.p_fit[i] < s.g_fit:
            s.g, s.g_fit = s.p[i].copy(), float(s.p_fit[i])
        s.history.append(s.g_fit)
        r1 = s.rng.random(s.x.shape)
        r2 = s.rng.random(s.x.shape)
        c = self.cfg
        s.v = c.inertia * s.v + c.cognitive * r1 * (s.p - s.x) + c.social * r2 * (s.g - s.x)
        s.v = np.clip(s.v, -self.vmax, self.vmax)
        x = s.x + s.v
        out = (x < self.lo) | (x > self.hi)
        s.v[out] = 0.0
        s.x = np.clip(x, self.lo, self.hi)

    def minimize(self, f: Callable[[np.ndarray], np.ndarray]) -> Swarm:
        """Run all iterations with ``f`` mapping an (n, d) array to n fitness values."""
        s = self.start()
        for _ in range(self.cfg.iterations):
            self.tell(s, f(s.x))
        return s
