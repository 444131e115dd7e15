"""retarget.exporters.model: which robot model, joints matched by name, configurations, rejected
trajectories."""

import dataclasses

import numpy as np
import pytest

from retarget.errors import InputError, OptionError, ProfileError
from retarget.exporters.model import check_trajectory, configurations, joint_order, resolve_model
from tests.conftest import REPO
from tests.test_exporters_bodies import smooth_trajectory


@pytest.fixture(scope="module")
def traj():
    return smooth_trajectory("g1", n=6)


def test_robot_comes_from_the_trajectory(traj):
    em = resolve_model(traj)
    assert em.name == "g1" and list(em.joint_names) == traj.joint_names
    q = configurations(em, traj)
    assert q.shape == (6, em.model.nq)
    assert np.allclose(q, traj.configurations())


def test_urdf_and_profile_options_give_the_same_model(traj):
    bundled = resolve_model(traj)
    raw = resolve_model(traj, urdf=bundled.urdf)
    assert raw.name == bundled.urdf.stem and raw.joint_names == bundled.joint_names
    assert np.allclose(configurations(raw, traj), configurations(bundled, traj))
    named = resolve_model(traj, robot="mybot", urdf=bundled.urdf)
    assert named.name == "mybot"
    profiled = resolve_model(traj, profile=REPO / "data" / "robots" / "g1.yaml")
    assert profiled.name == "g1" and profiled.joint_names == bundled.joint_names


def test_joints_are_matched_by_name(traj):
    em = resolve_model(traj)
    perm = np.random.default_rng(0).permutation(len(traj.joint_names))
    shuffled = dataclasses.replace(traj, joint_names=[traj.joint_names[i] for i in perm],
                                   joint_positions=traj.joint_positions[:, perm])
    order = joint_order(em, shuffled)
    assert [shuffled.joint_names[i] for i in order] == list(em.joint_names)
    assert np.allclose(configurations(em, shuffled), configurations(em, traj))


def test_mismatched_joints_are_an_input_error(traj):
    talos = resolve_model(traj, robot="talos")
    with pytest.raises(InputError, match=r"clip\.npz: trajectory of robot 'g1' lacks 32 joints of talos"):
        joint_order(talos, traj, source="clip.npz")
    em = resolve_model(traj)
    fewer = dataclasses.replace(traj, joint_names=traj.joint_names[:-1],
                                joint_positions=traj.joint_positions[:, :-1])
    with pytest.raises(InputError, match="lacks 1 joints of g1 \\(right_wrist_yaw_joint\\)"):
        joint_order(em, fewer)
    twice = dataclasses.replace(traj, joint_names=traj.joint_names + ["left_knee_joint"],
                                joint_positions=np.hstack([traj.joint_positions,
                                                           traj.joint_positions[:, :1]]))
    with pytest.raises(InputError, match="names a joint twice"):
        joint_order(em, twice)


def test_bad_robot_choices(traj, tmp_path):
    with pytest.raises(ProfileError, match="unknown robot 'atlas'"):
        resolve_model(traj, robot="atlas")
    with pytest.raises(OptionError, match="names no robot"):
        resolve_model(dataclasses.replace(traj, robot=""))
    with pytest.raises(ProfileError, match="URDF not found"):
        resolve_model(traj, urdf=tmp_path / "none.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>\n</robot>\n")
    with pytest.raises(ProfileError) as exc:
        resolve_model(traj, urdf=bad)
    assert "\n" not in str(exc.value) and "bad.urdf" in str(exc.value)


def test_unexportable_trajectories_name_the_frame(traj):
    check_trajectory(traj)
    nan = traj.joint_positions.copy()
    nan[3, 7] = np.nan
    with pytest.raises(InputError, match=r"^t\.npz: frame 3: joint_positions is not finite$"):
        check_trajectory(dataclasses.replace(traj, joint_positions=nan), "t.npz")
    quat = traj.base_orientation.copy()
    quat[2] *= 1.5
    with pytest.raises(InputError, match="frame 2: base_orientation is not a unit quaternion"):
        check_trajectory(dataclasses.replace(traj, base_orientation=quat))
    empty = dataclasses.replace(traj, joint_positions=traj.joint_positions[:0])
    with pytest.raises(InputError, match="no frames"):
        check_trajectory(empty)
    # a nearly-unit quaternion (a CSV's rounding) is accepted and normalised
    close = dataclasses.replace(traj, base_orientation=traj.base_orientation * (1 + 1e-7))
    check_trajectory(close)
    q = configurations(resolve_model(traj), close)
    assert np.allclose(np.linalg.norm(q[:, 3:7], axis=1), 1.0, atol=1e-15)
