"""The initial exploration of a reaching task: how far PI^BB's first samples move each DMP parameter.

Parameters are the task's DMP parameter vector (P,) (:meth:`retarget.learn.dmp.Dmp.parameters`:
joint-major, per learnt joint its N weights then its goal). Goals are in rad; a weight's size is
measured by the largest angle (rad) it moves its joint by (:meth:`retarget.learn.dmp.Dmp.weight_sensitivity`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from retarget.errors import OptionError

if TYPE_CHECKING:
    from retarget.learn.task import ReachingTask

#: A basis function explores only where it can move its joint by this fraction of the joint's most
#: effective one.
LIVE_FRACTION = 0.01


def live_bases(sensitivity: np.ndarray) -> np.ndarray:
    """(J, N) True for the basis functions that can move their joint (sensitivity (J, N), rad per unit
    weight)."""
    return sensitivity >= LIVE_FRACTION * sensitivity.max(axis=1, keepdims=True)


def joint_std(task: ReachingTask) -> np.ndarray:
    """(J,) the initial exploration standard deviation of each learnt joint's goal, rad: the first
    ``exploration_std`` for arm joints, the second for the others (torso, head)."""
    arm_std, other_std = task.options.exploration_std
    arms = set(task.robot.profile.groups.get("arms", []))
    return np.array([arm_std if n in arms else other_std for n in task.joint_names])


def initial_covariance(task: ReachingTask, theta: np.ndarray | None = None) -> np.ndarray:
    """(P, P) initial exploration covariance of a task's parameters (see
    :class:`retarget.learn.task.ReachOptions`).

    ``exploration="joint"``: diagonal, the goal of each learnt joint with the standard deviation
    :func:`joint_std` gives it. ``exploration="task"`` (default): the goals of the joints that carry
    the effector explore so that the effector's final pose moves by about ``task_exploration`` (m,
    rad) in every direction: Sigma_goals = (Jw^T Jw + diag(1 / sigma_q^2))^-1, with Jw the effector's
    frame Jacobian (world-aligned; position rows divided by the position scale, rotation rows by the
    rotation scale) at the end of the rollout of ``theta`` (P,) (default the demonstration's
    parameters), and sigma_q the joint-space values of :func:`joint_std` for the directions the pose
    does not see. The other joints' goals are independent with their :func:`joint_std`.
    Weights: independent, each with the standard deviation that moves its joint by
    ``weight_exploration`` times that joint's goal standard deviation; basis functions that cannot
    move their joint (:func:`live_bases`) do not explore.
    """
    opts = task.options
    chain = set(task.effector_chain())
    stds = joint_std(task)
    goal_cov = np.diag(stds**2)
    if opts.exploration == "task":
        on_chain = np.array([n in chain for n in task.joint_names])
        q_end, _ = task.configurations(task.initial_parameters() if theta is None else theta)
        data = task.model.createData()
        jac = pin.computeFrameJacobian(task.model, data, q_end[-1], task.frame_id, pin.LOCAL_WORLD_ALIGNED)
        pos_scale, rot_scale = opts.task_exploration
        jw = np.vstack([jac[:3] / pos_scale, jac[3:] / rot_scale])[:, task.v_index[on_chain]]
        block = np.linalg.inv(jw.T @ jw + np.diag(1.0 / stds[on_chain] ** 2))
        goal_cov[np.ix_(on_chain, on_chain)] = block
    elif opts.exploration != "joint":
        raise OptionError(f"exploration must be task or joint, got {opts.exploration!r}")
    goal_std = np.sqrt(np.diag(goal_cov))
    sens = task.dmp.weight_sensitivity(task.times)                    # (J, N) rad per unit weight
    live = live_bases(sens)
    w_std = np.where(live, opts.weight_exploration * goal_std[:, None] / np.where(live, sens, 1.0), 0.0)
    n_j, n_b = len(task.joint_names), task.dmp.n_basis + 1
    cov = np.zeros((n_j * n_b, n_j * n_b))
    weights = np.zeros((n_j, n_b), dtype=bool)
    weights[:, :-1] = True
    idx_w = np.flatnonzero(weights.ravel())
    cov[idx_w, idx_w] = (w_std**2).ravel()
    goals = np.arange(n_j) * n_b + n_b - 1
    cov[np.ix_(goals, goals)] = goal_cov
    return cov
