"""ik.stepping: the soles on prescribed placements exactly, the limits by construction, the upper
body on its targets, an unreachable swing giving way before a standing sole."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ik.robot import load_robot
from ik.stepping import KNEE_BEND, SteppingTracker, bent_knee_limits, sole_placement


def standing(robot):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_standing)
    soles = [data.oMf[f].copy() for f in robot.sole_frame_ids.values()]
    rot = pin.Quaternion(robot.q_standing[6], *robot.q_standing[3:6]).toRotationMatrix()
    return soles, rot


def placement_error(robot, q, soles):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return max(float(np.linalg.norm(pin.log6(t.actInv(data.oMf[f])).vector))
               for f, t in zip(robot.sole_frame_ids.values(), soles, strict=True))


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_a_step_forward_lands_exactly_within_the_limits(name):
    robot = load_robot(name)
    soles, rot = standing(robot)
    tracker = SteppingTracker(robot, 30.0, robot.q_standing)
    target = robot.joint_positions(robot.q_standing)
    lower, upper = bent_knee_limits(robot)
    n, previous = 45, robot.q_standing.copy()
    for k in range(n):
        s = min(k / 30.0, 1.0)
        blend = s**3 * (10 - 15 * s + 6 * s**2)
        left = sole_placement(soles[0].translation + [0.2 * blend, 0.0, 0.06 * np.sin(np.pi * s)], 0.0)
        base = robot.q_standing[:3] + [0.1 * blend, 0.0, 0.0]
        stance = [k >= 30, True]
        q = tracker.step(target, base, rot, [left, soles[1]], stance)
        assert placement_error(robot, q, [left, soles[1]]) < 1e-5
        joints = robot.joint_positions(q)
        assert np.all(joints >= lower - 1e-9) and np.all(joints <= upper + 1e-9)
        rate = np.abs(robot.joint_positions(q) - robot.joint_positions(previous)) * 30.0
        assert np.all(rate <= robot.velocity_limit + 1e-6)
        previous = q
    assert tracker.relaxed_frames == 0
    arms = [robot.joint_index(j) for j in robot.profile.groups.get("arms", [])]
    np.testing.assert_allclose(robot.joint_positions(q)[arms], target[arms], atol=1e-6)


def test_an_unreachable_swing_gives_way_before_the_standing_sole():
    robot = load_robot("talos")
    soles, rot = standing(robot)
    tracker = SteppingTracker(robot, 30.0, robot.q_standing)
    target = robot.joint_positions(robot.q_standing)
    far = sole_placement(soles[0].translation + [3.0, 0.0, 0.5], 0.0)     # three metres away
    for _ in range(10):
        q = tracker.step(target, robot.q_standing[:3], rot, [far, soles[1]], [False, True])
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q)
        right = data.oMf[robot.sole_frame_ids["right"]]
        assert np.linalg.norm(pin.log6(soles[1].actInv(right)).vector) < 1e-4     # 0.1 mm
        left = data.oMf[robot.sole_frame_ids["left"]]
        corners = robot.profile.soles["left"].corners() @ left.rotation.T + left.translation
        assert corners[:, 2].min() >= -1e-6
    assert tracker.relaxed_frames > 0


def test_knees_stay_bent():
    robot = load_robot("g1")
    lower, upper = bent_knee_limits(robot)
    knee = robot.joint_index("left_knee_joint")
    assert lower[knee] == pytest.approx(KNEE_BEND) and upper[knee] == robot.upper[knee]
    others = np.ones(robot.n_joints, dtype=bool)
    others[[knee, robot.joint_index("right_knee_joint")]] = False
    np.testing.assert_array_equal(lower[others], robot.lower[others])
