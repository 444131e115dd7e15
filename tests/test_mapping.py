"""retarget.mapping: decomposition of segment-pair rotations into chain angles."""

import numpy as np
import pytest

from ik.robot import load_robot
from retarget.errors import ProfileError
from retarget.mapping import ChainModel, chain_models, decompose, twist_angle
from retarget.rotations import axis_angle_matrix


def _chains():
    for name in ("talos", "g1"):
        for chain in chain_models(load_robot(name)):
            yield pytest.param(chain, id=f"{name}-{chain.name}")


def _other_branch_inside(chain: ChainModel, rot: np.ndarray, angles: np.ndarray) -> bool:
    """Whether a different angle set inside the limits gives the same rotation."""
    got = decompose(rot[None], chain)[0]
    return not np.allclose(got, angles, atol=1e-8)


@pytest.mark.parametrize("chain", list(_chains()))
def test_random_angles_are_recovered(chain):
    rng = np.random.default_rng(7)
    k = len(chain.axes)
    angles = chain.lower + (chain.upper - chain.lower) * rng.uniform(0.02, 0.98, (200, k))
    rots = chain.rotation(angles)
    exact = 0
    for i in range(len(angles)):
        got = decompose(rots[i:i + 1], chain)[0]
        # the rotation is always reproduced exactly
        assert np.allclose(chain.rotation(got[None])[0], rots[i], atol=1e-8)
        exact += np.allclose(got, angles[i], atol=1e-7)
    if k < 3 or np.all(chain.upper - chain.lower < np.pi):
        # one solution inside the limits: the angles themselves come back
        assert exact == len(angles)
    else:
        # joints with ranges over pi (G1 shoulder, hip) admit two solutions inside the limits
        assert exact >= 0.6 * len(angles)


@pytest.mark.parametrize("chain", list(_chains()))
def test_continuous_trajectory_recovered_exactly(chain):
    k = len(chain.axes)
    t = np.linspace(0.0, 1.0, 300)[:, None]
    mid, half = 0.5 * (chain.lower + chain.upper), 0.45 * (chain.upper - chain.lower)
    angles = mid + half * np.sin(2 * np.pi * t * np.arange(1, k + 1))
    got = decompose(chain.rotation(angles), chain)
    assert np.abs(got - angles).max() < 1e-7


def test_twist_about_axis():
    axis = np.array([0.0, 1.0, 0.0])
    swing = axis_angle_matrix(np.array([1.0, 0.0, 0.0]), np.array([0.3]))
    rot = swing @ axis_angle_matrix(axis, np.array([0.7]))
    assert twist_angle(rot, axis)[0] == pytest.approx(0.7, abs=0.05)
    assert twist_angle(axis_angle_matrix(axis, np.array([-1.2])), axis)[0] == pytest.approx(-1.2)


def test_two_joint_chain_best_fit():
    chain = next(c for c in chain_models(load_robot("talos")) if c.name == "left_ankle")
    # a rotation with a small component about the missing axis still fits the two joints closely
    target = chain.rotation(np.array([[0.3, -0.2]])) @ axis_angle_matrix(np.array([0.0, 0.0, 1.0]), np.array([0.05]))
    got = decompose(target, chain)[0]
    assert got == pytest.approx([0.3, -0.2], abs=0.02)


def test_parallel_axes_rejected(tmp_path):
    import yaml

    from ik.models import bundled_profile

    raw = yaml.safe_load(bundled_profile("talos").read_text())
    raw["chains"]["left_knee"]["joints"] = ["leg_left_4_joint", "leg_left_5_joint"]  # both pitch
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(raw))
    robot = load_robot(profile=path, urdf=load_robot("talos").profile.urdf)
    with pytest.raises(ProfileError, match="left_knee"):
        chain_models(robot)
