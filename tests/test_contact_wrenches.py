"""ik.contact_wrenches and ik.torque_limits: the ground wrench split between the soles, the torques."""

import numpy as np
import pinocchio as pin
import pytest

from ik.contact_wrenches import splitter_for
from ik.errors import ProfileError
from ik.robot import load_robot
from ik.torque_limits import torque_limits, urdf_efforts
from stabiliser.sole_contact import cop_margin


@pytest.fixture(scope="module", params=["talos", "g1"])
def robot(request):
    return load_robot(request.param)


def test_standing_still_each_sole_carries_half_the_weight_inside_its_margin(robot):
    splitter = splitter_for(robot)
    q = robot.q_standing
    zero = np.zeros(robot.model.nv)
    split = splitter.split(q, zero, zero)
    assert split.feasible == 2
    weight = pin.computeTotalMass(robot.model) * 9.81
    assert split.wrenches[:, 2].sum() == pytest.approx(weight, rel=1e-6)
    assert split.wrenches[0, 2] == pytest.approx(split.wrenches[1, 2], rel=0.05)
    for i, side in enumerate(robot.sole_frame_ids):
        sole = robot.profile.soles[side]
        assert cop_margin(split.wrenches[i], sole.x, sole.y) >= splitter.cones[i].cop_margin - 1e-6


def test_torques_are_the_inverse_dynamics_with_the_sole_wrenches(robot):
    """tau = rnea(q, v, a, f_ext)[joints] with the wrenches as external forces on the sole frames."""
    rng = np.random.default_rng(1)
    splitter = splitter_for(robot)
    model, data = robot.model, robot.model.createData()
    q = robot.q_standing.copy()
    v = 0.1 * rng.normal(size=model.nv)
    a = 0.5 * rng.normal(size=model.nv)
    split = splitter.split(q, v, a)
    pin.framesForwardKinematics(model, data, q)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for w, fid in zip(split.wrenches, robot.sole_frame_ids.values(), strict=True):
        frame = model.frames[fid]
        fext[frame.parentJoint] += frame.placement.act(pin.Force(w[:3], w[3:]))
    tau = pin.rnea(model, data, q, v, a, fext)
    assert np.abs(tau[:6]).max() < 1e-6 * max(1.0, np.abs(split.wrenches).max())
    assert np.allclose(tau[robot.idx_v], split.torques, atol=1e-6)


def test_a_base_wrench_the_soles_cannot_supply_is_reported(robot):
    splitter = splitter_for(robot)
    q = robot.q_standing
    a = np.zeros(robot.model.nv)
    a[1] = 30.0                                   # the base thrown sideways: far more than friction holds
    split = splitter.split(q, np.zeros(robot.model.nv), a)
    assert split.feasible == 0


def test_torque_limits_come_from_the_profile_source():
    talos = load_robot("talos")
    limits = dict(zip(talos.joint_names, torque_limits(talos), strict=True))
    assert limits["arm_left_2_joint"] == pytest.approx(100.0)      # PAL's full model, not the reduced 22.3
    assert talos.model.effortLimit[talos.idx_v][talos.joint_names.index("arm_left_2_joint")] < 30
    g1 = load_robot("g1")
    assert np.all(torque_limits(g1) > 0)


def test_unreadable_effort_source_is_a_profile_error(tmp_path):
    with pytest.raises(ProfileError):
        urdf_efforts(tmp_path / "missing.urdf")
    (tmp_path / "empty.urdf").write_text("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(ProfileError):
        urdf_efforts(tmp_path / "empty.urdf")
