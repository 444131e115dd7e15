"""PI^BB with covariance adaptation: the update equations on a hand-computed step, convergence, seeds."""

from __future__ import annotations

import numpy as np
import pytest

from retarget.errors import OptionError
from retarget.learn.pibb import PibbOptions, batched, optimise, probabilities, sample, update


def test_one_update_by_hand():
    mean = np.array([0.0, 0.0])
    cov = np.array([[1.0, 0.0], [0.0, 4.0]])
    samples = np.array([[1.0, 0.0], [0.0, 2.0], [-1.0, -2.0]])
    costs = np.array([1.0, 2.0, 3.0])
    # S_k = exp(-10 (J_k - 1) / 2) = 1, e^-5, e^-10
    s = np.array([1.0, np.exp(-5.0), np.exp(-10.0)])
    p = s / s.sum()
    step = update(mean, cov, samples, costs, eliteness=10.0, covariance_rate=0.3)
    np.testing.assert_allclose(step.probabilities, p)
    new_mean = np.array([p[0] - p[2], 2 * p[1] - 2 * p[2]])
    np.testing.assert_allclose(step.mean, new_mean)
    # Sigma_new = sum_k P_k (theta_k - theta)(theta_k - theta)^T around the OLD mean (0, 0)
    fitted = np.array([[p[0] + p[2], 2 * p[2]], [2 * p[2], 4 * p[1] + 4 * p[2]]])
    np.testing.assert_allclose(step.covariance, 0.7 * cov + 0.3 * fitted)


def test_diagonal_update_and_equal_costs():
    mean = np.zeros(2)
    cov = np.eye(2)
    samples = np.array([[1.0, 1.0], [-1.0, 1.0]])
    step = update(mean, cov, samples, np.array([5.0, 5.0]), diagonal=True)
    np.testing.assert_allclose(step.probabilities, [0.5, 0.5])
    np.testing.assert_allclose(step.mean, [0.0, 1.0])
    np.testing.assert_allclose(step.covariance, np.eye(2))     # 0.7 I + 0.3 diag(1, 1), no off-diagonal
    full = update(mean, cov, samples, np.array([5.0, 5.0]))
    assert full.covariance[0, 1] == pytest.approx(0.0)
    skew = update(mean, cov, np.array([[1.0, 1.0], [2.0, 2.0]]), np.array([1.0, 1.0]))
    assert skew.covariance[0, 1] > 0
    assert probabilities(np.array([0.0, 1.0]))[0] == pytest.approx(1 / (1 + np.exp(-10)))


def test_converges_on_a_known_quadratic():
    target = np.array([1.0, -2.0, 0.5, 3.0, -1.0])
    scales = np.array([1.0, 2.0, 0.5, 1.0, 3.0])

    def cost(thetas):
        return np.sum(((thetas - target) * scales) ** 2, axis=1)

    start = np.zeros(5)
    history = optimise(cost, start, np.full(5, 1.0), PibbOptions(n_updates=120), rng=3)
    assert history.mean_costs[0] > 20
    assert history.mean_costs[-1] < 1e-4
    np.testing.assert_allclose(history.final, target, atol=5e-3)
    assert history.means.shape == (121, 5) and history.sample_costs.shape == (120, 30)
    assert history.exploration[-1] < history.exploration[0] / 10
    assert history.updates_to(1e-2) is not None and history.updates_to(1e-2) < 120
    diag = optimise(cost, start, np.full(5, 1.0), PibbOptions(n_updates=120, diagonal=True), rng=3)
    assert diag.mean_costs[-1] < 1e-3
    assert np.count_nonzero(diag.covariance - np.diag(np.diag(diag.covariance))) == 0


def test_seeded_runs_are_reproducible():
    def cost(thetas):
        return np.sum(thetas**2, axis=1)

    a = optimise(cost, np.ones(4), np.full(4, 0.5), PibbOptions(n_updates=10), rng=7)
    b = optimise(cost, np.ones(4), np.full(4, 0.5), PibbOptions(n_updates=10), rng=np.random.default_rng(7))
    c = optimise(cost, np.ones(4), np.full(4, 0.5), PibbOptions(n_updates=10), rng=8)
    np.testing.assert_array_equal(a.means, b.means)
    assert not np.array_equal(a.means, c.means)


def test_bounds_zero_variance_and_scalar_costs():
    rng = np.random.default_rng(0)
    draws = sample(np.zeros(3), np.eye(3), 500, rng, lower=np.array([-0.1, -np.inf, 0.0]),
                   upper=np.array([0.1, np.inf, 0.0]))
    assert draws[:, 0].min() >= -0.1 and draws[:, 0].max() <= 0.1 and np.all(draws[:, 2] == 0)
    seen = []

    def scalar(theta):
        seen.append(theta.copy())
        return float(np.sum((theta - 1.0) ** 2))

    opts = PibbOptions(n_updates=30, n_samples=10, lower=np.array([-5.0, -5.0, 0.0]),
                       upper=np.array([0.8, 5.0, 5.0]))
    history = optimise(batched(scalar), np.zeros(3), np.array([0.25, 0.25, 0.0]), opts, rng=1)
    assert history.final[0] <= 0.8 + 1e-12          # bounded: the optimum 1.0 is outside
    assert history.final[2] == 0.0                  # zero variance: never explored
    assert np.all(np.array(seen)[:, 2] == 0.0)
    assert history.final[1] == pytest.approx(1.0, abs=0.05)


def test_options_are_checked():
    with pytest.raises(OptionError):
        PibbOptions(n_samples=1)
    with pytest.raises(OptionError):
        PibbOptions(covariance_rate=1.5)
    with pytest.raises(OptionError):
        optimise(lambda t: np.zeros(len(t)), np.zeros(2), np.eye(3))
    with pytest.raises(OptionError):
        probabilities(np.array([1.0, np.nan]))


def test_covariance_root_reproduces_the_covariance():
    from retarget.learn.pibb import covariance_root

    rng = np.random.default_rng(3)
    a = rng.standard_normal((6, 6))
    definite = a @ a.T + 0.1 * np.eye(6)
    root = covariance_root(definite)
    np.testing.assert_allclose(root @ root.T, definite, atol=1e-12)
    assert np.allclose(root, np.tril(root))                                 # the Cholesky factor
    b = rng.standard_normal((6, 2))
    semi = b @ b.T                                                          # rank 2: no Cholesky factor
    root = covariance_root(semi)
    np.testing.assert_allclose(root @ root.T, semi, atol=1e-10)
    draws = sample(np.zeros(6), definite, 20000, np.random.default_rng(0))
    np.testing.assert_allclose(np.cov(draws.T), definite, atol=0.15 * np.abs(definite).max())
