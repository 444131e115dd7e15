"""retarget.physics.synthetic: reference trajectories with a known answer (standing; leaning past
the toes)."""

import numpy as np
import pinocchio as pin
import pytest

from ik.robot import load_robot
from retarget.physics import synthetic
from stabiliser.support import signed_distance


@pytest.mark.parametrize("robot_name", ["talos", "g1"])
def test_leaning_keeps_the_soles_flat_and_moves_the_com_as_asked(robot_name):
    robot = load_robot(robot_name)
    traj = synthetic.leaning(robot, com_shift=0.3, ramp=1.0, hold=0.5)
    assert traj.n_frames == 46 and traj.robot == robot_name
    assert traj.com[-1, 0] - traj.com[0, 0] == pytest.approx(0.3, abs=1e-6)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, robot.q_standing)
    start = {s: data.oMf[f].copy() for s, f in robot.sole_frame_ids.items()}
    for q in traj.configurations()[::9]:
        pin.framesForwardKinematics(model, data, q)
        for side, fid in robot.sole_frame_ids.items():
            assert np.linalg.norm(pin.log6(start[side].inverse() * data.oMf[fid]).vector) < 1e-9
    # holding the lean, the ZMP is under the CoM, far past the toes
    assert signed_distance(traj.zmp[-1:], traj.support_polygon)[0] < -0.1
    np.testing.assert_allclose(traj.zmp[-5:], traj.com[-5:, :2], atol=1e-6)


def test_standing_holds_still_with_the_zmp_under_the_com():
    robot = load_robot("talos")
    traj = synthetic.standing(robot, seconds=1.0, fps=20.0)
    assert traj.n_frames == 21
    np.testing.assert_allclose(traj.joint_velocities, 0.0)
    np.testing.assert_allclose(traj.zmp, traj.com[:, :2], atol=1e-9)
