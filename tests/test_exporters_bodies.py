"""retarget.exporters.bodies: link poses against an independent URDF forward kinematics, velocities against
finite differences of those poses.

The helpers here (:func:`urdf_forward_kinematics`, :func:`smooth_trajectory`) are shared by the
other exporter tests.
"""

import xml.etree.ElementTree as ET
from functools import lru_cache

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.exporters.bodies import body_frame_ids, body_states, in_root_frame
from retarget.exporters.model import configurations, resolve_model
from retarget.trajectory import Trajectory


# -------------------------------------------------------------------------------------------------
# An independent forward kinematics: URDF XML, numpy, scipy only (no Pinocchio).
def _floats(text, default):
    return np.array([float(v) for v in text.split()]) if text else np.array(default, dtype=float)


def _rpy(rpy):
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx  # URDF: fixed-axis roll about x, then pitch about y, then yaw about z


def _homogeneous(rotation, translation):
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = rotation, translation
    return t


@lru_cache(maxsize=4)
def urdf_tree(urdf: str):
    """(root link, [links], {parent: [(joint, type, child, origin 4x4, axis)]}) of a URDF."""
    root = ET.parse(urdf).getroot()
    links = [link.get("name") for link in root.findall("link")]
    children, child_links = {}, set()
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        xyz = _floats(origin.get("xyz") if origin is not None else None, [0, 0, 0])
        rpy = _floats(origin.get("rpy") if origin is not None else None, [0, 0, 0])
        axis_node = joint.find("axis")
        axis = _floats(axis_node.get("xyz") if axis_node is not None else None, [1, 0, 0])
        parent, child = joint.find("parent").get("link"), joint.find("child").get("link")
        if joint.get("type") != "fixed":
            axis = axis / np.linalg.norm(axis)
        children.setdefault(parent, []).append(
            (joint.get("name"), joint.get("type"), child, _homogeneous(_rpy(rpy), xyz), axis))
        child_links.add(child)
    roots = [name for name in links if name not in child_links]
    assert len(roots) == 1
    return roots[0], links, children


def urdf_forward_kinematics(urdf, base_position, base_xyzw, joints: dict) -> dict:
    """World transforms (4x4) of every URDF link for a floating base pose and joint angles by name."""
    root, _, children = urdf_tree(str(urdf))
    poses = {root: _homogeneous(Rotation.from_quat(base_xyzw).as_matrix(), base_position)}
    stack = [root]
    while stack:
        parent = stack.pop()
        for name, kind, child, origin, axis in children.get(parent, []):
            motion = np.eye(4)
            if kind in ("revolute", "continuous"):
                motion[:3, :3] = Rotation.from_rotvec(axis * joints.get(name, 0.0)).as_matrix()
            elif kind == "prismatic":
                motion[:3, 3] = axis * joints.get(name, 0.0)
            poses[child] = poses[parent] @ origin @ motion
            stack.append(child)
    return poses


def independent_body_poses(urdf, traj: Trajectory, names, frames):
    """(len(frames), B, 4, 4) link transforms from :func:`urdf_forward_kinematics`."""
    out = []
    for k in frames:
        joints = dict(zip(traj.joint_names, traj.joint_positions[k], strict=True))
        poses = urdf_forward_kinematics(urdf, traj.base_position[k], traj.base_orientation[k], joints)
        out.append([poses[n] for n in names])
    return np.array(out)


# -------------------------------------------------------------------------------------------------
def smooth_trajectory(robot: str = "g1", n: int = 41, fps: float = 200.0, seed: int = 0) -> Trajectory:
    """Smooth synthetic motion: every joint a sinusoid, the base translating and turning about a tilted
    axis."""
    from ik.robot import load_robot

    rob = load_robot(robot)
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fps
    j = rob.n_joints
    amp, freq, phase = rng.uniform(0.1, 0.4, j), rng.uniform(0.3, 1.2, j), rng.uniform(0, 2 * np.pi, j)
    q0 = rob.q_standing[rob.idx_q]
    joints = q0 + amp * np.sin(2 * np.pi * freq * t[:, None] + phase)
    velocities = amp * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t[:, None] + phase)
    base = rob.q_standing[:3] + np.column_stack([0.4 * t, 0.1 * np.sin(3 * t), 0.05 * np.cos(2 * t)])
    axis = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    orientation = Rotation.from_rotvec(np.outer(0.8 * t + 0.3, axis)).as_quat()
    return Trajectory(fps=fps, robot=robot, joint_names=list(rob.joint_names), base_position=base,
                      base_orientation=orientation, joint_positions=joints, joint_velocities=velocities,
                      com=np.zeros((n, 3)), zmp=np.zeros((n, 2)), support_polygon=np.zeros((4, 2)),
                      metadata={"source": "synthetic"})


def central_difference(x, fps):
    return (x[2:] - x[:-2]) * (fps / 2.0)


def rotation_rate(rotations, fps):
    """World angular velocities (N-2, B, 3) from central differences of rotations (N, B, 3, 3)."""
    rel = rotations[2:] @ np.swapaxes(rotations[:-2], -1, -2)
    return (Rotation.from_matrix(rel.reshape(-1, 3, 3)).as_rotvec().reshape(rel.shape[:-2] + (3,))
            * (fps / 2.0))


# -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_bodies_are_every_urdf_link_root_first(robot):
    em = resolve_model(smooth_trajectory(robot, n=3))
    names = [em.model.frames[i].name for i in body_frame_ids(em.model)]
    root, links, _ = urdf_tree(str(em.urdf))
    assert sorted(names) == sorted(links) and names[0] == root
    assert "universe" not in names and not {"left_sole", "right_sole"} & set(names)


@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_poses_match_independent_urdf_kinematics(robot):
    traj = smooth_trajectory(robot, n=9)
    em = resolve_model(traj)
    states = body_states(em.model, configurations(em, traj))
    assert states.linear_velocities is None
    frames = [0, 4, 8]
    ref = independent_body_poses(em.urdf, traj, states.names, frames)
    assert np.allclose(states.positions[frames], ref[..., :3, 3], atol=1e-9)
    assert np.allclose(states.rotations[frames], ref[..., :3, :3], atol=1e-9)


def test_velocities_match_finite_differences_of_poses():
    traj = smooth_trajectory("g1")
    em = resolve_model(traj)
    s = body_states(em.model, configurations(em, traj), fps=traj.fps)
    n, b = s.positions.shape[:2]
    assert s.linear_velocities.shape == s.angular_velocities.shape == (n, b, 3)
    lin = central_difference(s.positions, traj.fps)
    ang = rotation_rate(s.rotations, traj.fps)
    speed = np.abs(lin).max()
    assert speed > 0.3 and np.abs(ang).max() > 0.5  # the test motion is not trivial
    assert np.allclose(s.linear_velocities[1:-1], lin, atol=2e-3 * speed)
    assert np.allclose(s.angular_velocities[1:-1], ang, atol=2e-3 * np.abs(ang).max())
    # the root link moves with the base: world-axes linear velocity = d/dt base position
    assert np.allclose(s.linear_velocities[1:-1, 0], central_difference(traj.base_position, traj.fps),
                       atol=1e-6)
    # ends: one-sided differences
    assert np.allclose(s.linear_velocities[0], (s.positions[1] - s.positions[0]) * traj.fps,
                       atol=2e-2 * speed)


def test_single_frame_has_zero_velocities():
    traj = smooth_trajectory("g1", n=1)
    em = resolve_model(traj)
    s = body_states(em.model, configurations(em, traj), fps=traj.fps)
    assert s.positions.shape[0] == 1 and not s.linear_velocities.any() and not s.angular_velocities.any()


def test_in_root_frame_inverts_the_root_pose():
    rng = np.random.default_rng(3)
    rot = Rotation.random(5, random_state=4)
    root = rng.normal(size=(5, 3))
    local = rng.normal(size=(5, 7, 3))
    world = root[:, None, :] + np.einsum("nij,nbj->nbi", rot.as_matrix(), local)
    assert np.allclose(in_root_frame(world, root, rot.as_matrix()), local)
