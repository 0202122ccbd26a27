"""The PSO core against known optima and against pyswarms' GlobalBestPSO."""
from __future__ import annotations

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
