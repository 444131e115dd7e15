"""New :class:`~retarget.readers.bvh_clip.BvhClip` objects: from local joint poses
(:func:`clip_from_poses`), or re-encoded from another clip (:func:`rename_joints`,
:func:`scale_clip`, :func:`rotate_world`, :func:`set_rotation_order`, or :func:`reencode`, which
chains them). A re-encoded clip has the same motion: the same global joint positions, up to the
scale and world rotation asked for.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.readers.bvh_clip import POSITION_CHANNELS, BvhClip, BvhJoint
from retarget.readers.bvh_kinematics import local_poses


def clip_from_poses(
    joints: Sequence[BvhJoint], translations: np.ndarray, rotations: np.ndarray, frame_time: float,
) -> BvhClip:
    """Encode local poses as channel values for the given hierarchy.

    Args:
        joints: the hierarchy (names, parents, offsets, channels). A joint without position channels
            must have its translation equal to its offset (it is not checked). A joint with rotation
            channels needs exactly three, about three different axes.
        translations: (N, J, 3) local translations (file unit).
        rotations: (N, J, 3, 3) local rotation matrices, or (N, J, 4) quaternions x, y, z, w.
        frame_time: seconds per frame.

    Raises:
        ValueError: a joint has 1, 2 or more than 3 rotation channels but a general rotation.
    """
    translations = np.asarray(translations, dtype=float)
    rotations = np.asarray(rotations, dtype=float)
    n = translations.shape[0]
    cols: list[np.ndarray] = []
    for j, joint in enumerate(joints):
        order = joint.rotation_order
        euler = None
        if order:
            if len(order) != 3 or len(set(order)) != 3:
                raise ValueError(f"joint {joint.name!r}: cannot encode a rotation in channels {order!r}")
            r = rotations[:, j]
            rot = Rotation.from_quat(r) if r.shape[-1] == 4 else Rotation.from_matrix(r)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # gimbal lock: angles still exact
                euler = rot.as_euler(order, degrees=True).reshape(n, 3)
        k = 0
        for ch in joint.channels:
            if ch in POSITION_CHANNELS:
                cols.append(translations[:, j, POSITION_CHANNELS[ch]])
            else:
                cols.append(euler[:, k])  # type: ignore[index]
                k += 1
    motion = np.stack(cols, axis=1) if cols else np.zeros((n, 0))
    return BvhClip(tuple(joints), float(frame_time), motion)


def rename_joints(clip: BvhClip, names: Mapping[str, str]) -> BvhClip:
    """A copy with joints renamed (``{old: new}``; unnamed joints keep their names, End Sites follow
    their parent)."""
    out = []
    for joint in clip.joints:
        if joint.end_site:
            parent_name = out[joint.parent].name
            out.append(replace(joint, name=f"{parent_name}_End"))
        else:
            out.append(replace(joint, name=names.get(joint.name, joint.name)))
    new_names = [j.name for j in out if not j.end_site]
    if len(set(new_names)) != len(new_names):
        raise ValueError("renaming makes two joints share a name")
    return BvhClip(tuple(out), clip.frame_time, clip.motion.copy())


def scale_clip(clip: BvhClip, factor: float) -> BvhClip:
    """A copy with every length (offsets and position channels) multiplied by ``factor``."""
    joints = tuple(replace(j, offset=tuple(float(v) * factor for v in j.offset)) for j in clip.joints)
    motion = clip.motion.copy()
    starts = clip.channel_starts()
    for j, joint in enumerate(clip.joints):
        for c, ch in enumerate(joint.channels):
            if ch in POSITION_CHANNELS:
                motion[:, starts[j] + c] *= factor
    return BvhClip(joints, clip.frame_time, motion)


def rotate_world(clip: BvhClip, matrix: np.ndarray) -> BvhClip:
    """A copy expressed in a rotated world: global positions become ``matrix @ p``.

    Only the roots change (their translation and rotation are pre-multiplied), so every joint frame
    keeps its local axes and the joint orientations become ``matrix @ R``. Roots need three position
    channels or none.
    """
    m = np.asarray(matrix, dtype=float)
    trans, rots = local_poses(clip)
    joints = list(clip.joints)
    for j, joint in enumerate(clip.joints):
        if joint.parent >= 0:
            continue
        trans[:, j] = trans[:, j] @ m.T
        rots[:, j] = m @ rots[:, j]
        joints[j] = replace(joint, offset=tuple(float(v) for v in m @ np.asarray(joint.offset)))
        n_pos = sum(ch in POSITION_CHANNELS for ch in joint.channels)
        if n_pos not in (0, 3):
            raise ValueError(f"root {joint.name!r} has {n_pos} position channels; cannot rotate the world")
        if joint.rotation_order == "" and not np.allclose(m, np.eye(3)):
            raise ValueError(f"root {joint.name!r} has no rotation channels; cannot rotate the world")
    return clip_from_poses(joints, trans, rots, clip.frame_time)


def set_rotation_order(clip: BvhClip, order: str, position_first: bool = True) -> BvhClip:
    """A copy whose rotating joints use the rotation channel order ``order`` (e.g. ``"XYZ"``),
    with the rotation values converted so the motion is unchanged."""
    order = order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"rotation order must be a permutation of XYZ, got {order!r}")
    trans, rots = local_poses(clip)
    joints = []
    for joint in clip.joints:
        if not joint.rotation_order:
            joints.append(joint)
            continue
        pos = [c for c in joint.channels if c in POSITION_CHANNELS]
        rot = [f"{a}rotation" for a in order]
        joints.append(replace(joint, channels=tuple(pos + rot if position_first else rot + pos)))
    return clip_from_poses(joints, trans, rots, clip.frame_time)


def reencode(
    clip: BvhClip, *, names: Mapping[str, str] | None = None, rotation_order: str | None = None,
    scale: float = 1.0, world: np.ndarray | None = None,
) -> BvhClip:
    """Rename, rescale, rotate the world and change the rotation order, in that order."""
    out = rename_joints(clip, names) if names else clip
    if scale != 1.0:
        out = scale_clip(out, scale)
    if world is not None:
        out = rotate_world(out, world)
    if rotation_order is not None:
        out = set_rotation_order(out, rotation_order)
    return out
