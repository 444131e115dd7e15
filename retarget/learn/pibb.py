"""PI^BB with covariance matrix adaptation: black-box policy improvement by reward-weighted averaging.

One update, from the mean theta (P,) and exploration covariance Sigma (P, P) (method.md section 5,
paper section 3; Stulp & Sigaud 2013):

    theta_k ~ N(theta, Sigma), k = 1..K                        (K = 30; clipped to bounds if given)
    J_k     = cost(theta_k)
    S_k     = exp(-h (J_k - min J) / (max J - min J))           (h = 10; all S_k = 1 if max J = min J)
    P_k     = S_k / sum_l S_l
    theta'  = sum_k P_k theta_k
    Sigma_new = sum_k P_k (theta_k - theta)(theta_k - theta)^T   (around the OLD mean theta)
    Sigma'  = (1 - lambda) Sigma + lambda Sigma_new             (lambda = 0.3; diagonal only if asked)

:func:`update` is that step as a pure function; :func:`optimise` runs it for a number of updates,
evaluating the mean after each update (the learning curve). Everything random comes from one
``numpy.random.Generator``, so a seed reproduces a run exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from retarget.errors import OptionError

BatchCost = Callable[[np.ndarray], np.ndarray]
"""costs (K,) of parameter vectors (K, P)."""


@dataclass(frozen=True)
class PibbOptions:
    """Settings of :func:`optimise`.

    Attributes:
        n_updates: number of updates (150 in the paper).
        n_samples: K, rollouts per update (30).
        eliteness: h in S_k = exp(-h normalised cost) (10).
        covariance_rate: lambda, the covariance learning rate (0.3); 0 keeps Sigma fixed.
        diagonal: adapt only the variances (Sigma stays diagonal).
        lower, upper: (P,) parameter bounds (samples are clipped into them), or None.
    """

    n_updates: int = 150
    n_samples: int = 30
    eliteness: float = 10.0
    covariance_rate: float = 0.3
    diagonal: bool = False
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None

    def __post_init__(self):
        if self.n_updates < 0 or self.n_samples < 2:
            raise OptionError("PI^BB needs n_updates >= 0 and n_samples >= 2 "
                              f"(got {self.n_updates}, {self.n_samples})")
        if not self.eliteness > 0:
            raise OptionError(f"PI^BB eliteness h must be > 0, got {self.eliteness}")
        if not 0.0 <= self.covariance_rate <= 1.0:
            raise OptionError(f"PI^BB covariance rate must be in [0, 1], got {self.covariance_rate}")


@dataclass
class Update:
    """One update's result: new mean (P,), new covariance (P, P), the probabilities P_k (K,)."""

    mean: np.ndarray
    covariance: np.ndarray
    probabilities: np.ndarray


@dataclass
class History:
    """A whole run.

    Attributes:
        means: (U + 1, P) the mean before the first update and after every update.
        mean_costs: (U + 1,) cost of each mean.
        mean_info: per mean, the extra figures its evaluation returned (dicts), or empty.
        sample_costs: (U, K) costs of the rollouts of each update.
        exploration: (U + 1,) sqrt of the mean variance, sqrt(trace(Sigma) / P).
        stds: (U + 1, P) the exploration standard deviation of every parameter, sqrt(diag(Sigma)).
        covariance: (P, P) the final covariance (set when the run ends).
    """

    means: np.ndarray
    mean_costs: np.ndarray
    mean_info: list[dict[str, Any]] = field(default_factory=list)
    sample_costs: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    exploration: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stds: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    covariance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def final(self) -> np.ndarray:
        return self.means[-1]

    def updates_to(self, threshold: float) -> int | None:
        """First update index whose mean cost is <= threshold and stays so, or None."""
        return first_lasting(self.mean_costs <= threshold)


def first_lasting(ok: np.ndarray) -> int | None:
    """The first index u of a bool sequence (U,) from which every entry is True, or None."""
    for u in range(len(ok)):
        if ok[u:].all():
            return u
    return None


def probabilities(costs: np.ndarray, eliteness: float = 10.0) -> np.ndarray:
    """P_k (K,) from costs J_k (K,): normalised exponentiated negative costs."""
    costs = np.asarray(costs, dtype=float)
    if not np.all(np.isfinite(costs)):
        raise OptionError("PI^BB costs must be finite")
    span = costs.max() - costs.min()
    scores = np.exp(-eliteness * (costs - costs.min()) / span) if span > 0 else np.ones_like(costs)
    return scores / scores.sum()


def update(mean: np.ndarray, covariance: np.ndarray, samples: np.ndarray, costs: np.ndarray,
           eliteness: float = 10.0, covariance_rate: float = 0.3, diagonal: bool = False) -> Update:
    """One PI^BB-CMA update (pure; see the module docstring).

    Args:
        mean: (P,) the mean the samples were drawn around.
        covariance: (P, P) their covariance.
        samples: (K, P) the parameter vectors rolled out.
        costs: (K,) their costs.
    """
    p = probabilities(costs, eliteness)
    new_mean = p @ samples
    dev = samples - mean
    if diagonal:
        fitted = np.diag(p @ dev**2)
        base = np.diag(np.diag(covariance))
    else:
        fitted = (dev * p[:, None]).T @ dev
        base = covariance
    new_cov = (1.0 - covariance_rate) * base + covariance_rate * fitted
    return Update(mean=new_mean, covariance=0.5 * (new_cov + new_cov.T), probabilities=p)


def covariance_root(covariance: np.ndarray) -> np.ndarray:
    """A square root L (P, P) with L L^T = covariance (P, P): the Cholesky factor, or, where the
    covariance is only semi-definite, the symmetric root from its eigen-decomposition."""
    try:
        return np.linalg.cholesky(covariance)
    except np.linalg.LinAlgError:
        values, vectors = np.linalg.eigh(covariance)
        return vectors * np.sqrt(np.maximum(values, 0.0))


def sample(mean: np.ndarray, covariance: np.ndarray, n: int, rng: np.random.Generator,
           lower: np.ndarray | None = None, upper: np.ndarray | None = None) -> np.ndarray:
    """n draws (n, P) from N(mean, covariance), clipped into [lower, upper] where given."""
    p = len(mean)
    diag = np.diag(covariance)
    noise = rng.standard_normal((n, p))
    if np.count_nonzero(covariance - np.diag(diag)) == 0:
        draws = mean + noise * np.sqrt(np.maximum(diag, 0.0))
    else:
        draws = mean + noise @ covariance_root(covariance).T
    if lower is not None or upper is not None:
        draws = np.clip(draws, -np.inf if lower is None else lower, np.inf if upper is None else upper)
    return draws


class _ScaledSpace:
    """Coordinates x = (theta - theta0) / s on the parameters that explore (s > 0, the initial standard
    deviations; the others stay at theta0). PI^BB is affine-equivariant, so the iterates in x are those
    of the update in theta; the scaling only keeps the sampling (Cholesky) well conditioned when the
    parameters' scales differ by many orders of magnitude.

    Args:
        theta0: (P,) the initial parameters; cov0: (P, P) their initial covariance.
    """

    def __init__(self, theta0: np.ndarray, cov0: np.ndarray):
        self.theta0 = theta0
        self.std = np.sqrt(np.maximum(np.diag(cov0), 0.0))          # (P,)
        self.active = self.std > 0
        self.s = self.std[self.active]                               # (A,)

    def covariance(self, cov: np.ndarray) -> np.ndarray:
        """(A, A) a covariance (P, P) of theta in x."""
        return cov[np.ix_(self.active, self.active)] / np.outer(self.s, self.s)

    def bound(self, bound: np.ndarray | None) -> np.ndarray | None:
        """(A,) a bound (P,) on theta in x, or None."""
        if bound is None:
            return None
        return (np.asarray(bound, dtype=float)[self.active] - self.theta0[self.active]) / self.s

    def to_theta(self, xs: np.ndarray) -> np.ndarray:
        """Parameter vectors (..., P) of points (..., A)."""
        out = np.broadcast_to(self.theta0, xs.shape[:-1] + (len(self.theta0),)).copy()
        out[..., self.active] += xs * self.s
        return out

    def full_covariance(self, c: np.ndarray) -> np.ndarray:
        """(P, P) the covariance of theta of a covariance (A, A) in x."""
        out = np.zeros((len(self.theta0), len(self.theta0)))
        out[np.ix_(self.active, self.active)] = c * np.outer(self.s, self.s)
        return out

    def full_std(self, c: np.ndarray) -> np.ndarray:
        """(P,) the standard deviations of theta of a covariance (A, A) in x."""
        out = np.zeros(len(self.theta0))
        out[self.active] = np.sqrt(np.maximum(np.diag(c), 0.0)) * self.s
        return out


def _history(means: list[np.ndarray], mean_costs: list[float], infos: list[dict[str, Any]],
             sample_costs: list[np.ndarray], stds: list[np.ndarray]) -> History:
    """The :class:`History` of the run so far (covariance unset)."""
    spread = np.array(stds)
    return History(means=np.array(means), mean_costs=np.array(mean_costs), mean_info=infos,
                   sample_costs=np.array(sample_costs) if sample_costs else np.zeros((0, 0)),
                   exploration=np.sqrt(np.mean(spread**2, axis=1)), stds=spread)


def _start(mean: np.ndarray, covariance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """theta0 (P,) and the covariance as (P, P) (given as (P, P) or as (P,) variances), checked."""
    theta0 = np.asarray(mean, dtype=float).copy()
    cov0 = np.asarray(covariance, dtype=float)
    cov0 = np.diag(cov0) if cov0.ndim == 1 else cov0.copy()
    p_all = len(theta0)
    if cov0.shape != (p_all, p_all):
        raise OptionError(f"covariance must be ({p_all}, {p_all}), got {cov0.shape}")
    return theta0, cov0


def optimise(cost: BatchCost, mean: np.ndarray, covariance: np.ndarray, options: PibbOptions | None = None,
             rng: np.random.Generator | int | None = 0,
             evaluate_mean: Callable[[np.ndarray], tuple[float, dict[str, Any]]] | None = None,
             callback: Callable[[int, History], None] | None = None) -> History:
    """Minimise ``cost`` with PI^BB-CMA from ``mean`` and ``covariance``.

    Args:
        cost: batched cost, (K, P) -> (K,). Wrap a scalar cost with :func:`batched`.
        mean: (P,) initial parameters; covariance: (P, P) (or (P,) variances) initial exploration.
        options: :class:`PibbOptions`.
        rng: a Generator, or a seed for ``numpy.random.default_rng``.
        evaluate_mean: (P,) -> (cost, info dict) for the learning curve; default ``cost`` on the mean.
        callback: called after each update with (update number from 1, history so far).

    Returns:
        :class:`History`.
    """
    opts = options or PibbOptions()
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    theta0, cov0 = _start(mean, covariance)
    space = _ScaledSpace(theta0, cov0)
    x, cov = np.zeros(int(space.active.sum())), space.covariance(cov0)
    lower, upper = space.bound(opts.lower), space.bound(opts.upper)

    def judge(th: np.ndarray) -> tuple[float, dict[str, Any]]:
        if evaluate_mean is not None:
            c, info = evaluate_mean(th)
            return float(c), info
        return float(np.asarray(cost(th[None]))[0]), {}

    c0, i0 = judge(theta0)
    means, mean_costs, infos, sample_costs, stds = [theta0.copy()], [c0], [i0], [], [space.std.copy()]
    history = _history(means, mean_costs, infos, sample_costs, stds)
    for u in range(1, opts.n_updates + 1):
        draws = sample(x, cov, opts.n_samples, gen, lower, upper)
        costs = np.asarray(cost(space.to_theta(draws)), dtype=float)
        if costs.shape != (opts.n_samples,):
            raise OptionError(f"the batched cost returned shape {costs.shape}, expected ({opts.n_samples},)")
        step = update(x, cov, draws, costs, opts.eliteness, opts.covariance_rate, opts.diagonal)
        x, cov = step.mean, step.covariance
        theta = space.to_theta(x)
        c, info = judge(theta)
        means.append(theta)
        mean_costs.append(c)
        infos.append(info)
        sample_costs.append(costs)
        stds.append(space.full_std(cov))
        history = _history(means, mean_costs, infos, sample_costs, stds)
        if callback is not None:
            callback(u, history)
    history.covariance = space.full_covariance(cov)
    return history


def batched(cost: Callable[[np.ndarray], float]) -> BatchCost:
    """A batched cost from a scalar one: (K, P) -> (K,)."""
    def run(thetas: np.ndarray) -> np.ndarray:
        return np.array([float(cost(t)) for t in np.atleast_2d(thetas)])
    return run
