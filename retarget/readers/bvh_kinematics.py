"""The poses of a :class:`~retarget.readers.bvh_clip.BvhClip`'s joints over all frames (file axes and unit).

Conventions:

* rotation channels are degrees, applied in the listed order as intrinsic rotations
  (``Zrotation Xrotation Yrotation`` is ``R = Rz Rx Ry``);
* a joint's translation from its parent is its OFFSET, except for the components it has position
  channels for, which replace the offset. The same holds for a root: its position is its position
  channels (its OFFSET only where it has none);
* an End Site is placed at its OFFSET and takes its parent's orientation.
"""

from __future__ import annotations

import numpy as np

from retarget.readers.bvh_clip import POSITION_CHANNELS, ROTATION_CHANNELS, BvhClip


def local_poses(clip: BvhClip) -> tuple[np.ndarray, np.ndarray]:
    """Every joint's pose in its parent's frame, over all frames.

    Returns:
        translations (N, J, 3) in the file unit (position channels replace the offset), and
        rotations (N, J, 3, 3).
    """
    n = clip.n_frames
    nj = len(clip.joints)
    trans = np.empty((n, nj, 3))
    rots = np.empty((n, nj, 3, 3))
    starts = clip.channel_starts()
    groups: dict[str, list[tuple[int, list[int]]]] = {}  # rotation order -> (joint, motion columns)
    for j, joint in enumerate(clip.joints):
        trans[:, j] = joint.offset
        angle_cols = []
        for c, ch in enumerate(joint.channels):
            if ch in POSITION_CHANNELS:
                trans[:, j, POSITION_CHANNELS[ch]] = clip.motion[:, starts[j] + c]
            else:
                angle_cols.append(int(starts[j] + c))
        groups.setdefault(joint.rotation_order, []).append((j, angle_cols))
    for order, members in groups.items():
        # one vectorised product per rotation order, over all its joints and frames
        joints = [j for j, _ in members]
        angles = np.stack([clip.motion[:, cols] for _, cols in members], axis=1)  # (N, G, len(order))
        mats = _euler_matrices(order, angles.reshape(n * len(members), len(order)))
        rots[:, joints] = mats.reshape(n, len(members), 3, 3)
    return trans, rots


def _axis_matrices(axis: str, degrees: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations about the X, Y or Z axis by ``degrees`` (M,)."""
    a = np.radians(degrees)
    with np.errstate(invalid="ignore", over="ignore"):  # absurd angles give NaN, caught by the caller
        c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    i = "XYZ".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    out[:, i, i] = 1.0
    out[:, j, j] = c
    out[:, k, k] = c
    out[:, j, k] = -s
    out[:, k, j] = s
    return out


def _euler_matrices(axes: str, degrees: np.ndarray) -> np.ndarray:
    """(M, 3, 3) products of intrinsic rotations about ``axes`` by ``degrees`` (M, len(axes)):
    ``R = R_axes[0] @ R_axes[1] @ ...`` (the BVH channel order).

    Right-multiplying by a rotation about axis i mixes only columns j, k (``c A_j + s A_k``,
    ``c A_k - s A_j``), so each further factor costs four products instead of a 3x3 matrix
    product (the same sums as the product: the skipped terms are exact zeros).
    """
    if axes:
        out = _axis_matrices(axes[0], degrees[:, 0])
    else:
        out = np.broadcast_to(np.eye(3), (degrees.shape[0], 3, 3)).copy()
    rad = np.radians(degrees)
    with np.errstate(invalid="ignore", over="ignore"):
        cos, sin = np.cos(rad), np.sin(rad)
    for col, axis in enumerate(axes[1:], start=1):
        i = "XYZ".index(axis)
        j, k = (i + 1) % 3, (i + 2) % 3
        c, s = cos[:, col, None], sin[:, col, None]
        a_j, a_k = out[:, :, j].copy(), out[:, :, k]
        with np.errstate(invalid="ignore", over="ignore"):
            out[:, :, j] = a_j * c + a_k * s
            out[:, :, k] = a_j * -s + a_k * c
    return out


def forward_kinematics(clip: BvhClip) -> tuple[np.ndarray, np.ndarray]:
    """Global pose of every joint frame over all frames (file axes and unit).

    Returns:
        positions (N, J, 3): each joint's origin; rotations (N, J, 3, 3): each joint frame's
        orientation in the file world (End Sites take their parent's).

    Joint by joint on contiguous (N, ...) arrays: a constant offset is applied as three column
    products, each rotation channel as a rotation of two columns of the parent's frame (the
    intrinsic product R_parent R_1 R_2 R_3 without building R_1 R_2 R_3), a joint without rotation
    channels takes its parent's frame. Equal to composing :func:`local_poses` to rounding.
    """
    n = clip.n_frames
    motion = clip.motion
    starts = clip.channel_starts()
    positions: list[np.ndarray] = []
    rotations: list[np.ndarray] = []
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))
    with np.errstate(invalid="ignore", over="ignore"):  # absurd values give NaN, caught by the caller
        for j, joint in enumerate(clip.joints):
            offset = np.asarray(joint.offset, dtype=float)
            moved = {POSITION_CHANNELS[ch]: int(starts[j] + c) for c, ch in enumerate(joint.channels)
                     if ch in POSITION_CHANNELS}
            turns = [(ROTATION_CHANNELS[ch], int(starts[j] + c)) for c, ch in enumerate(joint.channels)
                     if ch in ROTATION_CHANNELS]
            p = joint.parent
            r_parent = eye if p < 0 else rotations[p]
            if moved:
                t = np.tile(offset, (n, 1))
                for axis, col in moved.items():
                    t[:, axis] = motion[:, col]
                pos = t.copy() if p < 0 else positions[p] + (r_parent @ t[:, :, None])[..., 0]
            elif p < 0:
                pos = np.tile(offset, (n, 1))
            else:
                pos = positions[p].copy()
                for c in range(3):
                    if offset[c] != 0.0:
                        pos += r_parent[:, :, c] * offset[c]
            if turns:
                rot = np.array(r_parent, dtype=float, copy=True)
                for axis, col in turns:
                    i = "XYZ".index(axis)
                    a, b = (i + 1) % 3, (i + 2) % 3
                    angle = np.radians(motion[:, col])
                    cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
                    col_a, col_b = rot[:, :, a].copy(), rot[:, :, b]
                    rot[:, :, a] = col_a * cos + col_b * sin
                    rot[:, :, b] = col_a * -sin + col_b * cos
            else:
                rot = r_parent
            positions.append(pos)
            rotations.append(rot)
    return np.stack(positions, axis=1), np.stack(rotations, axis=1)


def matrix_quats(r: np.ndarray) -> np.ndarray:
    """Quaternions (M, 4) x, y, z, w of rotation matrices (M, 3, 3), as scipy's
    ``Rotation.from_matrix(r).as_quat()`` gives them (the largest of |x|, |y|, |z|, |w| chosen by
    the largest of the diagonal and the trace, and positive), to rounding, without its per-call
    checks: the matrices must be orthonormal, as forward kinematics makes them."""
    m00, m11, m22 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    trace = m00 + m11 + m22
    choice = np.argmax(np.stack([m00, m11, m22, trace], axis=-1), axis=-1)
    q = np.empty((r.shape[0], 4))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        sel = choice == i
        rs = r[sel]
        q[sel, i] = 1.0 - trace[sel] + 2.0 * rs[:, i, i]
        q[sel, j] = rs[:, j, i] + rs[:, i, j]
        q[sel, k] = rs[:, k, i] + rs[:, i, k]
        q[sel, 3] = rs[:, k, j] - rs[:, j, k]
    sel = choice == 3
    rs = r[sel]
    q[sel, 0] = rs[:, 2, 1] - rs[:, 1, 2]
    q[sel, 1] = rs[:, 0, 2] - rs[:, 2, 0]
    q[sel, 2] = rs[:, 1, 0] - rs[:, 0, 1]
    q[sel, 3] = 1.0 + trace[sel]
    with np.errstate(invalid="ignore", divide="ignore"):
        return q / np.linalg.norm(q, axis=-1, keepdims=True)
