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
  equality constraints) and the step is flagged ``relaxed``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retarget.errors import OptionError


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


class PseudoInverseSolver:
    """The paper's pseudo-inverse two-task solution (eq. 13)."""

    name = "pinv"

    def __init__(self, damping: float = 1e-6):
        self.damping = damping

    def solve(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              weights: np.ndarray | None = None, com_rows: int = 3) -> SolverResult:
        a_pinv = damped_pinv(a, self.damping)
        v = a_pinv @ b
        null = np.eye(a.shape[1]) - a_pinv @ a
        v = v + null @ v_sec
        return SolverResult(v, False, float(np.linalg.norm(a @ v - b)))


class QPSolver:
    """Primary tasks as equality constraints, imitation as the objective, limits as bounds (proxsuite)."""

    name = "qp"

    def __init__(self, regularisation: float = 1e-6, relax_weight: float = 1e4):
        self.regularisation = regularisation
        self.relax_weight = relax_weight
        self._warm: np.ndarray | None = None

    def solve(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              weights: np.ndarray | None = None, com_rows: int = 3) -> SolverResult:
        from proxsuite import proxqp

        n = a.shape[1]
        w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
        h = np.diag(w + self.regularisation)
        g = -(w * v_sec)
        big = 1e6
        lo = np.where(np.isfinite(lower), lower, -big)
        hi = np.where(np.isfinite(upper), upper, big)
        eye = np.eye(n)
        res = proxqp.dense.solve(h, g, a, b, eye, lo, hi, x=self._warm, eps_abs=1e-9, max_iter=2000,
                                 initial_guess=proxqp.InitialGuess.WARM_START if self._warm is not None
                                 else proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS)
        v = np.asarray(res.x)
        ok = res.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
        residual = float(np.linalg.norm(a @ v - b)) if ok else np.inf
        if ok and residual < 1e-6 and np.all(v >= lo - 1e-7) and np.all(v <= hi + 1e-7):
            self._warm = v
            return SolverResult(np.clip(v, lo, hi), False, residual)
        # relax: CoM rows into the objective, soles stay hard
        a_com, b_com = a[:com_rows], b[:com_rows]
        a_eq, b_eq = a[com_rows:], b[com_rows:]
        h2 = h + self.relax_weight * a_com.T @ a_com
        g2 = g - self.relax_weight * a_com.T @ b_com
        res = proxqp.dense.solve(h2, g2, a_eq, b_eq, eye, lo, hi, eps_abs=1e-9, max_iter=4000)
        v = np.clip(np.asarray(res.x), lo, hi)
        self._warm = None
        return SolverResult(v, True, float(np.linalg.norm(a @ v - b)))


def make_solver(name: str):
    """``"qp"`` or ``"pinv"``."""
    if name == "qp":
        return QPSolver()
    if name == "pinv":
        return PseudoInverseSolver()
    raise OptionError(f"unknown solver {name!r} (use 'qp' or 'pinv')")
