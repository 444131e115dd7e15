"""stabiliser.wrench_cone: the face form of the two-feet contact wrench cone is its span form."""

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import nnls

from ik.robot import load_robot
from stabiliser.wrench_cone import cone_faces, feet_wrench_cone, normalised_violation, sole_generators


def _soles(name):
    robot = load_robot(name)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_standing)
    placements, corners = [], []
    for side, fid in robot.sole_frame_ids.items():
        m = data.oMf[fid]
        placements.append((m.rotation.copy(), m.translation.copy()))
        corners.append(robot.profile.soles[side].corners())
    return robot, placements, corners


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_faces_agree_with_generators(name):
    _, placements, corners = _soles(name)
    rows = feet_wrench_cone(placements, corners, 0.7)
    gens = np.vstack([sole_generators(r, t, c, 0.7) for (r, t), c in zip(placements, corners, strict=True)])
    rng = np.random.default_rng(1)
    for _ in range(1500):
        w = rng.normal(size=6) * [100, 100, 300, 60, 60, 25]
        w[2] = abs(w[2]) + 400
        _, residual = nnls(gens.T, w)
        in_span = residual < 1e-6 * np.linalg.norm(w)
        in_faces = np.max(rows @ w) <= 1e-9 * np.linalg.norm(w)
        assert in_span == in_faces


def test_standing_inside_one_foot_tangential_outside():
    robot, placements, corners = _soles("g1")
    rows = feet_wrench_cone(placements, corners, 0.7)
    weight = 9.81 * sum(inertia.mass for inertia in robot.model.inertias)
    centre = np.array([0.0, 0.0, 0.7])
    standing = np.concatenate([[0, 0, weight], np.cross(centre, [0, 0, weight])])
    assert normalised_violation(rows, standing) < 0
    # all the weight over the left sole with a sideways force beyond the inscribed pyramid (0.6 > 0.7/sqrt(2))
    over = placements[0][1] + [0, 0, 0.7]
    f = np.array([0.0, 0.6 * weight, weight])
    w = np.concatenate([f, np.cross(over, f)])
    assert normalised_violation(rows, w) > 0
    # the same beyond-pyramid force forwards, with the weight at the centre
    f = np.array([0.6 * weight, 0.0, weight])
    assert normalised_violation(rows, np.concatenate([f, np.cross(centre, f)])) > 0


def test_degenerate_generators_rejected():
    with pytest.raises(ValueError, match="full-dimensional"):
        cone_faces(np.array([[1.0, 0, 0], [2.0, 0, 0], [0, 1.0, 0]]))
