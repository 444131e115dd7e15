"""Quaternion conventions of the export formats (pure numpy).

The project stores unit quaternions as **x, y, z, w** (Pinocchio's ``coeffs()`` order, scipy's
``as_quat()`` order). Isaac Lab stores them as **w, x, y, z**. A quaternion q and -q are the same
rotation; the exporters choose signs so a time series is continuous (consecutive quaternions have a
non-negative dot product), which is what interpolating loaders (slerp between frames) need.

Shapes: ``(..., 4)`` quaternions, ``(..., 3, 3)`` rotation matrices whose columns are the rotated
frame's axes expressed in the reference frame (``v_ref = R @ v_local``).
"""

from __future__ import annotations

import numpy as np


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Reorder (..., 4) quaternions from x, y, z, w to w, x, y, z."""
    q = np.asarray(q, dtype=float)
    return q[..., [3, 0, 1, 2]]


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """Reorder (..., 4) quaternions from w, x, y, z to x, y, z, w."""
    q = np.asarray(q, dtype=float)
    return q[..., [1, 2, 3, 0]]


def normalised(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions scaled to unit norm (any component order)."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def matrix_from_xyzw(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of (..., 4) quaternions x, y, z, w (normalised first)."""
    x, y, z, w = np.moveaxis(normalised(q), -1, 0)
    r = np.empty(np.shape(x) + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - z * w)
    r[..., 0, 2] = 2 * (x * z + y * w)
    r[..., 1, 0] = 2 * (x * y + z * w)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - x * w)
    r[..., 2, 0] = 2 * (x * z - y * w)
    r[..., 2, 1] = 2 * (y * z + x * w)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def xyzw_from_matrix(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) x, y, z, w of rotation matrices (..., 3, 3), with w >= 0.

    Shepperd's method: the largest of 4w², 4x², 4y², 4z² (read off the trace and the diagonal) is
    taken first, so the division is always by a number >= 1 and the result is accurate everywhere.
    """
    r = np.asarray(r, dtype=float)
    shape = r.shape[:-2]
    m = r.reshape(-1, 3, 3)
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    out = np.empty((m.shape[0], 4))
    case = np.argmax(np.stack([m00 + m11 + m22, m00, m11, m22], axis=-1), axis=-1)

    i = case == 0  # w largest
    s = 2.0 * np.sqrt(np.maximum(1.0 + m00[i] + m11[i] + m22[i], 0.0))
    out[i] = np.stack([(m[i, 2, 1] - m[i, 1, 2]) / s, (m[i, 0, 2] - m[i, 2, 0]) / s,
                       (m[i, 1, 0] - m[i, 0, 1]) / s, 0.25 * s], axis=-1)
    i = case == 1  # x largest
    s = 2.0 * np.sqrt(np.maximum(1.0 + m00[i] - m11[i] - m22[i], 0.0))
    out[i] = np.stack([0.25 * s, (m[i, 0, 1] + m[i, 1, 0]) / s, (m[i, 0, 2] + m[i, 2, 0]) / s,
                       (m[i, 2, 1] - m[i, 1, 2]) / s], axis=-1)
    i = case == 2  # y largest
    s = 2.0 * np.sqrt(np.maximum(1.0 + m11[i] - m00[i] - m22[i], 0.0))
    out[i] = np.stack([(m[i, 0, 1] + m[i, 1, 0]) / s, 0.25 * s, (m[i, 1, 2] + m[i, 2, 1]) / s,
                       (m[i, 0, 2] - m[i, 2, 0]) / s], axis=-1)
    i = case == 3  # z largest
    s = 2.0 * np.sqrt(np.maximum(1.0 + m22[i] - m00[i] - m11[i], 0.0))
    out[i] = np.stack([(m[i, 0, 2] + m[i, 2, 0]) / s, (m[i, 1, 2] + m[i, 2, 1]) / s, 0.25 * s,
                       (m[i, 1, 0] - m[i, 0, 1]) / s], axis=-1)

    out = normalised(out)
    out[out[:, 3] < 0] *= -1.0
    return out.reshape(shape + (4,))


def continuous(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs along ``axis`` (time) so consecutive quaternions have a non-negative dot product.

    The first quaternion of each series keeps its sign; any component order works (the dot
    product does not depend on it). Returns a new array of the same shape.
    """
    q = np.moveaxis(np.asarray(q, dtype=float), axis, 0)
    if q.shape[0] < 2:
        return np.moveaxis(q.copy(), 0, axis)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    steps = np.where(dots < 0.0, -1.0, 1.0)
    signs = np.concatenate([np.ones((1,) + steps.shape[1:]), np.cumprod(steps, axis=0)])
    return np.moveaxis(q * signs[..., None], 0, axis)
