"""The warm start of a reaching task: the demonstration's DMPs adapted to the new goal pose.

The DMPs' own generalisation, a new goal with (almost) the same shape, found by regularised least
squares on the parameters that can serve it: first the goals of the learnt joints that carry the
effector; then, where some joint still leaves its limits, those goals together with the weights of
the joints concerned. Residuals (dimensionless):

* the final effector pose error (:func:`pose_residual`: m, and rad times w_ori / w_pos) / 0.01 mm;
* with limits, per joint, the root sum of squares over the samples of its excess over the position
  limits tightened by a further ``warm_start_margin[0]`` (rad) and over the velocity limits scaled by
  ``1 - warm_start_margin[1]`` (relative excess), / 1e-3: below the pose, as an excess that the start
  forces (a joint starting on its limit) must not cost reaching accuracy;
* the change of each goal, and of each weight as the largest angle it moves its joint by
  (:meth:`retarget.learn.dmp.Dmp.weight_sensitivity`), divided by the joint's exploration standard
  deviation (:func:`retarget.learn.exploration.joint_std`): the smallest change in that metric wins,
  so joints with a smaller ``exploration_std`` (torso, head) move less than the arm.

A rollout is affine in the parameters (constant forcing-term scale), so positions and velocities
are a fixed matrix times the change; the Jacobian of the pose is the frame Jacobian at the final
configuration (exact, no finite differences).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from retarget.learn.cost import limit_cost
from retarget.learn.exploration import joint_std, live_bases

if TYPE_CHECKING:
    from retarget.learn.task import ReachingTask

#: Scale of the pose residual (m) and of the limit residual (rad, or fraction of the velocity limit).
POSE_TOLERANCE, LIMIT_TOLERANCE = 1e-5, 1e-3


def _orientation_ratio(task: ReachingTask) -> float:
    """w_ori / w_pos: the weight of a radian of orientation error against a metre of position error."""
    w = task.weights
    return w.ori / w.pos if w.pos > 0 else 1.0


def pose_residual(task: ReachingTask, data: pin.Data, q_final: np.ndarray) -> np.ndarray:
    """(6,) [position error (m); orientation error (rad) x w_ori / w_pos] of the effector at a final
    configuration q_final (nq,) against the task's goal (world); ``data`` is scratch for the kinematics."""
    pin.framesForwardKinematics(task.model, data, q_final)
    m = data.oMf[task.frame_id]
    rotation_error = pin.log3(m.rotation @ task.goal_rotation.T)
    return np.concatenate([m.translation - task.goal_position, _orientation_ratio(task) * rotation_error])


def chain_joints(task: ReachingTask) -> np.ndarray:
    """(C,) indices, among the learnt joints, of those that carry the effector."""
    return np.array([task.joint_names.index(n) for n in task.effector_chain() if n in task.joint_names],
                    dtype=int)


class _GoalProblem:
    """The least-squares problem on the parameters ``idx`` (V,) of theta (P,): variables x (V,), their change.

    ``lower``, ``upper``, ``vmax`` (J,): the limits to keep to (rad, rad/s); ``stds`` (J,) rad;
    ``sens`` (J, N) rad per unit weight; ``limits``: whether the limit residuals count.
    """

    def __init__(self, task: ReachingTask, theta: np.ndarray, idx: np.ndarray, limits: bool,
                 lower: np.ndarray, upper: np.ndarray, vmax: np.ndarray, stds: np.ndarray, sens: np.ndarray):
        self.task, self.limits = task, limits
        self.data = task.model.createData()
        self.ratio = _orientation_ratio(task)
        n_b = task.dmp.n_basis + 1
        base = task.dmp.integrate(task.times, theta)
        n_var = len(idx)
        joint_of = idx // n_b
        is_goal = (idx % n_b) == n_b - 1
        # metric of a unit change of each variable, rad of its joint / the joint's exploration std
        self.unit = np.where(is_goal, 1.0, sens[joint_of, np.where(is_goal, 0, idx % n_b)]) / stds[joint_of]

        # affine rollout: positions(x) = P0 + sum_i x_i dP_i on the joints that have variables
        probes = np.broadcast_to(theta, (n_var, len(theta))).copy()
        probes[np.arange(n_var), idx] += 1.0
        moved = task.dmp.integrate(task.times, probes)
        self.cols = cols = np.unique(np.append(joint_of, chain_joints(task)))
        self.d_pos = moved.positions[..., cols] - base.positions[..., cols]         # (n_var, T, C)
        self.d_vel = moved.velocities[..., cols] - base.velocities[..., cols]
        self.p0, self.v0 = base.positions[:, cols], base.velocities[:, cols]
        self.hi, self.lo, self.vm = upper[cols], lower[cols], vmax[cols]
        self.end_rows = self.d_pos[:, -1, :].T                                   # (C, n_var) final positions
        self.end0 = base.positions[-1].copy()
        self.q_end = task.held.q[-1].copy()

    def final_configuration(self, x: np.ndarray) -> np.ndarray:
        """(nq,) the last configuration of the rollout changed by x."""
        q = self.q_end.copy()
        end = self.end0.copy()
        end[self.cols] += self.end_rows @ x
        q[self.task.q_index] = end
        return q

    def excess(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-sample limit excesses (T, C) and their derivatives (V, T, C) at x."""
        p = self.p0 + np.tensordot(x, self.d_pos, axes=1)
        v = self.v0 + np.tensordot(x, self.d_vel, axes=1)
        hi, lo, vm = self.hi, self.lo, self.vm
        e = np.maximum(p - hi, 0.0) + np.maximum(lo - p, 0.0) + np.maximum(np.abs(v) - vm, 0.0) / vm
        sign_p = (p > hi).astype(float) - (p < lo)
        sign_v = np.where(np.abs(v) > vm, np.sign(v), 0.0) / vm
        return e, self.d_pos * sign_p + self.d_vel * sign_v

    def residual(self, x: np.ndarray) -> np.ndarray:
        q = self.final_configuration(x)
        parts = [pose_residual(self.task, self.data, q) / POSE_TOLERANCE, self.unit * x]
        if self.limits:
            # one residual per joint: the root sum of squares of its excesses over all samples
            parts.append(np.sqrt(np.sum(self.excess(x)[0] ** 2, axis=0)) / LIMIT_TOLERANCE)
        return np.concatenate(parts)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        task, model, data = self.task, self.task.model, self.data
        q = self.final_configuration(x)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        frame_jac = pin.getFrameJacobian(model, data, task.frame_id, pin.LOCAL_WORLD_ALIGNED)
        m = data.oMf[task.frame_id]
        rel = m.rotation @ task.goal_rotation.T
        rot = self.ratio * pin.Jlog3(rel) @ rel.T @ frame_jac[3:]
        full = np.vstack([frame_jac[:3], rot])[:, task.v_index]              # (6, J) per learnt joint
        parts = [full[:, self.cols] @ self.end_rows / POSE_TOLERANCE, np.diag(self.unit)]
        if self.limits:
            e, de = self.excess(x)
            norm = np.sqrt(np.sum(e**2, axis=0))                             # (C,)
            grad = np.einsum("tc,vtc->cv", e, de) / np.where(norm > 0, norm, 1.0)[:, None]
            parts.append(grad / LIMIT_TOLERANCE)
        return np.vstack(parts)


def _solve(task: ReachingTask, theta: np.ndarray, idx: np.ndarray, limits: bool, lower: np.ndarray,
           upper: np.ndarray, vmax: np.ndarray, stds: np.ndarray, sens: np.ndarray) -> np.ndarray:
    """theta (P,) with the parameters ``idx`` changed by the solution of :class:`_GoalProblem`,
    inside the task's parameter bounds."""
    lo_p, hi_p = task.parameter_bounds()
    problem = _GoalProblem(task, theta, idx, limits, lower, upper, vmax, stds, sens)
    fit = least_squares(problem.residual, np.zeros(len(idx)), jac=problem.jacobian,
                        bounds=(lo_p[idx] - theta[idx], hi_p[idx] - theta[idx] + 1e-12),
                        method="trf", xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=100)
    out = theta.copy()
    out[idx] += fit.x
    return out


def adapted_parameters(task: ReachingTask, theta: np.ndarray | None = None,
                       limits: bool = True) -> np.ndarray:
    """(P,) theta adapted so that its rollout ends on the goal pose, inside the joint limits (module
    docstring).

    Args:
        theta: (P,) the start (default the demonstration's parameters).
        limits: also keep the rollout inside the limits (otherwise only the chain goals move).
    """
    opts = task.options
    theta = task.initial_parameters() if theta is None else np.asarray(theta, dtype=float).copy()
    lo_p, hi_p = task.parameter_bounds()
    theta = np.clip(theta, lo_p, hi_p)
    n_b = task.dmp.n_basis + 1
    pos_margin, vel_margin = opts.warm_start_margin
    # the start y0 is not a parameter: where it lies beyond the tightened limits, they give way to it
    lower = np.minimum(task.lower + pos_margin, task.dmp.y0)
    upper = np.maximum(task.upper - pos_margin, task.dmp.y0)
    vmax = np.maximum(task.velocity_limit * (1.0 - vel_margin), np.abs(task.dmp.yd0))
    stds = joint_std(task)
    sens = task.dmp.weight_sensitivity(task.times)                          # (J, N) rad per unit weight
    goals = chain_joints(task) * n_b + n_b - 1
    out = _solve(task, theta, goals, limits, lower, upper, vmax, stds, sens)
    if limits:
        roll = task.dmp.integrate(task.times, out)
        excess = limit_cost(roll.positions, roll.velocities, lower, upper, vmax, per_joint=True)
        bad = np.flatnonzero(excess > 1e-6)
        if len(bad):
            # the goals alone cannot keep these joints inside: let their weights help as well
            live = live_bases(sens)
            weights = np.concatenate([j * n_b + np.flatnonzero(live[j]) for j in bad])
            out = _solve(task, theta, np.concatenate([goals, weights]), limits, lower, upper, vmax, stds,
                         sens)
    return out


def warm_start(task: ReachingTask, rounds: int = 2) -> np.ndarray:
    """(P,) the start of learning: the goal-adapted DMPs (:func:`adapted_parameters`) with a lower
    body that balances them.

    With ``lower_body="balanced"``, each round re-solves the base and legs for the adapted motion
    (:meth:`retarget.learn.task.ReachingTask.balance_lower_body`: a goal far from the demonstration's
    can need the torso to lean, which the demonstration's legs do not compensate) and adapts the goals
    again to the moved base; the other lower-body modes adapt once. The task's held motion is
    changed in place.
    """
    theta = adapted_parameters(task)
    if task.options.lower_body != "balanced":
        return theta
    for _ in range(max(rounds, 0)):
        task.balance_lower_body(theta)
        theta = adapted_parameters(task)
    return theta
