"""Two-task velocity IK solvers behind one interface.

Problem at one configuration (``v`` (nv,) the model velocity):

* primary: ``A v = b`` -- the stacked primary tasks (CoM velocity, both soles stationary), rows (m,);
* secondary: ``v`` close to ``v_sec`` (nv,) -- the imitation velocity (posture tracking with
  feedforward), optionally weighted per coordinate by ``w`` (nv,);
* bounds: ``lower <= v <= upper`` (nv,) -- joint velocity limits and the position limits reached in
  one step (``(q_min - q) / dt`` ...); +-inf for the free-flyer coordinates.

Solvers:

* :class:`PseudoInverseSolver` (``"pinv"``): the paper's eq. 13,
  ``v = A# b + (I - A# A) v_sec`` with a damped pseudo-inverse ``A# = A^T (A A^T + lambda^2 I)^-1``
  (damping ``lambda`` grows near singularities). Bounds are not respected by construction; the
  result is only clipped where it can be without breaking the primary task (it is not).
* :class:`QPSolver` (``"qp"``, proxsuite): ``min 1/2 ||W (v - v_sec)||^2 + 1/2 eps ||v||^2`` subject
  to ``A v = b`` and the bounds, so limits hold by construction. If the primary task cannot be met
  inside the bounds, the CoM rows move into the objective with a large weight (the soles stay
  equality constraints), then the friction constraint is dropped, then the ZMP constraint, then the
  soles become soft too; any
  such step is flagged ``relaxed`` and counted in the summary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabiliser.errors import OptionError


@dataclass
class SolverResult:
    """Velocity (nv,) and diagnostics: whether the primary task was relaxed, the primary residual."""

    velocity: np.ndarray
    relaxed: bool = False
    residual: float = 0.0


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
    without forming the null-space projector.
    """

    name = "pinv"

    def __init__(self, damping: float = 1e-6):
        self.damping = damping

    def solve(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              weights: np.ndarray | None = None, com_rows: int = 3, g: np.ndarray | None = None,
              h: np.ndarray | None = None) -> SolverResult:
        v = v_sec + damped_solve(a, b - a @ v_sec, damping=self.damping)
        return SolverResult(v, False, float(np.linalg.norm(a @ v - b)))


class QPSolver:
    """Primary tasks as equality constraints, imitation as the objective, limits as bounds (proxsuite)."""

    name = "qp"

    def __init__(self, regularisation: float = 1e-6, relax_weight: float = 1e4):
        self.regularisation = regularisation
        self.relax_weight = relax_weight
        self._warm: np.ndarray | None = None

    def solve(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              weights: np.ndarray | None = None, com_rows: int = 3, g: np.ndarray | None = None,
              h: np.ndarray | None = None, g2: np.ndarray | None = None, h2: np.ndarray | None = None) -> SolverResult:
        """Solve; ``g v <= h`` (the ZMP constraint) and ``g2 v <= h2`` (friction) are extra hard
        inequalities; when the problem is infeasible, friction goes before the ZMP constraint."""
        n = a.shape[1]
        w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
        hess = np.diag(w + self.regularisation)
        grad = -(w * v_sec)
        big = 1e6
        lo = np.where(np.isfinite(lower), lower, -big)
        hi = np.where(np.isfinite(upper), upper, big)
        # fast path: the equality-constrained optimum (one small factorisation) is the QP's
        # solution whenever it already satisfies the bounds and the inequalities
        g_all, h_all = g, h
        if g2 is not None:
            g_all = g2 if g is None else np.vstack([g, g2])
            h_all = h2 if h is None else np.concatenate([h, h2])
        v = self._equality_optimum(w + self.regularisation, v_sec * w / (w + self.regularisation), a, b)
        if (v is not None and np.all(v >= lo) and np.all(v <= hi)
                and (g_all is None or np.all(g_all @ v <= h_all))):
            self._warm = v
            return SolverResult(v, False, float(np.linalg.norm(a @ v - b)))
        # (rows of A made soft, inequalities kept): all hard; CoM soft; CoM soft without friction;
        # CoM soft without the ZMP constraint; everything soft (the soles too) as the last resort.
        m = a.shape[0]
        attempts = [(0, g_all, h_all), (com_rows, g_all, h_all)]
        if g2 is not None and g is not None:
            attempts.append((com_rows, g, h))
        if g_all is not None:
            attempts.append((com_rows, None, None))
        attempts.append((m, None, None))
        for soft, gi, hi_ in attempts:
            v = self._qp(hess, grad, a, b, lo, hi, gi, hi_, soft)
            if v is None:
                continue
            residual = float(np.linalg.norm(a @ v - b))
            if soft < m and float(np.linalg.norm(a[soft:] @ v - b[soft:])) > 1e-6:
                continue
            self._warm = v
            dropped = g_all is not None and (gi is None or len(gi) < len(g_all))
            return SolverResult(np.clip(v, lo, hi), soft > 0 or dropped, residual)
        self._warm = None
        return SolverResult(np.clip(v_sec, lo, hi), True, float(np.linalg.norm(a @ v_sec - b)))

    def equality_step(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                      weights: np.ndarray | None = None) -> SolverResult | None:
        """The equality-constrained optimum (no inequalities) if it lies inside the bounds, else None.
        Nothing is remembered (see :meth:`accept`)."""
        n = a.shape[1]
        w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
        big = 1e6
        lo = np.where(np.isfinite(lower), lower, -big)
        hi = np.where(np.isfinite(upper), upper, big)
        v = self._equality_optimum(w + self.regularisation, v_sec * w / (w + self.regularisation), a, b)
        if v is None or np.any(v < lo) or np.any(v > hi):
            return None
        return SolverResult(v, False, float(np.linalg.norm(a @ v - b)))

    def accept(self, v: np.ndarray) -> None:
        """Take ``v`` as this frame's solution (the next QP's warm start)."""
        self._warm = v

    @staticmethod
    def _equality_optimum(diag: np.ndarray, target: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """argmin 1/2 sum diag (v - target)^2 subject to A v = b (KKT with a diagonal Hessian)."""
        inv = 1.0 / diag
        gram = (a * inv) @ a.T
        try:
            factor = np.linalg.cholesky(gram)
        except np.linalg.LinAlgError:
            return None
        lam = np.linalg.solve(factor.T, np.linalg.solve(factor, b - a @ target))
        return target + inv * (a.T @ lam)

    def _qp(self, hess, grad, a, b, lo, hi, g, h, soft: int):
        from proxsuite import proxqp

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
        if g is not None:
            c = np.vstack([c, g])
            c_lo = np.concatenate([lo, np.full(len(h), -1e12)])
            c_hi = np.concatenate([hi, h])
        guess = proxqp.InitialGuess.WARM_START if self._warm is not None else proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        res = proxqp.dense.solve(hess, grad, a, b, c, c_lo, c_hi, x=self._warm, eps_abs=1e-9, max_iter=4000,
                                 initial_guess=guess)
        if res.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
            return None
        v = np.asarray(res.x)
        tol = 1e-6
        if np.any(v < lo - tol) or np.any(v > hi + tol):
            return None
        if g is not None and np.any(g @ v > h + 1e-6 * (1 + np.abs(h))):
            return None
        return v


def make_solver(name: str):
    """``"qp"`` or ``"pinv"``."""
    if name == "qp":
        return QPSolver()
    if name == "pinv":
        return PseudoInverseSolver()
    raise OptionError(f"unknown solver {name!r} (use 'qp' or 'pinv')")
