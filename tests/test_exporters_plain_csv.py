"""retarget.exporters.plain_csv: header, round trip of time, base pose (quaternion x,y,z,w) and joints."""

import csv
import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.exporters import export
from tests.conftest import REPO, converted
from tests.test_exporters_bodies import smooth_trajectory

SAMPLE = REPO / "data" / "samples" / "reach.bvh"


@pytest.fixture(scope="module")
def sample():
    return converted(SAMPLE, "g1", stabilise=False)[1]


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_round_trip(sample, tmp_path):
    result = export(sample, tmp_path / "reach.csv", "csv")
    header, values = read(result.path)
    j = len(sample.joint_names)
    assert header == ["time", "base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw",
                      *sample.joint_names, *[f"{n}_torque" for n in sample.joint_names]]
    assert values.shape == (sample.n_frames, 8 + 2 * j)
    assert np.allclose(values[:, 8 + j:], sample.joint_torques, rtol=1e-11, atol=1e-9)
    assert np.allclose(values[:, 0], np.arange(sample.n_frames) / sample.fps, rtol=1e-11, atol=1e-12)
    assert np.allclose(1.0 / np.diff(values[:, 0]), sample.fps, rtol=1e-9)
    assert np.allclose(values[:, 1:4], sample.base_position, rtol=1e-11, atol=1e-12)
    assert np.allclose(values[:, 8:8 + j], sample.joint_positions, rtol=1e-11, atol=1e-12)
    # quaternion order: the four columns read as x, y, z, w give back the base rotation
    rot = Rotation.from_quat(values[:, 4:8]).as_matrix()
    assert np.allclose(rot, Rotation.from_quat(sample.base_orientation).as_matrix(), atol=1e-10)
    assert np.allclose(values[:, 7], sample.base_orientation[:, 3], atol=1e-12)
    # numpy's named reader sees the same columns
    named = np.genfromtxt(result.path, delimiter=",", names=True)
    assert np.allclose(named["base_qw"], sample.base_orientation[:, 3], atol=1e-12)


def test_needs_no_robot_model(tmp_path):
    traj = dataclasses.replace(smooth_trajectory("g1", n=4), robot="unknown_robot")
    result = export(traj, tmp_path / "x.csv", "csv")
    assert result.robot == "unknown_robot" and result.notes == []
    header, values = read(result.path)
    assert header[8:] == traj.joint_names and values.shape == (4, 8 + len(traj.joint_names))
