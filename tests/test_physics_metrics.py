"""retarget.physics.metrics: fall, slip, centre of pressure, tracking and torque figures of a recorded run."""

import numpy as np
import pytest

from retarget.physics import metrics


def test_fall_is_the_first_sample_any_condition_holds():
    height = np.array([1.0, 1.0, 0.9, 0.6, 0.5])
    ref = np.ones(5)
    tilt = np.radians([0, 5, 40, 50, 60])
    other = np.array([False, False, False, True, True])
    assert metrics.fall_index(height, ref, tilt, other, 0.7, np.radians(30)) == (
        2, "base tilted more than 30 deg from the reference")
    assert metrics.fall_index(height, ref, np.zeros(5), np.zeros(5, bool), 0.7, 1.0)[0] == 3
    assert metrics.fall_index(np.ones(5), ref, np.zeros(5), np.zeros(5, bool), 0.7, 1.0) == (None, None)


def test_slip_counts_only_movement_while_in_contact_and_re_anchors_at_touch_down():
    pos = np.zeros((8, 3))
    pos[:, 0] = [0.0, 0.001, 0.002, 0.05, 0.10, 0.10, 0.1005, 0.101]
    contact = np.array([True, True, True, False, False, True, True, True])
    assert metrics.slip(pos, contact) == pytest.approx(0.002)
    assert metrics.slip(pos, np.zeros(8, bool)) == 0.0


def test_cop_margin_against_the_polygon_of_the_loaded_soles():
    sole = np.array([[-0.1, -0.05, 0], [0.1, -0.05, 0], [0.1, 0.05, 0], [-0.1, 0.05, 0]])
    corners = np.stack([sole + [0, 0.1, 0], sole - [0, 0.1, 0]])[None].repeat(3, axis=0)  # (3, 2, 4, 3)
    weight = 800.0
    centred = np.array([0, 0, weight, 0, 0, 0])  # CoP at the origin
    forward = np.array([0, 0, weight, 0, -weight * 0.09, 0])  # CoP x = 0.09
    wrench = np.stack([centred, forward, np.zeros(6)])
    cop, margin = metrics.cop_margins(wrench, corners, np.array([[True, True], [True, True], [True, True]]),
                                      min_force=10.0)
    np.testing.assert_allclose(cop[1], [0.09, 0.0])
    assert margin[0] == pytest.approx(0.1)  # 0.1 m to the toe and heel lines
    assert margin[1] == pytest.approx(0.01)
    assert np.isnan(margin[2])  # nothing on the floor
    _, one_foot = metrics.cop_margins(wrench[:1], corners[:1], np.array([[True, False]]))
    assert one_foot[0] == pytest.approx(-0.05)  # the origin is 5 cm outside the left sole


def test_block_mean_tracking_and_torque_use():
    np.testing.assert_allclose(metrics.block_mean(np.arange(5.0), 2), [0.5, 2.5, 4.0])
    q_ref = np.zeros((4, 2))
    q = np.array([[0.0, 0.1], [0.0, -0.2], [0.0, 0.0], [0.0, 0.0]])
    rms, worst, joint = metrics.tracking_error(q, q_ref)
    assert rms == pytest.approx(np.sqrt((0.01 + 0.04) / 8))
    assert (worst, joint) == (pytest.approx(0.2), 1)
    use = metrics.torque_use(np.array([[5.0, 1.0], [10.0, 2.0]]), np.array([[5.0, 1.0], [30.0, 2.0]]),
                             np.array([10.0, 4.0]))
    assert use == {"applied_max": 1.0, "demanded_max": 3.0, "worst_joint": 0, "saturated_fraction": 0.5}
    up = np.array([[0.0, 0.0, 1.0], [np.sin(0.3), 0.0, np.cos(0.3)]])
    np.testing.assert_allclose(metrics.tilt_between(up, np.array([[0.0, 0.0, 1.0]] * 2)), [0.0, 0.3])
