"""A sole in flat contact with the floor: the wrenches it can supply, and where they act.

A sole is a rectangle ``[x0, x1] x [y0, y1]`` in its own frame (x forward, y left, z up along the
sole's normal, origin on the sole plane), metres. Its contact wrench ``w = (f, n)`` is the force (N)
and the moment (N m) the floor applies, at the sole frame's origin, in the sole frame. The floor can
supply ``w`` when it is a non-negative combination of corner forces inside the friction pyramid
inscribed in the Coulomb cone (edges ``(+-mu/sqrt(2), +-mu/sqrt(2), 1)``): the sole's contact
wrench cone (Caron, Pham, Nakamura 2015). Its face form ``R w <= 0`` bounds at once

- the normal force: ``f_z >= 0`` (unilateral);
- the centre of pressure ``(-n_y / f_z, n_x / f_z)``: inside the rectangle;
- the tangential force: inside the pyramid, ``|f_x|, |f_y| <= mu f_z / sqrt(2)``;
- the moment about the normal (twist): what friction over the rectangle can resist.

A centre-of-pressure margin shrinks the rectangle by that much on every side before the cone is
built, so the CoP keeps that distance from the sole's edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stabiliser.wrench_cone import cone_faces, sole_generators

__all__ = ["SoleCone", "centre_of_pressure", "cop_margin", "sole_to_world"]


@dataclass(frozen=True)
class SoleCone:
    """The contact wrench cone of one sole, in the sole's frame.

    Attributes:
        x, y: the rectangle's extent (lo, hi) in the sole frame, m.
        friction: Coulomb coefficient mu assumed (below the real one, for margin).
        cop_margin: distance (m) the centre of pressure keeps from every edge.
        rows: (M, 6) face form, ``rows @ w <= 0`` iff the sole can supply w (unit-norm rows).
    """

    x: tuple[float, float]
    y: tuple[float, float]
    friction: float
    cop_margin: float
    rows: np.ndarray

    @classmethod
    def of_rectangle(cls, x: tuple[float, float], y: tuple[float, float], friction: float,
                     cop_margin: float = 0.0) -> SoleCone:
        """The cone of the rectangle ``x`` x ``y`` (sole frame, m) shrunk by ``cop_margin``.

        Raises:
            ValueError: a margin that leaves no rectangle, or a friction coefficient <= 0.
        """
        (x0, x1), (y0, y1) = (float(x[0]), float(x[1])), (float(y[0]), float(y[1]))
        m = float(cop_margin)
        if not (x1 - x0 > 2 * m and y1 - y0 > 2 * m and m >= 0):
            raise ValueError(f"a CoP margin of {m} m leaves no sole of {x1 - x0:.3f} x {y1 - y0:.3f} m")
        if not friction > 0:
            raise ValueError(f"friction must be > 0, got {friction}")
        corners = np.array([[x0 + m, y0 + m, 0.0], [x1 - m, y0 + m, 0.0], [x1 - m, y1 - m, 0.0],
                            [x0 + m, y1 - m, 0.0]])
        rows = cone_faces(sole_generators(np.eye(3), np.zeros(3), corners, friction))
        return cls((x0, x1), (y0, y1), float(friction), m, rows)

    def violation(self, wrench: np.ndarray) -> np.ndarray:
        """``max(rows @ w) / f_z`` per wrench (..., 6): > 0 outside the cone (per newton of load)."""
        w = np.asarray(wrench, dtype=float)
        return np.max(w @ self.rows.T, axis=-1) / np.maximum(w[..., 2], 1e-6)


def sole_to_world(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """(6, 6) X with ``X @ w`` the wrench [f, n] at the world origin, world frame, of a sole wrench w
    (sole frame, at the sole origin); rotation (3, 3) and translation (3,) place the sole (world)."""
    r, p = np.asarray(rotation, dtype=float), np.asarray(translation, dtype=float)
    skew = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    x = np.zeros((6, 6))
    x[:3, :3] = r
    x[3:, 3:] = r
    x[3:, :3] = skew @ r
    return x


def centre_of_pressure(wrench: np.ndarray) -> np.ndarray:
    """(..., 2) the centre of pressure in the sole frame, m, of sole wrenches (..., 6) (NaN unloaded)."""
    w = np.asarray(wrench, dtype=float)
    fz = np.where(w[..., 2] > 1e-9, w[..., 2], np.nan)
    return np.stack([-w[..., 4] / fz, w[..., 3] / fz], axis=-1)


def cop_margin(wrench: np.ndarray, x: tuple[float, float], y: tuple[float, float]) -> np.ndarray:
    """(...,) the distance (m) of each wrench's centre of pressure inside the rectangle ``x`` x ``y``
    (negative outside; NaN where the sole carries no load)."""
    cop = centre_of_pressure(wrench)
    return np.minimum(np.minimum(cop[..., 0] - x[0], x[1] - cop[..., 0]),
                      np.minimum(cop[..., 1] - y[0], y[1] - cop[..., 1]))
