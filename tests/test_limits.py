"""ik.limits: every limit of the balance QP in one shape, G v <= h."""

import numpy as np
import pytest

from ik.limits import Constraint, FrictionLimit, JointVelocityLimit, ZmpLimit, stack, wrench_constraint
from stabiliser.support import halfplanes, signed_distance
from stabiliser.wrench_cone import normalised_violation
from stabiliser.zmp import LinearisedWrench, friction_rows

SQUARE = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])


def test_stack_keeps_the_order_and_the_rows():
    a = Constraint(np.ones((2, 3)), np.zeros(2))
    b = Constraint(2 * np.ones((1, 3)), np.ones(1))
    assert stack([]) is None and stack([a]) is a
    both = stack([a, b])
    assert both.rows == 3 and np.array_equal(both.G[2], [2.0, 2.0, 2.0]) and np.array_equal(both.h, [0, 0, 1])


def test_joint_velocity_limit_reaches_the_position_limits_within_a_frame():
    limit = JointVelocityLimit(idx_q=np.array([7, 8]), idx_v=np.array([6, 7]), lower=np.array([-1.0, -1.0]),
                               upper=np.array([1.0, 1.0]), vmax=np.array([2.0, 2.0]), nv=8)
    q = np.zeros(9)
    q[7], q[8] = 0.99, 1.5           # near the upper limit; beyond it
    bounds = limit.compute_bounds(q, fps=100.0)
    assert np.all(np.isinf(bounds.lower[:6])) and np.all(np.isinf(bounds.upper[:6]))
    assert bounds.upper[6] == pytest.approx((1.0 - 1e-3 - 0.99) * 100.0) and bounds.lower[6] == -2.0
    assert bounds.lower[7] == bounds.upper[7] == 0.0     # the limits cross: the joint is held


def test_wrench_constraint_is_the_rows_on_the_linearised_wrench():
    rng = np.random.default_rng(0)
    rows, slope, constant, offset = (rng.normal(size=(4, 6)), rng.normal(size=(6, 9)), rng.normal(size=6),
                                     rng.normal(size=9))
    c = wrench_constraint(rows, LinearisedWrench(slope, constant), offset)
    v = rng.normal(size=9)
    assert c.G @ v - c.h == pytest.approx(rows @ (slope @ (v + offset) + constant))


def test_zmp_limit_margin_is_the_distance_inside_the_polygon():
    normals, offsets = halfplanes(SQUARE)
    limit = ZmpLimit(normals, offsets, np.zeros((0, 2)), np.zeros(0))
    for p in ([0.0, 0.0], [0.05, -0.02], [0.3, 0.0]):
        wrench = np.array([0.0, 0.0, 100.0, 100.0 * p[1], -100.0 * p[0], 0.0])   # ZMP at p
        assert limit.margin_of(wrench, 0.02) == pytest.approx(
            float(signed_distance(np.array([p]), SQUARE)[0]))
        assert bool(np.all(limit.rows(0.0) @ wrench <= 1e-9)) == (np.abs(p).max() <= 0.1)


def test_friction_limit_excess_is_the_normalised_violation():
    rows = friction_rows(np.zeros(2), 0.7, 0.1)
    limit = FrictionLimit(rows)
    for wrench in (np.array([10.0, 0.0, 100.0, 0, 0, 1.0]), np.array([90.0, 0.0, 100.0, 0, 0, 0.0])):
        assert limit.excess(wrench) == pytest.approx(normalised_violation(rows, wrench))
    assert (limit.excess(np.array([90.0, 0.0, 100.0, 0, 0, 0.0]))
            > 0 > limit.excess(np.array([1.0, 0, 100.0, 0, 0, 0])))
