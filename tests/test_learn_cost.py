"""The reaching cost terms, each on a hand-made case, and the DTW distance."""

from __future__ import annotations

import numpy as np
import pytest

from retarget.errors import OptionError
from retarget.learn.cost import (
    CostWeights,
    StabilityBarrier,
    acceleration_cost,
    limit_cost,
    orientation_error,
    position_error,
    quaternion_log,
    quaternion_multiply,
    total,
    trajectory_similarity,
)
from retarget.learn.dtw import dtw_distance

SQUARE = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])   # centre (0, 0), dist 1


def dtw_distance_reference(a: np.ndarray, b: np.ndarray) -> float:
    """The DTW distance by the plain double loop (O(T S) Python steps): the reference for dtw_distance."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    t_len, s_len = len(a), len(b)
    acc = np.full((t_len + 1, s_len + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, t_len + 1):
        for j in range(1, s_len + 1):
            c = float(np.linalg.norm(a[i - 1] - b[j - 1]))
            acc[i, j] = c + min(acc[i - 1, j], acc[i, j - 1], acc[i - 1, j - 1])
    return float(acc[t_len, s_len])


def z_rotation(angle: float) -> np.ndarray:
    return np.array([0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)])


def test_stability_barrier_by_hand():
    f = StabilityBarrier.of(SQUARE, eps=0.1)
    np.testing.assert_allclose(f.centre, [0.0, 0.0], atol=1e-9)
    assert f.centre_distance == pytest.approx(1.0)
    assert f.bound == pytest.approx((1 / 0.1 - 1) ** 2)                   # 81
    points = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, -0.75], [0.95, 0.0], [2.0, 0.0], [0.0, 0.9]])
    expected = [0.0, (1 / 0.5 - 1) ** 2, (1 / 0.25 - 1) ** 2, 81.0, 81.0, 81.0]   # 0.9: dist = eps -> bound
    np.testing.assert_allclose(f(points), expected, atol=1e-9)
    zmp = np.array([[[0.0, 0.0], [0.5, 0.0]], [[2.0, 0.0], [0.0, 0.0]]])          # (K=2, N+1=2, 2)
    np.testing.assert_allclose(f.cost(zmp), [0.5, 40.5])
    with pytest.raises(OptionError):
        StabilityBarrier.of(SQUARE, eps=1.5)


def test_position_error_by_hand():
    assert position_error(np.array([3.0, 4.0, 0.0]), np.zeros(3)) == pytest.approx(5.0)
    np.testing.assert_allclose(position_error(np.array([[1.0, 1.0, 1.0], [1.0, 2.0, 3.0]]),
                                              np.array([1.0, 2.0, 3.0])),
                               [np.sqrt(5.0), 0.0])


def test_orientation_error_by_hand():
    assert orientation_error(z_rotation(0.5), z_rotation(0.2)) == pytest.approx(0.3)
    assert orientation_error(-z_rotation(0.5), z_rotation(0.2)) == pytest.approx(0.3)     # q and -q
    assert orientation_error(z_rotation(0.2), z_rotation(0.2)) == pytest.approx(0.0, abs=1e-12)
    about_x = np.array([np.sin(1.0), 0.0, 0.0, np.cos(1.0)])                             # 2 rad about x
    assert orientation_error(about_x, np.array([0, 0, 0, 1.0])) == pytest.approx(2.0)
    np.testing.assert_allclose(quaternion_log(z_rotation(0.6)), [0, 0, 0.3])
    np.testing.assert_allclose(quaternion_multiply(z_rotation(0.1), z_rotation(0.2)), z_rotation(0.3))


def test_acceleration_and_limit_costs_by_hand():
    acc = np.tile([1.0, 2.0], (4, 1))                                  # ||a||^2 = 5 every sample
    assert acceleration_cost(acc) == pytest.approx(5.0)
    positions = np.array([[0.0, 0.0], [1.2, -0.5], [0.9, -1.3]])
    velocities = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, -1.0]])
    lower, upper, vmax = np.array([-1.0, -1.0]), np.array([1.0, 1.0]), np.array([2.0, 2.0])
    # position excess: joint 0 0.2, joint 1 0.3; velocity excess: joint 0 (3 - 2) / 2 = 0.5
    assert limit_cost(positions, velocities, lower, upper, vmax) == pytest.approx(0.2 + 0.3 + 0.5)
    assert limit_cost(np.zeros((3, 2)), np.zeros((3, 2)), lower, upper, vmax) == 0.0
    np.testing.assert_allclose(limit_cost(positions, velocities, lower, upper, vmax, per_joint=True),
                               [0.7, 0.3])


def test_dtw_by_hand_and_against_the_double_loop():
    a = np.array([[0.0], [1.0], [2.0]])
    b = np.array([[0.0], [0.0], [1.0], [2.0]])
    assert dtw_distance(a, b) == pytest.approx(0.0)                        # b is a warped a
    assert dtw_distance(np.array([[0.0], [1.0]]), np.array([[0.0], [2.0]])) == pytest.approx(1.0)
    assert dtw_distance(np.array([[0.0, 0.0]]), np.array([[3.0, 4.0]])) == pytest.approx(5.0)
    rng = np.random.default_rng(0)
    batch = rng.standard_normal((3, 17, 4)).cumsum(axis=1)
    ref = rng.standard_normal((11, 4)).cumsum(axis=0)
    got = dtw_distance(batch, ref)
    assert got.shape == (3,)
    for k in range(3):
        assert got[k] == pytest.approx(dtw_distance_reference(batch[k], ref))
    assert trajectory_similarity(batch, ref)[1] == pytest.approx(got[1] / 17)


def test_weights_parse_and_total():
    w = CostWeights.parse("stab=40, traj=0.5")
    assert (w.stab, w.pos, w.ori, w.traj, w.acc) == (40.0, 20.0, 4.0, 0.5, 0.0)
    terms = {"stab": np.array([1.0, 0.0]), "pos": np.array([0.1, 0.2]), "acc": np.array([3.0, 3.0])}
    np.testing.assert_allclose(total(terms, w), [40 + 2, 4])
    for bad in ("stab", "speed=3", "pos=abc", "pos=-1"):
        with pytest.raises(OptionError):
            CostWeights.parse(bad)
