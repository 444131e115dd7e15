"""The motion of a reaching task's rollouts: the learnt joints from the DMPs, the rest held.

A rollout of parameters theta (P,) samples the DMPs at the task's times (T,) and puts the learnt
joints into the *held motion*: the configurations (T, nq) of the base and of the joints that are not
learnt, which no rollout changes (feet fixed). Configurations are Pinocchio's [base xyz (world, m),
base quaternion x, y, z, w, joints (rad)]; velocities and accelerations (T, nv) are in the base's
local frame, as Pinocchio expects.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ik.balance import BalanceOptions, track
from ik.dynamics import finite_difference_motion, trajectory_zmp
from retarget.learn.summary import learnt_summary
from retarget.trajectory import Trajectory

if TYPE_CHECKING:
    from retarget.learn.task import ReachingTask


@dataclass
class HeldMotion:
    """The configurations every rollout starts from, with their motion.

    Attributes:
        q: (T, nq) configurations (the learnt joints' entries are replaced by each rollout's).
        v, a: (T, nv) their velocities and accelerations (finite differences on the manifold).
        base_rotation: (T, 3, 3) base orientations (world); base_position: (T, 3) base origins (world, m).
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    base_rotation: np.ndarray
    base_position: np.ndarray

    @classmethod
    def of(cls, model: pin.Model, q: np.ndarray, fps: float) -> HeldMotion:
        """The held motion of configurations q (T, nq) sampled at ``fps`` Hz."""
        v, a = finite_difference_motion(model, q, fps)
        rot = np.array([pin.Quaternion(qk[6], qk[3], qk[4], qk[5]).toRotationMatrix() for qk in q])
        return cls(q=q, v=v, a=a, base_rotation=rot, base_position=q[:, :3].copy())


def initial_held_motion(task: ReachingTask) -> HeldMotion:
    """The held motion ``lower_body`` asks for: ``"balanced"`` (:func:`balanced_motion` of the DMP
    reproduction), ``"initial"`` / ``"final"`` (the demonstration's first / last frame held) or
    ``"demo"`` (the demonstration's frames)."""
    mode = task.options.lower_body
    q = task.demo_configurations.copy()
    if mode == "balanced":
        return balanced_motion(task, q)
    if mode in ("initial", "final"):
        q[:, task.held_index] = q[0 if mode == "initial" else -1, task.held_index]
    return HeldMotion.of(task.model, q, task.fps)


def balanced_motion(task: ReachingTask, q: np.ndarray, theta: np.ndarray | None = None) -> HeldMotion:
    """Configurations q (T, nq) with the base and the joints that are not learnt replaced by the two-task
    IK (:func:`ik.balance.track`) tracking the rollout of theta (P,) (default the DMP reproduction) on
    the learnt joints and the demonstration's other joints, feet fixed, from the demonstration's first
    frame; with their motion."""
    robot, demo_q = task.robot, task.demo_configurations
    roll = task.dmp.integrate(task.times, theta)
    targets = robot.joint_positions(demo_q).copy()
    velocities = np.gradient(targets, task.times, axis=0)
    targets[:, task.columns], velocities[:, task.columns] = roll.positions, roll.velocities
    rot = np.array([pin.Quaternion(qk[6], qk[3], qk[4], qk[5]).toRotationMatrix() for qk in demo_q])
    start = demo_q[0].copy()
    start[robot.idx_q] = targets[0]
    balanced = track(robot, targets, velocities, task.fps, base_orientations=rot, q_start=start,
                     options=BalanceOptions(twist_radius=task.options.twist_radius)).configurations
    q = q.copy()
    q[:, task.held_index] = balanced[:, task.held_index]
    return HeldMotion.of(task.model, q, task.fps)


def rollout_configurations(task: ReachingTask, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Configurations (T, nq) and velocities (T, nv) of the rollout of theta (P,)."""
    roll = task.dmp.integrate(task.times, theta)
    q, v = task.held.q.copy(), task.held.v.copy()
    q[:, task.q_index] = roll.positions
    v[:, task.v_index] = roll.velocities
    return q, v


def rollout_trajectory(task: ReachingTask, theta: np.ndarray,
                       metadata: dict[str, Any] | None = None) -> Trajectory:
    """The rollout of theta (P,) as a standard :class:`Trajectory` at the task's rate: CoM and multibody
    ZMP recomputed, the demonstration's support polygon, ``metadata`` plus its ``summary``
    (:func:`retarget.learn.summary.learnt_summary`)."""
    robot, model = task.robot, task.model
    q, v = rollout_configurations(task, theta)
    data = model.createData()
    com = np.array([pin.centerOfMass(model, data, qk) for qk in q])
    zmp = trajectory_zmp(model, q, task.fps)
    traj = Trajectory(fps=task.fps, robot=robot.name, joint_names=list(robot.joint_names),
                      base_position=q[:, :3].copy(), base_orientation=q[:, 3:7].copy(),
                      joint_positions=robot.joint_positions(q).copy(),
                      joint_velocities=v[:, robot.idx_v].copy(),
                      com=com, zmp=zmp, support_polygon=task.demo.support_polygon.copy(), metadata={})
    traj.metadata = {**(metadata or {}), "summary": learnt_summary(task, traj)}
    return traj
