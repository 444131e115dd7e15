"""Contact wrench cone of two fixed feet: the ground wrenches that both soles can supply together.

Each sole is a rectangle in contact with the floor, with Coulomb friction ``mu``. The forces it can
apply are the non-negative combinations of forces at its four corners, each inside the friction
pyramid inscribed in the friction cone (edges ``(+-mu/sqrt(2), +-mu/sqrt(2), 1)`` in the sole frame).
Moved to the world origin, those 16 generators per foot span a polyhedral cone in wrench space
([f, n] at the world origin, world frame, N and N m); the cone of two feet is the sum of both
(Caron, Pham, Nakamura 2015, "Stability of surface contacts for humanoid robots: closed-form
formulae of the contact wrench cone for rectangular support areas", in its span form).

A wrench inside it can be split between the feet with every foot's centre of pressure on its sole
and its tangential force and yaw moment within friction. The bound on the total wrench alone (the
ZMP in the convex hull of the soles, the total tangential force and yaw moment within
``mu f_z``) is looser: it lets a nearly unloaded foot be asked for tangential force it cannot
hold, and the foot slides. The feet are fixed for a whole clip, so the cone is computed once, in
face form ``R w <= 0`` (the form the balance QP takes, like :func:`stabiliser.zmp.halfplane_rows`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull


def sole_generators(rotation: np.ndarray, translation: np.ndarray, corners: np.ndarray,
                    friction: float) -> np.ndarray:
    """Wrench generators (16, 6) of one sole: corner forces on the friction-pyramid edges.

    Args:
        rotation: (3, 3) sole frame orientation (world); z is the sole's normal.
        translation: (3,) sole frame origin (world), m.
        corners: (4, 3) rectangle corners in the sole frame, m.
        friction: Coulomb coefficient mu.

    Returns:
        (16, 6) unit-normal-force generators [f, p x f] at the world origin.
    """
    mu = friction / np.sqrt(2.0)
    edges = np.array([[sx * mu, sy * mu, 1.0] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)])
    points = corners @ rotation.T + translation          # (4, 3) world
    forces = edges @ rotation.T                          # (4, 3) world
    out = []
    for p in points:
        for f in forces:
            out.append(np.concatenate([f, np.cross(p, f)]))
    return np.array(out)


def cone_faces(generators: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    """Face form of the cone spanned by ``generators`` (K, d): rows R (M, d), ``R w <= 0`` inside.

    The cone's faces are the facets through the origin of the convex hull of the origin and the
    generators (scaled to unit length); each row is a unit outward normal. Coplanar facet pieces
    (Qhull triangulates) are merged.

    Raises:
        ValueError: when the generators do not span a full-dimensional cone.
    """
    g = np.asarray(generators, dtype=float)
    g = g / np.linalg.norm(g, axis=1, keepdims=True)
    if np.linalg.matrix_rank(g) < g.shape[1]:
        raise ValueError("the contact generators do not span a full-dimensional cone")
    hull = ConvexHull(np.vstack([np.zeros(g.shape[1]), g]))
    normals, offsets = hull.equations[:, :-1], hull.equations[:, -1]
    through_origin = np.abs(offsets) < 1e-7
    rows = normals[through_origin]
    rows = rows / np.linalg.norm(rows, axis=1, keepdims=True)
    unique: list[np.ndarray] = []
    for r in rows:
        if not any(float(r @ u) > 1.0 - tolerance for u in unique):
            unique.append(r)
    return np.array(unique)


def feet_wrench_cone(placements: list[tuple[np.ndarray, np.ndarray]], corners: list[np.ndarray],
                     friction: float) -> np.ndarray:
    """Face form R (M, 6) of the contact wrench cone of the soles: ``R w <= 0`` iff the ground wrench
    w = [f, n] (world origin, world frame) can be supplied by the soles together.

    Args:
        placements: per sole (rotation (3, 3), translation (3,)) of the sole frame (world).
        corners: per sole (4, 3) rectangle corners in its frame, m.
        friction: Coulomb coefficient mu assumed by the planner (below the real one, for margin).
    """
    gens = np.vstack([sole_generators(r, t, c, friction)
                      for (r, t), c in zip(placements, corners, strict=True)])
    return cone_faces(gens)


def normalised_violation(rows: np.ndarray, wrench: np.ndarray) -> float:
    """``max(R w) / f_z``: positive when the wrench is outside the cone (per newton of normal force)."""
    return float(np.max(rows @ wrench) / max(float(wrench[2]), 1e-6))
