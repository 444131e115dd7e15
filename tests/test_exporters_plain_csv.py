"""retarget.exporters.plain_csv: header, round trip of time, base pose (quaternion x,y,z,w), joints, torques
and sole contacts."""

import csv
import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.exporters import export
from tests.conftest import DATA, REPO, converted, require
from tests.test_exporters_bodies import smooth_trajectory

SAMPLE = REPO / "data" / "samples" / "reach.bvh"
WALK = DATA / "mocap" / "bandai" / "dataset-1_walk_normal_001.bvh"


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
                      *sample.joint_names, *[f"{n}_torque" for n in sample.joint_names],
                      "left_contact", "right_contact"]
    assert values.shape == (sample.n_frames, 8 + 2 * j + 2)
    assert np.allclose(values[:, 8 + j:8 + 2 * j], sample.joint_torques, rtol=1e-11, atol=1e-9)
    assert np.all(values[:, -2:] == 1.0) and sample.contacts.all()  # fixed feet: both soles down throughout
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


def test_contact_flags_of_a_stepping_trajectory(tmp_path):
    _, walk = converted(require(WALK), "talos", stabilise=False)
    assert walk.contacts is not None and not walk.contacts.all()  # the soles lift
    header, values = read(export(walk, tmp_path / "walk.csv", "csv").path)
    assert header[-2:] == ["left_contact", "right_contact"]
    contacts = values[:, -2:]
    assert set(np.unique(contacts)) <= {0.0, 1.0}
    np.testing.assert_array_equal(contacts.astype(bool), walk.contacts)
    named = np.genfromtxt(tmp_path / "walk.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(named["right_contact"].astype(bool), walk.contacts[:, 1])


def test_without_contacts_the_file_is_as_before(sample, tmp_path):
    old = dataclasses.replace(sample, contacts=None, human_contacts=None, footsteps=None)
    header, values = read(export(old, tmp_path / "old.csv", "csv").path)
    j = len(sample.joint_names)
    assert header[-1] == f"{sample.joint_names[-1]}_torque" and "left_contact" not in header
    assert values.shape == (sample.n_frames, 8 + 2 * j)
    with_contacts = (tmp_path / "new.csv")
    export(sample, with_contacts, "csv")
    _, new_values = read(with_contacts)
    np.testing.assert_array_equal(new_values[:, :-2], values)  # the contact columns are only appended
