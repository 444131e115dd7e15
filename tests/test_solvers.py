"""ik.solvers: the pseudo-inverse (paper eq. 13) and the QP behind one interface."""

import numpy as np
import pytest

from ik.limits import Bounds, Constraint
from ik.solvers import PseudoInverseSolver, QPSolver, damped_pinv, make_solver
from stabiliser.errors import OptionError


def problem(seed=0, n=12, m=5):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=n)


def test_pinv_primary_exact_secondary_in_null_space():
    a, b, v_sec = problem()
    res = PseudoInverseSolver().solve(a, b, v_sec, Bounds(-np.inf * np.ones(12), np.inf * np.ones(12)))
    assert np.allclose(a @ res.velocity, b, atol=1e-8)
    # the secondary part is the projection of v_sec on the null space
    null = np.eye(12) - np.linalg.pinv(a) @ a
    assert np.allclose(res.velocity - np.linalg.pinv(a) @ b, null @ v_sec, atol=1e-6)


def test_qp_matches_pinv_without_active_bounds():
    a, b, v_sec = problem(1)
    big = 1e3 * np.ones(12)
    qp = QPSolver().solve(a, b, v_sec, Bounds(-big, big))
    pinv = PseudoInverseSolver().solve(a, b, v_sec, Bounds(-big, big))
    assert not qp.relaxed
    assert np.allclose(qp.velocity, pinv.velocity, atol=1e-6)


def test_qp_respects_bounds_and_primary():
    a, b, v_sec = problem(2)
    v_sec *= 10
    lo, hi = -0.8 * np.ones(12), 0.8 * np.ones(12)
    res = QPSolver().solve(a, b, v_sec, Bounds(lo, hi))
    assert np.all(res.velocity >= lo - 1e-9) and np.all(res.velocity <= hi + 1e-9)
    if not res.relaxed:
        assert np.allclose(a @ res.velocity, b, atol=1e-6)


def test_qp_relaxes_an_infeasible_primary():
    a, b, v_sec = problem(3)
    b *= 100.0
    lo, hi = -0.1 * np.ones(12), 0.1 * np.ones(12)
    res = QPSolver().solve(a, b, v_sec, Bounds(lo, hi), com_rows=3)
    assert res.relaxed
    assert np.all(np.abs(res.velocity) <= 0.1 + 1e-9)


def test_qp_keeps_the_inequalities_and_drops_the_last_first():
    a, b, v_sec = problem(4)
    big = Bounds(-1e3 * np.ones(12), 1e3 * np.ones(12))
    free = QPSolver().solve(a, b, v_sec, big)
    # a row that the free solution breaks: v_0 <= free_0 - 0.1
    row = Constraint(np.eye(12)[:1], np.array([free.velocity[0] - 0.1]))
    held = QPSolver().solve(a, b, v_sec, big, inequalities=[row])
    assert not held.relaxed and held.velocity[0] <= free.velocity[0] - 0.1 + 1e-6
    # an impossible last row is dropped (relaxed), the first kept
    impossible = Constraint(np.vstack([np.eye(12)[1], -np.eye(12)[1]]), np.array([-1.0, -1.0]))
    res = QPSolver().solve(a, b, v_sec, big, inequalities=[row, impossible])
    assert res.relaxed and res.velocity[0] <= free.velocity[0] - 0.1 + 1e-6


def test_damped_pinv_bounded_near_singularity():
    a = np.array([[1.0, 0.0], [1.0, 1e-9]])
    assert np.abs(damped_pinv(a)).max() < 1e3


def test_make_solver():
    assert make_solver("qp").name == "qp" and make_solver("pinv").name == "pinv"
    with pytest.raises(OptionError):
        make_solver("newton")
