"""The reaching cost of the paper (eq. 14-21), term by term, as pure numpy functions.

    C = w_stab C_stab + w_pos C_pos + w_ori C_ori + w_traj C_traj + w_acc C_acc  (+ w_limit C_limit)

C_stab  = (1 / (N + 1)) sum_i f_stab(x_zmp(t_i))                      (dimensionless)
          f_stab(x) = (dist(x_csp) / dist(x) - 1)^2  if x is inside the support polygon and dist(x) > eps,
                      (dist(x_csp) / eps - 1)^2      otherwise (its bound),
          dist = distance to the polygon border (m), x_csp the polygon centre (Chebyshev centre).
C_pos   = ||x_ee(T) - g||                                               (m)
C_ori   = 2 ||log(q(T) q_g^*)||  = the rotation angle between the two   (rad)
C_traj  = DTW(tau, tau_demo) / (N + 1)                                  (rad)
C_acc   = (1 / (N + 1)) sum_i ||tau''(t_i)||^2                          (rad^2 / s^4)

N + 1 is the number of samples of the rollout. ``C_limit`` is not in the paper: this toolkit's
trajectories must stay inside the joint limits, so a rollout pays for leaving them
(:func:`limit_cost`). Points are world-frame ground coordinates (x, y) in m; quaternions x, y, z, w.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from retarget.errors import OptionError
from retarget.learn.dtw import dtw_distance
from stabiliser.support import polygon_centre, signed_distance

TERMS = ("stab", "pos", "ori", "traj", "acc", "limit")


@dataclass(frozen=True)
class CostWeights:
    """The weights of the cost terms (paper: stab 20, pos 20, ori 4, traj 0, acc 0; limit is ours)."""

    stab: float = 20.0
    pos: float = 20.0
    ori: float = 4.0
    traj: float = 0.0
    acc: float = 0.0
    limit: float = 100.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not (np.isfinite(v) and v >= 0):
                raise OptionError(f"cost weight {f.name} must be a finite number >= 0, got {v}")

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def parse(cls, text: str, base: CostWeights | None = None) -> CostWeights:
        """Weights from ``"stab=20,pos=20,ori=4"`` (unnamed terms keep ``base``'s values)."""
        values = (base or cls()).as_dict()
        for item in filter(None, (p.strip() for p in text.split(","))):
            name, sep, value = item.partition("=")
            name = name.strip()
            if not sep or name not in values:
                raise OptionError(f"bad weight {item!r}: use NAME=VALUE with NAME in {', '.join(TERMS)}")
            try:
                values[name] = float(value)
            except ValueError:
                raise OptionError(f"bad weight {item!r}: {value!r} is not a number") from None
        return cls(**values)


# -- stability ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class StabilityBarrier:
    """f_stab for one support polygon (K, 2): its centre (2,), the centre's distance to the border and
    eps (all m)."""

    polygon: np.ndarray
    centre: np.ndarray
    centre_distance: float
    eps: float

    @classmethod
    def of(cls, polygon: np.ndarray, eps: float = 0.01) -> StabilityBarrier:
        polygon = np.asarray(polygon, dtype=float)
        centre = polygon_centre(polygon)
        radius = float(signed_distance(centre[None], polygon)[0])
        if not 0 < eps < radius:
            raise OptionError(f"stability eps must be in (0, {radius:.4f}) m for this polygon, got {eps}")
        return cls(polygon=polygon, centre=centre, centre_distance=radius, eps=float(eps))

    @property
    def bound(self) -> float:
        """The value of f_stab on and beyond the eps boundary."""
        return (self.centre_distance / self.eps - 1.0) ** 2

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """f_stab (...) of ground points (..., 2)."""
        points = np.asarray(points, dtype=float)
        dist = signed_distance(points.reshape(-1, 2), self.polygon).reshape(points.shape[:-1])
        inner = dist > self.eps
        safe = np.where(inner, dist, 1.0)
        return np.where(inner, (self.centre_distance / safe - 1.0) ** 2, self.bound)

    def cost(self, zmp: np.ndarray) -> np.ndarray:
        """C_stab (...) of ZMP trajectories (..., N + 1, 2): the mean of f_stab over time."""
        return self(zmp).mean(axis=-1)


# -- reaching accuracy --------------------------------------------------------------------------------
def position_error(position: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """C_pos (...): ||x_ee(T) - g|| for final effector positions (..., 3), m."""
    return np.linalg.norm(np.asarray(position, dtype=float) - np.asarray(goal, dtype=float), axis=-1)


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of quaternions (..., 4), x, y, z, w."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def quaternion_conjugate(q: np.ndarray) -> np.ndarray:
    """q^* (..., 4), x, y, z, w."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([-q[..., :3], q[..., 3:]], axis=-1)


def quaternion_log(q: np.ndarray) -> np.ndarray:
    """log of unit quaternions (..., 4) -> (..., 3): axis * half angle, on the short side (w >= 0)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., 3:] < 0, -q, q)
    v, w = q[..., :3], q[..., 3]
    norm_v = np.linalg.norm(v, axis=-1)
    half = np.arctan2(norm_v, w)
    factor = np.where(norm_v > 1e-12, half / np.maximum(norm_v, 1e-300), 1.0)
    return v * factor[..., None]


def orientation_error(quaternion: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """C_ori (...): 2 ||log(q(T) q_g^*)|| for final effector orientations (..., 4), rad."""
    return 2.0 * np.linalg.norm(quaternion_log(quaternion_multiply(quaternion, quaternion_conjugate(goal))),
                                axis=-1)


# -- trajectory shape ---------------------------------------------------------------------------------
def trajectory_similarity(trajectory: np.ndarray, demonstration: np.ndarray) -> np.ndarray | float:
    """C_traj (...): DTW(tau, tau_demo) / (N + 1) for joint trajectories (..., N + 1, J) and a demo (S, J)."""
    trajectory = np.asarray(trajectory, dtype=float)
    return dtw_distance(trajectory, demonstration) / trajectory.shape[-2]


def acceleration_cost(accelerations: np.ndarray) -> np.ndarray:
    """C_acc (...): the mean over time of ||tau''||^2 for joint accelerations (..., N + 1, J), rad^2/s^4."""
    return np.sum(np.asarray(accelerations, dtype=float) ** 2, axis=-1).mean(axis=-1)


def limit_cost(positions: np.ndarray, velocities: np.ndarray, lower: np.ndarray, upper: np.ndarray,
               velocity_limit: np.ndarray, per_joint: bool = False) -> np.ndarray:
    """C_limit (...): how far joint trajectories (..., N + 1, J) leave their limits (J,).

    The sum over joints of the largest position excess (rad) plus the largest velocity excess
    relative to the velocity limit (dimensionless); zero inside the limits. ``per_joint``: the
    per-joint values (..., J) instead of their sum.
    """
    positions = np.asarray(positions, dtype=float)
    over = np.maximum(positions - upper, 0.0) + np.maximum(lower - positions, 0.0)
    fast = np.maximum(np.abs(velocities) - velocity_limit, 0.0) / velocity_limit
    each = over.max(axis=-2) + fast.max(axis=-2)
    return each if per_joint else each.sum(axis=-1)


def total(terms: dict[str, np.ndarray], weights: CostWeights) -> np.ndarray:
    """sum_t w_t C_t over the terms present (absent ones count zero)."""
    w = weights.as_dict()
    out = 0.0
    for name, value in terms.items():
        if name in w and w[name] != 0.0:
            out = out + w[name] * np.asarray(value, dtype=float)
    return np.asarray(out, dtype=float)
