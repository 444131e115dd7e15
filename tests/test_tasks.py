"""ik.tasks: each task's Jacobian matches finite differences of its error."""

import numpy as np
import pinocchio as pin
import pytest

from ik.robot import load_robot
from ik.tasks import BaseOrientationTask, ComTask, Configuration, FrameTask, PostureTask


@pytest.fixture(scope="module")
def robot():
    return load_robot("g1")


def numeric_jacobian(task, model, q, eps=1e-6):
    c0 = Configuration(model, q)
    e0 = task.compute_error(c0)
    jac = np.zeros((len(e0), model.nv))
    for i in range(model.nv):
        dv = np.zeros(model.nv)
        dv[i] = eps
        jac[:, i] = (task.compute_error(Configuration(model, pin.integrate(model, q, dv))) - e0) / eps
    return jac


def perturbed(robot):
    rng = np.random.default_rng(3)
    return pin.integrate(robot.model, robot.q_standing, rng.normal(0, 0.1, robot.model.nv))


def test_com_task(robot):
    q = perturbed(robot)
    task = ComTask(target=np.zeros(3))
    c = Configuration(robot.model, q)
    assert np.allclose(task.compute_jacobian(c), numeric_jacobian(task, robot.model, q), atol=1e-5)


def test_frame_task(robot):
    q = perturbed(robot)
    fid = robot.sole_frame_ids["left"]
    c = Configuration(robot.model, q)
    target = c.frame_placement(fid).copy()
    task = FrameTask(fid, target)
    # at the target the log6 Jacobian is the frame Jacobian
    assert np.allclose(task.compute_jacobian(c), numeric_jacobian(task, robot.model, q), atol=1e-5)
    assert np.allclose(task.compute_error(c), 0.0)


def test_posture_and_base_tasks(robot):
    q = perturbed(robot)
    posture = PostureTask(robot.idx_q, robot.idx_v, robot.joint_positions(q), np.zeros(robot.n_joints))
    c = Configuration(robot.model, q)
    assert np.allclose(posture.compute_jacobian(c), numeric_jacobian(posture, robot.model, q), atol=1e-5)
    rot = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    base = BaseOrientationTask(rot)
    assert np.allclose(base.compute_jacobian(c), numeric_jacobian(base, robot.model, q), atol=1e-5)
    assert np.allclose(posture.compute_desired_velocity(c), 0.0)
