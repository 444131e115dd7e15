"""Support polygon of a double-support stance: convex hull, centre, signed distance.

All points are 2-D ground-plane coordinates (x, y) in metres, world frame. Polygons are (K, 2)
arrays of vertices in counter-clockwise order.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (K, 2) of points (M, 2), counter-clockwise, collinear points dropped (monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=float)[:, :2], axis=0)
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[np.ndarray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    upper: list[np.ndarray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def support_polygon(sole_corners: list[np.ndarray]) -> np.ndarray:
    """Support polygon (K, 2): the convex hull of the soles' corners (each (4, 3) or (4, 2), world)."""
    return convex_hull(np.concatenate([np.asarray(c)[:, :2] for c in sole_corners]))


def halfplanes(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (K, 2) and offsets (K,) so that inside means normals @ p <= offsets."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    edge = b - a
    normals = np.stack([edge[:, 1], -edge[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.sum(normals * a, axis=1)


def signed_distance(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distance (N,) of points (N, 2) to the polygon boundary: positive inside, negative
    outside (m)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))[:, :2]
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    ab = b - a
    ap = pts[:, None, :] - a[None]
    t = np.clip(np.sum(ap * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    dist = np.min(np.linalg.norm(pts[:, None, :] - closest, axis=-1), axis=1)
    normals, offsets = halfplanes(polygon)
    inside = np.all(pts @ normals.T <= offsets + 1e-12, axis=1)
    return np.where(inside, dist, -dist)


def polygon_centre(polygon: np.ndarray) -> np.ndarray:
    """The point of the polygon furthest from its boundary (Chebyshev centre), (2,) m.

    Where that point is not unique (two feet side by side make a rectangle), the one nearest the
    vertex centroid is returned.
    """
    normals, offsets = halfplanes(polygon)
    # maximise r subject to n_i . c + r <= d_i
    a_ub = np.hstack([normals, np.ones((len(normals), 1))])
    res = linprog(c=[0.0, 0.0, -1.0], A_ub=a_ub, b_ub=offsets, bounds=[(None, None)] * 2 + [(0, None)])
    r_best = float(res.x[2])
    centroid = polygon.mean(axis=0)
    # among centres with r >= r_best (less a hair), minimise the L1 distance to the centroid
    a2 = np.hstack([normals, np.zeros((len(normals), 2))])
    a_abs = np.array([[1, 0, -1, 0], [-1, 0, -1, 0], [0, 1, 0, -1], [0, -1, 0, -1]], dtype=float)
    b_abs = np.array([centroid[0], -centroid[0], centroid[1], -centroid[1]])
    res2 = linprog(c=[0, 0, 1, 1], A_ub=np.vstack([a2, a_abs]),
                   b_ub=np.concatenate([offsets - (r_best - 1e-9), b_abs]),
                   bounds=[(None, None)] * 2 + [(0, None)] * 2)
    return np.asarray(res2.x[:2] if res2.success else res.x[:2], dtype=float)
