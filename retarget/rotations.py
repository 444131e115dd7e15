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
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    # the four candidate magnitudes; take the largest for accuracy (Shepperd)
    cand = np.stack([1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22, 1 + m00 + m11 + m22], -1)
    best = np.argmax(cand, axis=-1)
    s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(cand, best[..., None], -1)[..., 0], 1e-300))
    d21, d02, d10 = r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]
    s01, s02, s12 = r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1]
    q = np.empty(r.shape[:-2] + (4,))
    options = [
        np.stack([s / 4, s01 / s, s02 / s, d21 / s], -1),
        np.stack([s01 / s, s / 4, s12 / s, d02 / s], -1),
        np.stack([s02 / s, s12 / s, s / 4, d10 / s], -1),
        np.stack([d21 / s, d02 / s, d10 / s, s / 4], -1),
    ]
    for i, opt in enumerate(options):
        q = np.where((best == i)[..., None], opt, q)
    q = np.where(q[..., 3:4] < 0, -q, q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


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
            alt = np.where(np.linalg.norm(alt, axis=-1, keepdims=True) < 1e-6, cross(a, np.array([0.0, 1.0, 0.0])), alt)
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
