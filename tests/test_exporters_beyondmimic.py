"""retarget.exporters.beyondmimic: headerless CSV, base x,y,z + quaternion x,y,z,w + joints in robot order."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.exporters import export
from retarget.exporters.model import resolve_model
from tests.conftest import REPO, converted

SAMPLE = REPO / "data" / "samples" / "reach.bvh"


@pytest.fixture(scope="module")
def sample():
    return converted(SAMPLE, "g1", stabilise=False)[1]


def test_round_trip(sample, tmp_path):
    result = export(sample, tmp_path / "reach.csv", "beyondmimic")
    first = result.path.read_text().splitlines()[0].split(",")
    [float(v) for v in first]  # no header: the first line is data
    rows = np.loadtxt(result.path, delimiter=",")  # what csv_to_npz.py does
    assert rows.shape == (sample.n_frames, 7 + len(sample.joint_names))
    assert np.allclose(rows[:, :3], sample.base_position, rtol=1e-11, atol=1e-12)
    assert np.allclose(rows[:, 7:], sample.joint_positions, rtol=1e-11, atol=1e-12)
    # quaternion order x, y, z, w: converting back gives the base rotation; w is column 6
    back = Rotation.from_quat(rows[:, 3:7]).as_matrix()
    assert np.allclose(back, Rotation.from_quat(sample.base_orientation).as_matrix(), atol=1e-10)
    assert np.allclose(rows[:, 6], sample.base_orientation[:, 3], atol=1e-12)
    # the fps is not in the file: the command line says it
    assert any("--input_fps 30" in line for line in result.notes)


def test_joints_in_the_robot_order(sample, tmp_path):
    perm = np.random.default_rng(2).permutation(len(sample.joint_names))
    shuffled = dataclasses.replace(sample, joint_names=[sample.joint_names[i] for i in perm],
                                   joint_positions=sample.joint_positions[:, perm],
                                   joint_velocities=sample.joint_velocities[:, perm])
    a = export(sample, tmp_path / "a.csv", "beyondmimic").path.read_bytes()
    b = export(shuffled, tmp_path / "b.csv", "beyondmimic").path.read_bytes()
    assert a == b
    em = resolve_model(sample)
    assert list(em.joint_names[:6]) == ["left_hip_pitch_joint", "left_hip_roll_joint", "left_hip_yaw_joint",
                                        "left_knee_joint", "left_ankle_pitch_joint", "left_ankle_roll_joint"]
    assert list(em.joint_names[12:15]) == ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"]
