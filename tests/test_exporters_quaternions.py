"""retarget.exporters.quaternions: x,y,z,w <-> w,x,y,z, matrices, sign continuity (checked against scipy)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.exporters.quaternions import (
    continuous,
    matrix_from_xyzw,
    normalised,
    wxyz_to_xyzw,
    xyzw_from_matrix,
    xyzw_to_wxyz,
)


def random_rotations(n=500, seed=0):
    return Rotation.random(n, random_state=seed)


def test_order_conversions_are_inverse_and_move_w():
    q = np.array([0.1, 0.2, 0.3, 0.9])
    assert np.array_equal(xyzw_to_wxyz(q), [0.9, 0.1, 0.2, 0.3])
    assert np.array_equal(wxyz_to_xyzw(xyzw_to_wxyz(q)), q)
    batch = normalised(np.random.default_rng(1).normal(size=(3, 5, 4)))
    assert np.allclose(wxyz_to_xyzw(xyzw_to_wxyz(batch)), batch)


def test_matrix_from_xyzw_matches_scipy():
    rot = random_rotations()
    assert np.allclose(matrix_from_xyzw(rot.as_quat()), rot.as_matrix(), atol=1e-12)
    # scaled quaternions are normalised first
    assert np.allclose(matrix_from_xyzw(3.0 * rot.as_quat()), rot.as_matrix(), atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 0.5, np.pi - 1e-6, np.pi])
def test_xyzw_from_matrix_every_branch(angle):
    """Identity, small angles and half turns about each axis (every Shepperd branch)."""
    axes = np.vstack([np.eye(3), Rotation.random(20, random_state=2).as_rotvec()])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    rot = Rotation.from_rotvec(axes * angle)
    q = xyzw_from_matrix(rot.as_matrix())
    assert np.all(q[:, 3] >= 0)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert np.allclose(matrix_from_xyzw(q), rot.as_matrix(), atol=1e-9)
    # same rotation as scipy's quaternion, up to sign
    assert np.allclose(np.abs(np.sum(q * rot.as_quat(), axis=1)), 1.0, atol=1e-9)


def test_xyzw_from_matrix_keeps_leading_shape():
    rot = random_rotations(12)
    m = rot.as_matrix().reshape(3, 4, 3, 3)
    assert xyzw_from_matrix(m).shape == (3, 4, 4)


def test_continuous_removes_sign_flips_along_time():
    t = np.linspace(0, 4 * np.pi, 200)
    q = Rotation.from_rotvec(np.outer(t, [0.0, 0.0, 1.0])).as_quat()  # scipy flips to w >= 0 ...
    q = np.stack([q, xyzw_from_matrix(Rotation.from_quat(q).as_matrix())], axis=1)  # (N, 2, 4)
    q[::7] *= -1.0
    fixed = continuous(q, axis=0)
    assert np.all(np.sum(fixed[1:] * fixed[:-1], axis=-1) > 0)
    assert np.allclose(np.abs(fixed), np.abs(q))  # only signs change
    assert np.array_equal(fixed[0], q[0])
    assert continuous(q[:1]).shape == (1, 2, 4)
    assert np.allclose(continuous(np.moveaxis(q, 0, 1), axis=1), np.moveaxis(fixed, 0, 1))
