"""The PSO core against known optima and against pyswarms' GlobalBestPSO."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gcs.pso import PSO, PSOConfig


def sphere(x):
    return np.sum(x * x, axis=1)


def rosenbrock(x):
    return np.sum(100 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1 - x[:, :-1]) ** 2, axis=1)


def rastrigin(x):
    return 10 * x.shape[1] + np.sum(x * x - 10 * np.cos(2 * np.pi * x), axis=1)


@pytest.mark.parametrize("f, lo, hi, d, optimum, xstar, tol", [
    (sphere, -5.12, 5.12, 4, 0.0, 0.0, 1e-6),
    (rosenbrock, -2.0, 2.0, 2, 0.0, 1.0, 1e-3),
    (rastrigin, -5.12, 5.12, 2, 0.0, 0.0, 1e-6),
])
def test_finds_known_optima(f, lo, hi, d, optimum, xstar, tol):
    cfg = PSOConfig(particles=30, iterations=300, inertia=0.7298, cognitive=1.49618, social=1.49618, seed=1)
    s = PSO([lo] * d, [hi] * d, cfg).minimize(f)
    assert s.g_fit == pytest.approx(optimum, abs=tol)
    assert np.allclose(s.g, xstar, atol=0.05)


def test_paper_constants_converge_on_the_sphere_with_the_papers_budget():
    s = PSO([-5.12] * 4, [5.12] * 4, PSOConfig(particles=10, iterations=50, seed=0)).minimize(sphere)
    assert s.g_fit < 0.05 and all(a >= b for a, b in zip(s.history, s.history[1:]))


def test_same_seed_same_swarm_bit_for_bit_and_another_seed_differs():
    runs = [PSO([-3] * 3, [3] * 3, PSOConfig(seed=k)).minimize(rastrigin) for k in (4, 4, 5)]
    assert np.array_equal(runs[0].g, runs[1].g) and runs[0].history == runs[1].history
    assert not np.array_equal(runs[0].g, runs[2].g)


def test_non_finite_fitness_is_refused():
    pso = PSO([0, 0], [1, 1], PSOConfig(particles=2, iterations=1))
    with pytest.raises(ValueError, match="finite"):
        pso.tell(pso.start(), [1.0, float("nan")])


@pytest.mark.parametrize("f, lo, hi", [(sphere, -5.12, 5.12), (rastrigin, -5.12, 5.12)])
def test_matches_pyswarms_global_best_with_the_same_constants_and_budget(f, lo, hi, tmp_path, monkeypatch):
    """Independent reference: pyswarms' GlobalBestPSO, λ = 0.6, c1 = c2 = 1.8, 10 × 50, over
    20 seeds each. Both must reach the same quality (medians within a factor of 3)."""
    monkeypatch.chdir(tmp_path)   # pyswarms opens ./report.log on import: not in the checkout
    import pyswarms as ps

    ours, theirs = [], []
    d = 3
    for seed in range(20):
        ours.append(PSO([lo] * d, [hi] * d, PSOConfig(particles=10, iterations=50, seed=seed)).minimize(f).g_fit)
        np.random.seed(seed)
        opt = ps.single.GlobalBestPSO(n_particles=10, dimensions=d, options={"c1": 1.8, "c2": 1.8, "w": 0.6},
                                      bounds=(np.full(d, lo), np.full(d, hi)),
                                      velocity_clamp=(-0.2 * (hi - lo), 0.2 * (hi - lo)))
        cost, _ = opt.optimize(f, iters=50, verbose=False)
        theirs.append(cost)
    a, b = np.median(ours), np.median(theirs)
    assert a <= 3 * b + 1e-9 and b <= 3 * a + 1e-9


def hand_swarm(lo, hi, n, fitness_of, iterations, seed, lam=0.6, r1=1.8, r2=1.8, fraction=0.2):
    """Eq 43–44 and the README's two rules, written out from the docstring with a generator of
    our own: x, v uniform in the bounds and in ±fraction·range; per iteration r1, r2 drawn
    per particle and dimension; |v| clamped to fraction·range; a particle leaving the bounds
    is put on the bound and that velocity component set to 0. Returns the x of each
    iteration, and how often the clamp and the bound rule acted."""
    rng = np.random.Generator(np.random.PCG64(seed))
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    vmax = fraction * (hi - lo)
    x = lo + rng.random((n, lo.size)) * (hi - lo)
    v = -vmax + rng.random((n, lo.size)) * 2 * vmax
    p, pf, g, gf = x.copy(), np.full(n, np.inf), None, np.inf
    xs, clamped, stopped = [x.copy()], 0, 0
    for _ in range(iterations):
        f = fitness_of(x)
        for i in range(n):
            if f[i] < pf[i]:
                p[i], pf[i] = x[i], f[i]
        best = int(np.argmin(pf))
        if pf[best] < gf:
            g, gf = p[best].copy(), pf[best]
        a, b = rng.random(x.shape), rng.random(x.shape)
        v_new = lam * v + r1 * a * (p - x) + r2 * b * (g - x)
        for i in range(n):
            for j in range(lo.size):
                if abs(v_new[i, j]) > vmax[j]:
                    v_new[i, j] = math.copysign(vmax[j], v_new[i, j])
                    clamped += 1
                nxt = x[i, j] + v_new[i, j]
                if nxt < lo[j] or nxt > hi[j]:
                    nxt = lo[j] if nxt < lo[j] else hi[j]
                    v_new[i, j] = 0.0
                    stopped += 1
                x[i, j] = nxt
        v = v_new
        xs.append(x.copy())
    return xs, clamped, stopped


@pytest.mark.parametrize("lam, r1, r2", [(0.6, 1.8, 1.8), (0.7, 1.2, 2.1)], ids=["paper", "r1-not-r2"])
def test_eq_43_44_with_the_velocity_clamp_and_the_bound_rule_step_by_step(lam, r1, r2):
    lo, hi = [-1.0, 0.0, 10.0], [1.0, 5.0, 12.0]
    fitness = lambda x: np.sum((x - [0.9, 4.9, 10.1]) ** 2, axis=1)   # noqa: E731 — optimum near the bounds
    xs, clamped, stopped = hand_swarm(lo, hi, 6, fitness, 4, seed=11, lam=lam, r1=r1, r2=r2)
    assert clamped > 0 and stopped > 0      # both rules act in this case, or it proves nothing
    pso = PSO(lo, hi, PSOConfig(particles=6, iterations=4, seed=11, inertia=lam, cognitive=r1, social=r2))
    s = pso.start()
    assert np.array_equal(s.x, xs[0])
    for k in range(4):
        pso.tell(s, fitness(s.x))
        assert s.x == pytest.approx(xs[k + 1], abs=1e-15, rel=1e-15)
        assert np.all(np.abs(s.v) <= 0.2 * (np.array(hi) - np.array(lo)) + 1e-15)
        on_bound = (s.x == lo) | (s.x == hi)
        assert np.all(s.v[on_bound] == 0.0)


def test_one_step_from_a_chosen_swarm_by_hand():
    # GIVEN one particle at x = (5, 9.5) moving at v = (1, 2), its best and the global best at (2, 9.9)
    pso = PSO([0.0, 0.0], [10.0, 10.0], PSOConfig(particles=1, iterations=1, seed=3))
    s = pso.start()
    s.x, s.v = np.array([[5.0, 9.5]]), np.array([[1.0, 2.0]])
    s.p, s.p_fit, s.g, s.g_fit = np.array([[2.0, 9.9]]), np.array([0.5]), np.array([2.0, 9.9]), 0.5
    rng = np.random.Generator(np.random.PCG64(3))
    rng.random((1, 2)), rng.random((1, 2))        # start()'s draws: x, then v
    r1, r2 = rng.random(2), rng.random(2)
    # WHEN it is told a worse fitness (p and g stay)
    pso.tell(s, [3.0])
    # THEN v0 = 0.6·1 + 1.8 r1 (−3) + 1.8 r2 (−3) within ±2, x0 = 5 + v0; and along y,
    # v1 = 1.2 + 0.72 (r1 + r2) ≥ 1.2 takes x1 past 10: it stops on the bound with v1 = 0
    v0 = min(max(0.6 - 5.4 * r1[0] - 5.4 * r2[0], -2.0), 2.0)
    assert s.v[0, 0] == pytest.approx(v0, rel=1e-15) and s.x[0, 0] == pytest.approx(5.0 + v0, rel=1e-15)
    assert s.x[0, 1] == 10.0 and s.v[0, 1] == 0.0
    assert s.p_fit[0] == 0.5 and s.g_fit == 0.5 and s.history == [0.5]
