"""stabiliser.sole_contact: a sole's contact wrench cone (face form), its CoP margin, the world map."""

import numpy as np
import pytest

from stabiliser.sole_contact import SoleCone, centre_of_pressure, cop_margin, sole_to_world
from stabiliser.wrench_cone import sole_generators

X, Y, MU = (-0.11, 0.10), (-0.069, 0.069), 0.7


def _random_wrench(rng, corners, mu):
    """A wrench the sole can supply: non-negative corner forces inside the inscribed pyramid."""
    gens = sole_generators(np.eye(3), np.zeros(3), corners, mu)
    return rng.uniform(0, 1, len(gens)) @ gens


def test_wrenches_from_corner_forces_are_inside_and_their_cop_on_the_sole():
    rng = np.random.default_rng(0)
    cone = SoleCone.of_rectangle(X, Y, MU, 0.0)
    corners = np.array([[X[0], Y[0], 0], [X[1], Y[0], 0], [X[1], Y[1], 0], [X[0], Y[1], 0]], dtype=float)
    for _ in range(200):
        w = _random_wrench(rng, corners, MU)
        assert cone.violation(w) <= 1e-9
        assert cop_margin(w, X, Y) >= -1e-12


def test_margin_rejects_a_cop_near_the_edge_and_limits_friction_and_twist():
    cone = SoleCone.of_rectangle(X, Y, MU, 0.01)
    fz = 500.0
    centred = np.array([0, 0, fz, 0, 0, 0.0])
    assert cone.violation(centred) < 0
    near_toe = np.array([0, 0, fz, 0, -fz * (X[1] - 0.005), 0.0])     # CoP 5 mm from the toe edge
    assert cone.violation(near_toe) > 0 and cop_margin(near_toe, X, Y) == pytest.approx(0.005)
    sliding = np.array([MU * fz, 0, fz, 0, 0, 0.0])                    # beyond the inscribed pyramid
    assert cone.violation(sliding) > 0
    twisting = np.array([0, 0, fz, 0, 0, MU * fz * 0.2])              # more twist than 0.2 m of lever
    assert cone.violation(twisting) > 0
    pulling = np.array([0, 0, -fz, 0, 0, 0.0])
    assert cone.violation(pulling) > 0


def test_impossible_margin_is_refused():
    with pytest.raises(ValueError):
        SoleCone.of_rectangle((-0.05, 0.05), (-0.025, 0.025), MU, 0.03)


def test_world_map_moves_force_and_moment():
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])   # yaw 90 deg
    pos = np.array([0.2, 0.1, 0.0])
    w = np.array([10.0, 0.0, 100.0, 0.0, 0.0, 0.0])
    world = sole_to_world(rot, pos) @ w
    assert np.allclose(world[:3], rot @ w[:3])
    assert np.allclose(world[3:], np.cross(pos, rot @ w[:3]))
    assert np.allclose(centre_of_pressure(np.array([0, 0, 100.0, 2.0, -3.0, 0])), [0.03, 0.02])
