"""Rolling out and costing a reaching task's parameter vectors (the paper's cost, :mod:`retarget.learn.cost`).

Per rollout (the task's T sample times): the multibody ZMP from Pinocchio's RNEA on the floating
base at every sample (the learnt joints' velocities and accelerations are the DMPs' own, analytic;
the base's and the other joints' are those of the task's held motion, :mod:`retarget.learn.motion`),
the effector's final pose by forward kinematics, and the cost terms. World frame, z up, ground
z = 0; ZMP (x, y) in m; quaternions x, y, z, w.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from retarget.learn.cost import (
    acceleration_cost,
    limit_cost,
    orientation_error,
    position_error,
    total,
    trajectory_similarity,
)
from retarget.learn.dmp import Rollout
from stabiliser.support import signed_distance

if TYPE_CHECKING:
    from retarget.learn.task import ReachingTask


@dataclass
class Evaluation:
    """Rollouts of K parameter vectors.

    Attributes:
        terms: unweighted cost terms, each (K,) (only those computed).
        total: (K,) weighted sum.
        zmp: (K, T, 2) multibody ZMP, m; effector_position (K, 3) m, effector_orientation (K, 4) x,y,z,w at T.
        zmp_centre_distance: (K,) mean distance of the ZMP from the polygon centre, m.
        zmp_margin: (K,) smallest signed distance of the ZMP to the polygon border (positive inside), m.
    """

    terms: dict[str, np.ndarray]
    total: np.ndarray
    zmp: np.ndarray
    effector_position: np.ndarray
    effector_orientation: np.ndarray
    zmp_centre_distance: np.ndarray
    zmp_margin: np.ndarray


def ground_zmp(base_rotation: np.ndarray, base_position: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """ZMP (K, T, 2) on z = 0 from ground wrenches (K, T, 6) [f, n] in the base frame at the base
    origin, for base orientations (T, 3, 3) and origins (T, 3) (world)."""
    force = np.einsum("tij,ktj->kti", base_rotation, wrench[..., :3])
    moment = np.einsum("tij,ktj->kti", base_rotation, wrench[..., 3:]) + np.cross(base_position, force)
    return np.stack([-moment[..., 1] / force[..., 2], moment[..., 0] / force[..., 2]], axis=-1)


def _dynamics(task: ReachingTask, roll: Rollout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Base wrenches (K, T, 6) of RNEA, final effector positions (K, 3) and orientations (K, 4) of
    rollouts."""
    k_count, n = roll.positions.shape[0], len(task.times)
    model, data, fid = task.model, task.data, task.frame_id
    held = task.held
    q, v, a = held.q.copy(), held.v.copy(), held.a.copy()
    wrench = np.empty((k_count, n, 6))
    ee_pos = np.empty((k_count, 3))
    ee_quat = np.empty((k_count, 4))
    rnea = pin.rnea
    for k in range(k_count):
        q[:, task.q_index] = roll.positions[k]
        v[:, task.v_index] = roll.velocities[k]
        a[:, task.v_index] = roll.accelerations[k]
        w = wrench[k]
        for t in range(n):
            w[t] = rnea(model, data, q[t], v[t], a[t])[:6]
        pin.forwardKinematics(model, data, q[-1])
        pin.updateFramePlacement(model, data, fid)
        placement = data.oMf[fid]
        ee_pos[k] = placement.translation
        ee_quat[k] = pin.Quaternion(placement.rotation).coeffs()
    return wrench, ee_pos, ee_quat


def evaluate(task: ReachingTask, thetas: np.ndarray, terms: str = "weighted") -> Evaluation:
    """Roll out K parameter vectors (K, P) (or one (P,)) of ``task`` and cost them.

    Args:
        terms: ``"weighted"`` computes only the terms with a non-zero weight (faster: DTW is the
            slow one), ``"all"`` every term.
    """
    thetas = np.atleast_2d(np.asarray(thetas, dtype=float))
    k_count, n = len(thetas), len(task.times)
    roll = task.dmp.integrate(task.times, thetas)                    # (K, T, J)
    wrench, ee_pos, ee_quat = _dynamics(task, roll)
    zmp = ground_zmp(task.held.base_rotation, task.held.base_position, wrench)
    need = {name for name, w in task.weights.as_dict().items() if w != 0.0} if terms == "weighted" else None
    out: dict[str, np.ndarray] = {}
    if need is None or "stab" in need:
        out["stab"] = task.barrier.cost(zmp)
    if need is None or "pos" in need:
        out["pos"] = position_error(ee_pos, task.goal_position)
    if need is None or "ori" in need:
        out["ori"] = orientation_error(ee_quat, task.goal_orientation)
    if need is None or "traj" in need:
        out["traj"] = np.atleast_1d(trajectory_similarity(roll.positions, task.demo_joints))
    if need is None or "acc" in need:
        out["acc"] = acceleration_cost(roll.accelerations)
    if need is None or "limit" in need:
        out["limit"] = limit_cost(roll.positions, roll.velocities, task.lower, task.upper,
                                  task.velocity_limit)
    flat = zmp.reshape(-1, 2)
    margin = signed_distance(flat, task.barrier.polygon).reshape(k_count, n).min(axis=1)
    centre = np.linalg.norm(zmp - task.barrier.centre, axis=-1).mean(axis=1)
    return Evaluation(terms=out, total=total(out, task.weights) * np.ones(k_count), zmp=zmp,
                      effector_position=ee_pos, effector_orientation=ee_quat,
                      zmp_centre_distance=centre, zmp_margin=margin)


def figures(task: ReachingTask, theta: np.ndarray) -> tuple[float, dict[str, Any]]:
    """Cost of one parameter vector (P,) and its figures (all terms), for the learning curve.

    Figures: ``cost``, ``terms`` and ``weighted`` (per term), ``position_error_mm``,
    ``orientation_error_rad``, ``zmp_centre_distance_mm`` (mean over the rollout of the ZMP's distance
    from the support polygon's centre), ``zmp_margin_min_mm`` and ``zmp_inside``.
    """
    ev = evaluate(task, theta, terms="all")
    w = task.weights.as_dict()
    terms = {k: float(v[0]) for k, v in ev.terms.items()}
    info = {
        "cost": float(ev.total[0]),
        "terms": terms,
        "weighted": {k: w[k] * v for k, v in terms.items()},
        "position_error_mm": 1e3 * terms["pos"],
        "orientation_error_rad": terms["ori"],
        "zmp_centre_distance_mm": 1e3 * float(ev.zmp_centre_distance[0]),
        "zmp_margin_min_mm": 1e3 * float(ev.zmp_margin[0]),
        "zmp_inside": bool(ev.zmp_margin[0] > 0),
    }
    return float(ev.total[0]), info
