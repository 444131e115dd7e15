"""ik.contact_wrenches and ik.torque_limits: the ground wrench split between the soles, the torques."""

import numpy as np
import pinocchio as pin
import pytest

from ik.contact_wrenches import splitter_for
from ik.dynamics import finite_difference_motion
from ik.errors import ProfileError
from ik.robot import load_robot
from ik.torque_limits import torque_limits, urdf_efforts
from stabiliser.sole_contact import cop_margin
from tests.conftest import DATA, REPO, converted, require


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


# ---------------------------------------------------------------------------------------------------
# the compiled split (ik.native: split_contacts) against the Python reference

KICK = DATA / "mocap/bandai/dataset-1_kick_normal_001.bvh"
REACH = REPO / "data/samples/reach.bvh"


def _native_or_skip():
    from ik.contact_wrenches import _native_module
    from ik.native import unavailable_reason

    module = _native_module()
    if module is None:
        pytest.skip(f"the compiled split is not available: {unavailable_reason() or 'an older build'}")
    return module


def _motion(robot, clip):
    """A converted clip's configurations (N, nq) and their central differences (N, nv) twice."""
    _, traj = converted(require(clip), robot.name)
    qs = np.tile(robot.q_standing, (traj.n_frames, 1))
    qs[:, :7] = np.hstack([traj.base_position, traj.base_orientation])
    order = [traj.joint_names.index(name) for name in robot.joint_names]
    qs[:, robot.idx_q] = traj.joint_positions[:, order]
    v, a = finite_difference_motion(robot.model, qs, traj.fps)
    return qs, v, a


def _assert_same_splits(splitter, qs, v, a):
    """Levels equal; wrenches, torques and residuals to 1e-6 of the frame's largest where feasible.

    Not compared where neither cone set holds (level 0): the closest split's QP (weight 1e6) often ends
    in proxsuite's MAX_ITER or a spurious PRIMAL_INFEASIBLE, whose iterate hangs on the last bits of its
    inputs (numpy's and Eigen's products differ there): either side may return another point."""
    ref = splitter.split_frames(qs, v, a, native=False)
    got = splitter.split_frames(qs, v, a, native=True)
    wrenches, torques, levels, residual = ref
    assert np.array_equal(got[2], levels)
    feasible = levels > 0
    size = np.maximum(np.abs(wrenches).reshape(len(qs), -1).max(axis=1), 1.0)
    for r, g in ((wrenches, got[0]), (torques, got[1]), (residual, got[3])):
        r, g = r.reshape(len(r), -1), g.reshape(len(g), -1)
        scale = np.maximum(np.abs(r).max(axis=1), size)
        gap = np.abs(r - g).max(axis=1) / scale
        assert gap[feasible].max(initial=0.0) < 1e-6
    return levels


@pytest.mark.parametrize("clip", [KICK, REACH], ids=["kick", "reach"])
def test_the_compiled_split_matches_the_python_one_on_a_clip(robot, clip):
    _native_or_skip()
    splitter = splitter_for(robot)
    qs, v, a = _motion(robot, clip)
    _assert_same_splits(splitter, qs, v, a)
    wrenches, torques, levels = splitter.split_trajectory(qs, v, a)
    assert wrenches.shape == (len(qs), 2, 6) and torques.shape == (len(qs), robot.n_joints)
    assert levels.dtype.kind == "i"


def test_the_compiled_split_matches_the_python_one_at_every_level(robot):
    """The clip's frames pushed off balance: the fallbacks (no margin, the closest split) agree too."""
    _native_or_skip()
    rng = np.random.default_rng(7)
    splitter = splitter_for(robot)
    qs, v, a = _motion(robot, REACH)
    pick = rng.choice(len(qs), size=120, replace=True)
    qs, v, a = qs[pick], v[pick], a[pick].copy()
    # the base pushed sideways and forwards, harder frame by frame (up to ~3 m/s^2 at 1 sigma)
    a[:, :2] += rng.normal(size=(len(a), 2)) * np.linspace(0.0, 3.0, len(a))[:, None]
    levels = _assert_same_splits(splitter, qs, v, a)
    assert set(levels.tolist()) == {0, 1, 2}
