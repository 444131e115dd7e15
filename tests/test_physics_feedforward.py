"""retarget.physics.feedforward: inverse dynamics with the base wrench shared between the soles."""

import numpy as np
import pinocchio as pin
import pytest

import retarget
from ik.robot import load_robot
from retarget.physics import synthetic
from retarget.physics.feedforward import feedforward, trajectory_feedforward
from stabiliser.zmp import GRAVITY


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos")


def test_standing_shares_the_weight_equally_and_needs_no_residual(talos):
    qs = synthetic.standing(talos, seconds=0.2).configurations()
    tau, wrenches, residual = feedforward(talos, qs, 30.0)
    weight = pin.computeTotalMass(talos.model) * GRAVITY
    assert np.abs(residual).max() < 1e-3 * weight
    np.testing.assert_allclose(wrenches[:, :, 2].sum(axis=1), weight, rtol=1e-4)
    # both feet carry about half (the least-torque split follows the model's own small asymmetry)
    np.testing.assert_allclose(wrenches[:, 0, 2], wrenches[:, 1, 2], rtol=0.05)
    # the joint torques are what holds the standing posture against gravity: the full dynamics with
    # these torques and sole wrenches balance exactly (M a + h = S^T tau + J^T f with a = 0)
    model, data = talos.model, talos.model.createData()
    q = qs[0]
    h = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    generalised = np.zeros(model.nv)
    generalised[talos.idx_v] = tau[0]
    for i, side in enumerate(("left", "right")):
        jac = pin.getFrameJacobian(model, data, talos.sole_frame_ids[side], pin.LOCAL)
        generalised += jac.T @ wrenches[0, i]
    np.testing.assert_allclose(generalised, h, atol=1e-3 * weight)
    # knees carry the largest static load of the legs
    legs = [talos.joint_index(f"leg_left_{k}_joint") for k in range(1, 7)]
    assert np.argmax(np.abs(tau[0, legs])) == 3


def test_sole_wrenches_keep_each_centre_of_pressure_inside_its_sole(talos):
    traj = retarget.convert(retarget.load_motion("data/samples/reach.bvh"), "talos")
    _, wrenches, residual = feedforward(talos, traj.configurations(), traj.fps)
    assert np.abs(residual).max() < 1.0  # the stabilised ZMP is inside the polygon: the feet can do it
    sole = talos.profile.soles["left"]
    fz = wrenches[..., 2]
    assert fz.min() > 0
    cop_x = -wrenches[..., 4] / fz
    cop_y = wrenches[..., 3] / fz
    assert np.all((cop_x >= sole.x[0] - 1e-6) & (cop_x <= sole.x[1] + 1e-6))
    assert np.all((cop_y >= sole.y[0] - 1e-6) & (cop_y <= sole.y[1] + 1e-6))


def test_the_check_plays_the_files_torques(talos):
    traj = retarget.convert(retarget.load_motion("data/samples/reach.bvh"), "talos")
    qs = traj.configurations()
    tau, residual, source = trajectory_feedforward(traj, talos, qs)
    assert source == "file" and np.array_equal(tau, traj.joint_torques) and not residual.any()
    computed, _, _ = feedforward(talos, qs, traj.fps)
    # the same split, from the same central differences (the file's splits keep a CoP margin)
    assert np.abs(computed - tau).max() < 0.05 * np.abs(tau).max()
    traj.joint_torques = None
    assert trajectory_feedforward(traj, talos, qs)[2] == "inverse dynamics"


def test_a_lean_beyond_the_toes_is_more_than_the_feet_can_give(talos):
    traj = synthetic.leaning(talos, com_shift=0.3, ramp=1.0, hold=0.2)
    _, wrenches, residual = feedforward(talos, traj.configurations(), traj.fps)
    weight = pin.computeTotalMass(talos.model) * GRAVITY
    assert np.abs(residual[-1]).max() > 0.05 * weight
    # the best the feet can do: the centre of pressure on the toe line
    cop_x = -wrenches[-1, :, 4] / wrenches[-1, :, 2]
    np.testing.assert_allclose(cop_x, talos.profile.soles["left"].x[1], atol=1e-4)
