"""Small vectorised rotation helpers (rotation matrices (..., 3, 3), unit vectors (..., 3))."""

from __future__ import annotations

import numpy as np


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
    return (v * np.cos(angle) + np.cross(axis, v) * np.sin(angle)
            + axis * (v @ axis)[..., None] * (1.0 - np.cos(angle)))


def angle_about(axis: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Signed angle (...,) of the rotation about unit ``axis`` taking ``a`` towards ``b`` (..., 3)."""
    cross = np.cross(a, b) @ axis
    dot = np.sum(a * b, axis=-1) - (a @ axis) * (b @ axis)
    return np.arctan2(cross, dot)


def swing(a: np.ndarray, b: np.ndarray, fallback_axis: np.ndarray | None = None) -> np.ndarray:
    """The smallest rotation (..., 3, 3) taking unit vectors ``a`` to ``b`` (..., 3).

    For opposite vectors the rotation is pi about ``fallback_axis`` (made perpendicular to ``a``).
    """
    a = unit(np.asarray(a, dtype=float))
    b = unit(np.asarray(b, dtype=float))
    a, b = np.broadcast_arrays(a, b)
    axis = np.cross(a, b)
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
            alt = np.cross(a, np.array([0.0, 0.0, 1.0]))
            alt = np.where(np.linalg.norm(alt, axis=-1, keepdims=True) < 1e-6, np.cross(a, [0.0, 1.0, 0.0]), alt)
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
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def log3(r: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) of rotation matrices (..., 3, 3)."""
    from scipy.spatial.transform import Rotation

    shape = r.shape[:-2]
    return Rotation.from_matrix(r.reshape(-1, 3, 3)).as_rotvec().reshape(shape + (3,))


def wrap_near(angle: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Add multiples of 2 pi to ``angle`` so it is within pi of ``reference``."""
    return reference + np.mod(angle - reference + np.pi, 2.0 * np.pi) - np.pi
