"""Two-task velocity IK solvers behind one interface.

Problem at one configuration (``v`` (nv,) the model velocity):

* primary: ``A v = b`` -- the stacked primary tasks (CoM velocity, both soles stationary), rows (m,);
* secondary: ``v`` close to ``v_sec`` (nv,) -- the imitation velocity (posture tracking with
  feedforward), optionally weighted per coordinate by ``w`` (nv,);
* bounds: ``lower <= v <= upper`` (nv,) -- joint velocity limits and the position limits reached in
  one step (``(q_min - q) / dt`` ...); +-inf for the free-flyer coordinates
  (:class:`ik.limits.Bounds`);
* inequalities: ``G v <= h`` -- the ZMP and friction limits (:class:`ik.limits.Constraint`, in
  order of importance: when the problem is infeasible the last one is dropped first).

Solvers:

* :class:`PseudoInverseSolver` (``"pinv"``): the paper's eq. 13,
  ``v = A# b + (I - A# A) v_sec`` with a damped pseudo-inverse ``A# = A^T (A A^T + lambda^2 I)^-1``
  (damping ``lambda`` grows near singularities). Bounds are not respected by construction; the
  result is only clipped where it can be without breaking the primary task (it is not).
* :class:`QPSolver` (``"qp"``, proxsuite): ``min 1/2 ||W (v - v_sec)||^2 + 1/2 eps ||v||^2`` subject
  to ``A v = b`` and the bounds, so limits hold by construction. If the primary task cannot be met
  inside the bounds, the CoM rows move into the objective with a large weight (the soles stay
  equality constraints), then the inequalities are dropped from the last (friction, then the ZMP),
  then the soles become soft too; any such step is flagged ``relaxed`` and counted in the summary.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from proxsuite import proxqp

from ik.limits import Bounds, Constraint, stack
from stabiliser.errors import OptionError

#: a bound beyond this (rad/s, m/s) counts as none: proxsuite takes finite box bounds
_FREE = 1e6


@dataclass
class SolverResult:
    """The velocity v (nv,) of a step, and whether the primary task (or an inequality) was relaxed."""

    velocity: np.ndarray
    relaxed: bool = False


def damped_pinv(a: np.ndarray, damping: float = 1e-6, manipulability_threshold: float = 1e-3) -> np.ndarray:
    """Damped least-squares pseudo-inverse (n, m) of A (m, n).

    The damping grows as the smallest singular value falls below ``manipulability_threshold``
    (Nakamura-Hanafusa style), so the solution stays bounded near singularities.
    """
    u, s, vt = np.linalg.svd(a, full_matrices=False)
    smin = s[-1] if len(s) else 0.0
    lam2 = damping**2
    if smin < manipulability_threshold:
        lam2 += (1.0 - (smin / manipulability_threshold) ** 2) * (0.01**2)
    return (vt.T * (s / (s**2 + lam2))) @ u.T


def damped_solve(a: np.ndarray, rhs: np.ndarray, weights_inv: np.ndarray | None = None, damping: float = 1e-6,
                 manipulability_threshold: float = 1e-3) -> np.ndarray:
    """``W^-1 A^T (A W^-1 A^T + lambda^2 I)^-1 rhs``: the (weighted) damped pseudo-inverse applied to rhs.

    One Cholesky factorisation of the small (m, m) system; no SVD and no explicit pseudo-inverse.
    The damping grows as the smallest singular value of A W^-1/2 falls below the threshold, as in
    :func:`damped_pinv`.

    Args:
        a: (m, n). rhs: (m,). weights_inv: (n,) inverse weights (default ones).
    """
    aw = a if weights_inv is None else a * weights_inv
    gram = aw @ a.T
    lam2 = damping**2
    smin2 = float(np.linalg.eigvalsh(gram)[0])
    if smin2 < manipulability_threshold**2:
        lam2 += (1.0 - max(smin2, 0.0) / manipulability_threshold**2) * (0.01**2)
    gram[np.diag_indices_from(gram)] += lam2
    factor = np.linalg.cholesky(gram)
    y = np.linalg.solve(factor.T, np.linalg.solve(factor, rhs))
    return aw.T @ y


class PseudoInverseSolver:
    """The paper's pseudo-inverse two-task solution (eq. 13).

    ``v = A# b + (I - A# A) v_sec`` is evaluated as ``v_sec + A# (b - A v_sec)``: the same vector,
    without forming the null-space projector. Bounds, weights and inequalities are not used.
    """

    name = "pinv"

    def __init__(self, damping: float = 1e-6):
        self.damping = damping

    def solve(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, bounds: Bounds,
              weights: np.ndarray | None = None, com_rows: int = 3,
              inequalities: Sequence[Constraint] = ()) -> SolverResult:
        """The step for primary rows ``a`` (m, nv), ``b`` (m,) and imitation ``v_sec`` (nv,)."""
        return SolverResult(v_sec + damped_solve(a, b - a @ v_sec, damping=self.damping), False)


class QPSolver:
    """Primary tasks as equality constraints, imitation as the objective, limits as bounds (proxsuite).

    The last solution warm-starts the next QP (one solver per tracker).
    """

    name = "qp"

    def __init__(self, regularisation: float = 1e-6, relax_weight: float = 1e4, preconditioner: bool = True):
        self.regularisation = regularisation
        self.relax_weight = relax_weight
        self.preconditioner = preconditioner     # proxsuite's Ruiz equilibration
        self._warm: np.ndarray | None = None

    def solve(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, bounds: Bounds,
              weights: np.ndarray | None = None, com_rows: int = 3,
              inequalities: Sequence[Constraint] = ()) -> SolverResult:
        """The step for primary rows ``a`` (m, nv), ``b`` (m,) (the first ``com_rows`` the CoM, the
        first to go soft), imitation ``v_sec`` (nv,) with ``weights`` (nv,) (default ones), the bounds
        and the inequalities (hard; when the problem is infeasible the last goes first)."""
        n = a.shape[1]
        w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
        hess = np.diag(w + self.regularisation)
        grad = -(w * v_sec)
        lo, hi = self._finite(bounds)
        # fast path: the equality-constrained optimum (one small factorisation) is the QP's
        # solution whenever it already satisfies the bounds and the inequalities
        every = stack(inequalities)
        v = self._equality_optimum(w + self.regularisation, v_sec * w / (w + self.regularisation), a, b)
        if (v is not None and np.all(v >= lo) and np.all(v <= hi)
                and (every is None or np.all(every.G @ v <= every.h))):
            self._warm = v
            return SolverResult(v, False)
        # (rows of A made soft, inequalities kept): all hard; CoM soft; CoM soft without the last
        # inequality, ... without any; everything soft (the soles too) as the last resort.
        m = a.shape[0]
        attempts = [(0, every), (com_rows, every)]
        attempts += [(com_rows, stack(inequalities[:k])) for k in range(len(inequalities) - 1, -1, -1)]
        attempts.append((m, None))
        for soft, kept in attempts:
            v = self._qp(hess, grad, a, b, lo, hi, kept, soft)
            if v is None:
                continue
            if soft < m and float(np.linalg.norm(a[soft:] @ v - b[soft:])) > 1e-6:
                continue
            self._warm = v
            dropped = every is not None and (kept is None or kept.rows < every.rows)
            return SolverResult(np.clip(v, lo, hi), soft > 0 or dropped)
        self._warm = None
        return SolverResult(np.clip(v_sec, lo, hi), True)

    def equality_step(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, bounds: Bounds,
                      weights: np.ndarray | None = None) -> SolverResult | None:
        """The equality-constrained optimum (no inequalities) if it lies inside the bounds, else None.
        Nothing is remembered (see :meth:`accept`)."""
        n = a.shape[1]
        w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
        lo, hi = self._finite(bounds)
        v = self._equality_optimum(w + self.regularisation, v_sec * w / (w + self.regularisation), a, b)
        if v is None or np.any(v < lo) or np.any(v > hi):
            return None
        return SolverResult(v, False)

    def accept(self, v: np.ndarray) -> None:
        """Take ``v`` as this frame's solution (the next QP's warm start)."""
        self._warm = v

    @staticmethod
    def _finite(bounds: Bounds) -> tuple[np.ndarray, np.ndarray]:
        """The bounds with +-inf replaced by +-1e6."""
        return (np.where(np.isfinite(bounds.lower), bounds.lower, -_FREE),
                np.where(np.isfinite(bounds.upper), bounds.upper, _FREE))

    @staticmethod
    def _equality_optimum(diag: np.ndarray, target: np.ndarray, a: np.ndarray,
                          b: np.ndarray) -> np.ndarray | None:
        """argmin 1/2 sum diag (v - target)^2 subject to A v = b (KKT with a diagonal Hessian)."""
        inv = 1.0 / diag
        gram = (a * inv) @ a.T
        try:
            factor = np.linalg.cholesky(gram)
        except np.linalg.LinAlgError:
            return None
        lam = np.linalg.solve(factor.T, np.linalg.solve(factor, b - a @ target))
        return target + inv * (a.T @ lam)

    def _qp(self, hess: np.ndarray, grad: np.ndarray, a: np.ndarray, b: np.ndarray, lo: np.ndarray,
            hi: np.ndarray, inequality: Constraint | None, soft: int) -> np.ndarray | None:
        """proxsuite's solution with the first ``soft`` rows of A in the objective (weight
        ``relax_weight``), the rest as equalities; None unless solved inside the bounds and rows."""
        n = a.shape[1]
        if soft:
            a_soft, b_soft = a[:soft], b[:soft]
            hess = hess + self.relax_weight * a_soft.T @ a_soft
            grad = grad - self.relax_weight * a_soft.T @ b_soft
            a, b = a[soft:], b[soft:]
            if a.shape[0] == 0:
                a, b = None, None
        c = np.eye(n)
        c_lo, c_hi = lo, hi
        if inequality is not None:
            c = np.vstack([c, inequality.G])
            c_lo = np.concatenate([lo, np.full(inequality.rows, -1e12)])
            c_hi = np.concatenate([hi, inequality.h])
        # the last solution warm-starts the QP when it has this QP's variables (the balance step
        # adds the soles' internal wrench to v on some frames)
        warm = self._warm if self._warm is not None and len(self._warm) == n else None
        guess = (proxqp.InitialGuess.WARM_START if warm is not None
                 else proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS)
        res = proxqp.dense.solve(hess, grad, a, b, c, c_lo, c_hi, x=warm, eps_abs=1e-9, max_iter=4000,
                                 initial_guess=guess, compute_preconditioner=self.preconditioner)
        if res.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
            return None
        v = np.asarray(res.x)
        tol = 1e-6
        if np.any(v < lo - tol) or np.any(v > hi + tol):
            return None
        if (inequality is not None
                and np.any(inequality.G @ v > inequality.h + 1e-6 * (1 + np.abs(inequality.h)))):
            return None
        return v


def make_solver(name: str) -> QPSolver | PseudoInverseSolver:
    """``"qp"`` or ``"pinv"``, with the default settings."""
    if name == "qp":
        return QPSolver()
    if name == "pinv":
        return PseudoInverseSolver()
    raise OptionError(f"unknown solver {name!r} (use 'qp' or 'pinv')")
