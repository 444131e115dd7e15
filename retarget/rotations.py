"""Small vectorised rotation helpers (rotation matrices (..., 3, 3), unit vectors (..., 3))."""

from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product along the last axis (broadcasting); much faster than np.cross on small arrays."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) x, y, z, w (w >= 0) of rotation matrices (..., 3, 3)."""
    r = np.asarray(r, dtype=float)
    shape = r.shape[:-2]
    m = r.reshape(-1, 9)
    m00, m11, m22 = m[:, 0], m[:, 4], m[:, 8]
    # the four candidate magnitudes; take the largest for accuracy (Shepperd)
    cand = np.stack([1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22, 1 + m00 + m11 + m22], -1)
    best = np.argmax(cand, axis=-1)
    s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(cand, best[:, None], -1)[:, 0], 1e-300))
    q = np.empty((m.shape[0], 4))
    # each case on its own rows (the same arithmetic as building all four and selecting)
    for case, (i, j, k, pos, d_sign) in enumerate(((0, 1, 2, (1, 3), (7, 5)), (1, 2, 0, (5, 7), (2, 6)),
                                                   (2, 0, 1, (2, 6), (3, 1)))):
        rows = np.flatnonzero(best == case)
        if rows.size == 0:
            continue
        mm, ss = m[rows], s[rows]
        q[rows, i] = ss / 4
        q[rows, j] = (mm[:, pos[0]] + mm[:, pos[1]]) / ss
        q[rows, k] = _pair_sum(mm, i, k) / ss
        q[rows, 3] = (mm[:, d_sign[0]] - mm[:, d_sign[1]]) / ss
    rows = np.flatnonzero(best == 3)
    if rows.size:
        mm, ss = m[rows], s[rows]
        q[rows, 0] = (mm[:, 7] - mm[:, 5]) / ss
        q[rows, 1] = (mm[:, 2] - mm[:, 6]) / ss
        q[rows, 2] = (mm[:, 3] - mm[:, 1]) / ss
        q[rows, 3] = ss / 4
    q = np.where(q[:, 3:4] < 0, -q, q)
    return (q / np.linalg.norm(q, axis=-1, keepdims=True)).reshape(shape + (4,))


def _pair_sum(m: np.ndarray, a: int, b: int) -> np.ndarray:
    """r[a, b] + r[b, a] with the smaller index first (the order of the s01, s02, s12 sums)."""
    a, b = min(a, b), max(a, b)
    return m[:, 3 * a + b] + m[:, 3 * b + a]


def unit(v: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Normalise vectors along the last axis (zero vectors stay zero)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, eps)


def axis_angle_matrix(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about a fixed unit ``axis`` (3,) by ``angle`` (...,) rad."""
    angle = np.asarray(angle, dtype=float)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s = np.sin(angle)[..., None, None]
    c = np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def rotate_about(axis: np.ndarray, angle: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) about unit ``axis`` (3,) by ``angle`` (...,) (Rodrigues)."""
    angle = np.asarray(angle, dtype=float)[..., None]
    return (v * np.cos(angle) + cross(axis, v) * np.sin(angle)
            + axis * (v @ axis)[..., None] * (1.0 - np.cos(angle)))


def angle_about(axis: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Signed angle (...,) of the rotation about unit ``axis`` taking ``a`` towards ``b`` (..., 3)."""
    sine = cross(a, b) @ axis
    dot = np.sum(a * b, axis=-1) - (a @ axis) * (b @ axis)
    return np.arctan2(sine, dot)


def swing(a: np.ndarray, b: np.ndarray, fallback_axis: np.ndarray | None = None) -> np.ndarray:
    """The smallest rotation (..., 3, 3) taking unit vectors ``a`` to ``b`` (..., 3).

    For opposite vectors the rotation is pi about ``fallback_axis`` (made perpendicular to ``a``).
    """
    a = unit(np.asarray(a, dtype=float))
    b = unit(np.asarray(b, dtype=float))
    a, b = np.broadcast_arrays(a, b)
    axis = cross(a, b)
    s = np.linalg.norm(axis, axis=-1)
    c = np.sum(a * b, axis=-1)
    angle = np.arctan2(s, c)
    degenerate = s < 1e-9
    if np.any(degenerate):
        fb = np.array([1.0, 0.0, 0.0]) if fallback_axis is None else np.asarray(fallback_axis, float)
        fb = np.broadcast_to(fb, a.shape)
        perp = fb - a * np.sum(fb * a, axis=-1, keepdims=True)
        bad = np.linalg.norm(perp, axis=-1) < 1e-6
        if np.any(bad):
            alt = cross(a, np.array([0.0, 0.0, 1.0]))
            alt = np.where(np.linalg.norm(alt, axis=-1, keepdims=True) < 1e-6,
                           cross(a, np.array([0.0, 1.0, 0.0])), alt)
            perp = np.where(bad[..., None], alt, perp)
        axis = np.where(degenerate[..., None], perp, axis)
    axis = unit(axis)
    k = np.zeros(axis.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = axis[..., 2], -axis[..., 1], axis[..., 0]
    sa = np.sin(angle)[..., None, None]
    ca = np.cos(angle)[..., None, None]
    return np.eye(3) + sa * k + (1.0 - ca) * (k @ k)


def frame_from_axes(z: np.ndarray, y_hint: np.ndarray) -> np.ndarray:
    """Right-handed frames (..., 3, 3) with columns x, y, z: z given, y as close to ``y_hint`` as can be."""
    z = unit(z)
    y = unit(y_hint - z * np.sum(y_hint * z, axis=-1, keepdims=True))
    x = cross(y, z)
    return np.stack([x, y, z], axis=-1)


def log3(r: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) of rotation matrices (..., 3, 3)."""
    q = matrix_to_quat(r)
    vec = q[..., :3]
    sin_half = np.linalg.norm(vec, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sin_half, q[..., 3:4])
    scale = np.where(sin_half > 1e-12, angle / np.maximum(sin_half, 1e-300), 2.0)
    return vec * scale


def wrap_near(angle: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Add multiples of 2 pi to ``angle`` so it is within pi of ``reference``."""
    return reference + np.mod(angle - reference + np.pi, 2.0 * np.pi) - np.pi
