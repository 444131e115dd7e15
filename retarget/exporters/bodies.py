"""Body (link) poses and velocities of a trajectory, by Pinocchio forward kinematics.

*Bodies* are the model's BODY frames: one per URDF link, the root link (``base_link`` on TALOS,
``pelvis`` on G1) first, in Pinocchio's frame order, the ``universe`` frame and the operational
frames the robot profile adds (soles) excluded. A BODY frame is the URDF link frame.

Everything is in the **world frame** (z up, m): position of the link frame origin, rotation of the
link frame (columns = link axes in world). Velocities are Pinocchio frame velocities in
``LOCAL_WORLD_ALIGNED`` (the velocity of the link frame origin and the link's angular velocity,
both expressed in world axes), evaluated at the generalised velocity ``v_k`` obtained by
**finite differences on the configuration manifold** (:func:`stabiliser.zmp.finite_difference_motion`:
central ``(q_{k+1} ⊖ q_{k-1}) / 2dt`` inside, one-sided at the first and last frame, the same
differences that give the trajectory's ``joint_velocities``). The linear velocity is therefore the
time derivative of the body position, and the angular velocity ω satisfies dR/dt = [ω]× R.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ik.dynamics import finite_difference_motion


@dataclass(frozen=True)
class BodyStates:
    """Body poses and velocities over a trajectory (N frames, B bodies), world frame.

    Attributes:
        names: (B,) body (link) names.
        positions: (N, B, 3) link frame origins, m.
        rotations: (N, B, 3, 3) link frame rotations (world from link).
        linear_velocities: (N, B, 3) origin velocities, world axes, m/s (``None`` if not asked for).
        angular_velocities: (N, B, 3) angular velocities, world axes, rad/s (``None`` if not asked for).
    """

    names: list[str]
    positions: np.ndarray
    rotations: np.ndarray
    linear_velocities: np.ndarray | None = None
    angular_velocities: np.ndarray | None = None


def body_frame_ids(model: pin.Model) -> list[int]:
    """Indices of the model's BODY frames (one per link), in frame order, ``universe`` excluded."""
    return [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY and f.name != "universe"]


def body_states(model: pin.Model, configurations: np.ndarray, fps: float | None = None,
                frame_ids: list[int] | None = None) -> BodyStates:
    """Poses of every body over ``configurations`` (N, nq), and velocities when ``fps`` is given.

    Args:
        model: floating-base Pinocchio model.
        configurations: (N, nq) configurations sampled at ``fps``.
        fps: frames per second; ``None`` skips the velocities (a single frame gives zero velocities).
        frame_ids: frames to report (default :func:`body_frame_ids`).
    """
    qs = np.asarray(configurations, dtype=float)
    ids = body_frame_ids(model) if frame_ids is None else list(frame_ids)
    n, b = len(qs), len(ids)
    data = model.createData()
    positions = np.empty((n, b, 3))
    rotations = np.empty((n, b, 3, 3))
    want_velocity = fps is not None
    if want_velocity:
        v, _ = finite_difference_motion(model, qs, fps)
        linear = np.empty((n, b, 3))
        angular = np.empty((n, b, 3))
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(n):
        if want_velocity:
            pin.forwardKinematics(model, data, qs[k], v[k])
        else:
            pin.forwardKinematics(model, data, qs[k])
        pin.updateFramePlacements(model, data)
        for i, fid in enumerate(ids):
            placement = data.oMf[fid]
            positions[k, i] = placement.translation
            rotations[k, i] = placement.rotation
            if want_velocity:
                motion = pin.getFrameVelocity(model, data, fid, frame)
                linear[k, i] = motion.linear
                angular[k, i] = motion.angular
    names = [model.frames[fid].name for fid in ids]
    if not want_velocity:
        return BodyStates(names, positions, rotations)
    return BodyStates(names, positions, rotations, linear, angular)


def in_root_frame(positions: np.ndarray, root_position: np.ndarray, root_rotation: np.ndarray) -> np.ndarray:
    """Positions (N, B, 3) expressed in the root frame: R_rootᵀ (p − p_root).

    Args:
        positions: (N, B, 3) world positions, m.
        root_position: (N, 3) root (floating base) origin, world, m.
        root_rotation: (N, 3, 3) root rotation (world from root).
    """
    offsets = np.asarray(positions) - np.asarray(root_position)[:, None, :]
    return np.einsum("nji,nbj->nbi", np.asarray(root_rotation), offsets)
