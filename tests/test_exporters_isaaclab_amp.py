"""retarget.exporters.isaaclab_amp: the NPZ keys, dtypes and shapes; dofs round trip; link poses against an
independent FK; quaternions w,x,y,z; velocities against finite differences."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.exporters import export
from retarget.exporters.isaaclab_amp import KEYS
from tests.conftest import REPO, converted
from tests.test_exporters_bodies import (
    central_difference,
    independent_body_poses,
    rotation_rate,
    smooth_trajectory,
    urdf_tree,
)

SAMPLE = REPO / "data" / "samples" / "reach.bvh"


def write_and_load(traj, path):
    result = export(traj, path, "isaaclab-amp")
    with np.load(result.path, allow_pickle=False) as z:  # what Isaac Lab's MotionLoader does
        return result, {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    traj = converted(SAMPLE, "g1", stabilise=False)[1]
    return traj, write_and_load(traj, tmp_path_factory.mktemp("amp") / "reach_amp.npz")[1]


def test_keys_shapes_and_dtypes(sample):
    traj, z = sample
    n, j = traj.joint_positions.shape
    b = len(z["body_names"])
    assert list(z) == list(KEYS)
    assert z["fps"].shape == () and float(z["fps"]) == traj.fps
    assert z["dof_names"].dtype.kind == "U" and z["body_names"].dtype.kind == "U"
    assert z["dof_names"].tolist() == traj.joint_names
    assert b == 39 and z["body_names"][0] == "pelvis"
    shapes = {"dof_positions": (n, j), "dof_velocities": (n, j), "body_positions": (n, b, 3),
              "body_rotations": (n, b, 4), "body_linear_velocities": (n, b, 3),
              "body_angular_velocities": (n, b, 3)}
    for key, shape in shapes.items():
        assert z[key].shape == shape and z[key].dtype == np.float64, key


def test_dofs_round_trip(sample):
    traj, z = sample
    assert np.array_equal(z["dof_positions"], traj.joint_positions)
    assert np.array_equal(z["dof_velocities"], traj.joint_velocities)


def test_bodies_match_independent_fk_and_quaternions_are_wxyz(sample):
    traj, z = sample
    frames = [0, traj.n_frames // 2, traj.n_frames - 1]
    from retarget.exporters.model import resolve_model

    urdf = resolve_model(traj).urdf
    assert sorted(z["body_names"].tolist()) == sorted(urdf_tree(str(urdf))[1])
    ref = independent_body_poses(urdf, traj, z["body_names"].tolist(), frames)
    assert np.allclose(z["body_positions"][frames], ref[..., :3, 3], atol=1e-9)
    q = z["body_rotations"][frames].reshape(-1, 4)
    back = Rotation.from_quat(q, scalar_first=True).as_matrix().reshape(ref[..., :3, :3].shape)
    assert np.allclose(back, ref[..., :3, :3], atol=1e-9)
    # the root link's quaternion is the base quaternion with w moved first (up to sign)
    root = z["body_rotations"][:, 0]
    dots = np.sum(root * traj.base_orientation[:, [3, 0, 1, 2]], axis=1)
    assert np.allclose(np.abs(dots), 1.0, atol=1e-9)
    # unit, continuous over time, first frame w >= 0
    rot = z["body_rotations"]
    assert np.allclose(np.linalg.norm(rot, axis=-1), 1.0)
    assert np.all(np.sum(rot[1:] * rot[:-1], axis=-1) >= 0) and np.all(rot[0, :, 0] >= 0)


@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_velocities_match_finite_differences(robot, tmp_path):
    traj = smooth_trajectory(robot, n=31)
    _, z = write_and_load(traj, tmp_path / "amp.npz")
    fps = float(z["fps"])
    lin = central_difference(z["body_positions"], fps)
    quat_xyzw = z["body_rotations"][..., [1, 2, 3, 0]]
    rot = Rotation.from_quat(quat_xyzw.reshape(-1, 4)).as_matrix().reshape(quat_xyzw.shape[:-1] + (3, 3))
    ang = rotation_rate(rot, fps)
    assert np.allclose(z["body_linear_velocities"][1:-1], lin, atol=2e-3 * np.abs(lin).max())
    assert np.allclose(z["body_angular_velocities"][1:-1], ang, atol=2e-3 * np.abs(ang).max())


def test_real_sample_velocities_match_finite_differences(sample):
    traj, z = sample
    lin = central_difference(z["body_positions"], traj.fps)
    assert np.abs(lin).max() > 0.1
    assert np.allclose(z["body_linear_velocities"][1:-1], lin, atol=0.02 * np.abs(lin).max())


def test_joint_columns_follow_the_robot_order(sample, tmp_path):
    traj, z = sample
    perm = np.random.default_rng(1).permutation(len(traj.joint_names))
    shuffled = dataclasses.replace(traj, joint_names=[traj.joint_names[i] for i in perm],
                                   joint_positions=traj.joint_positions[:, perm],
                                   joint_velocities=traj.joint_velocities[:, perm])
    _, zz = write_and_load(shuffled, tmp_path / "shuffled.npz")
    assert zz["dof_names"].tolist() == traj.joint_names
    for key in KEYS[1:]:
        assert np.array_equal(zz[key], z[key]), key
