"""Inverse-kinematics tasks. Every task gives an error and a Jacobian at a configuration.

A task asks for ``J v = v_des`` with ``v_des = feedforward - gain * error``: ``v`` is the model's
velocity (nv,) (free-flyer linear and angular velocity in the base frame, then joint rates), the
error lives in the task space, and the gain (1/s) closes the loop so errors do not drift. Every
task has the interface of :class:`Task`: :meth:`~Task.compute_error`, :meth:`~Task.compute_jacobian`
and :meth:`~Task.compute_desired_velocity`.

:class:`Configuration` computes the kinematics once per configuration; tasks read from it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin


class Configuration:
    """A robot configuration with its kinematics computed (frames, joint Jacobians, CoM, J_com).

    Args:
        model: Pinocchio model (free-flyer root).
        q: (nq,) configuration.
    """

    def __init__(self, model: pin.Model, q: np.ndarray, data: pin.Data | None = None):
        self.model = model
        self.data = model.createData() if data is None else data
        self.update(q)

    def update(self, q: np.ndarray) -> None:
        """Take configuration q (nq,) and compute its kinematics."""
        self.q = np.asarray(q, dtype=float).copy()
        pin.computeJointJacobians(self.model, self.data, self.q)
        pin.updateFramePlacements(self.model, self.data)
        self.com_jacobian = pin.jacobianCenterOfMass(self.model, self.data, False).copy()
        self.com = self.data.com[0].copy()

    def frame_placement(self, frame_id: int) -> pin.SE3:
        """The frame's placement in the world (a view into the kinematics: copy it to keep it)."""
        return self.data.oMf[frame_id]

    def frame_jacobian(self, frame_id: int) -> np.ndarray:
        """(6, nv) Jacobian of a frame's spatial velocity in its own (LOCAL) frame."""
        return pin.getFrameJacobian(self.model, self.data, frame_id, pin.ReferenceFrame.LOCAL)


class Task(ABC):
    """An IK task: ``J v = v_des`` in its own task space (m components)."""

    gain: float

    @abstractmethod
    def compute_error(self, c: Configuration) -> np.ndarray:
        """(m,) the task error at configuration c."""

    @abstractmethod
    def compute_jacobian(self, c: Configuration) -> np.ndarray:
        """(m, nv) the Jacobian of the error with respect to v."""

    def compute_desired_velocity(self, c: Configuration) -> np.ndarray:
        """(m,) ``v_des = -gain * error`` (tasks with a feedforward add it)."""
        return -self.gain * self.compute_error(c)


@dataclass
class ComTask(Task):
    """Centre of mass: error = com - target (3,) m; Jacobian J_com (3, nv)."""

    target: np.ndarray
    feedforward: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gain: float = 10.0

    def compute_error(self, c: Configuration) -> np.ndarray:
        return c.com - self.target

    def compute_jacobian(self, c: Configuration) -> np.ndarray:
        return c.com_jacobian

    def compute_desired_velocity(self, c: Configuration) -> np.ndarray:
        return self.feedforward - self.gain * self.compute_error(c)


@dataclass
class FrameTask(Task):
    """A frame held at a placement (a sole on the ground).

    error = log6(target^-1 * current) (6,) [m, rad] in the frame; Jacobian (6, nv) in the frame.
    """

    frame_id: int
    target: pin.SE3
    gain: float = 10.0

    def compute_error(self, c: Configuration) -> np.ndarray:
        return pin.log6(self.target.actInv(c.frame_placement(self.frame_id))).vector

    def compute_jacobian(self, c: Configuration) -> np.ndarray:
        return c.frame_jacobian(self.frame_id)


@dataclass
class PostureTask(Task):
    """Actuated joints follow target angles: error = q_j - target (J,) rad; Jacobian selects them (J, nv)."""

    idx_q: np.ndarray
    idx_v: np.ndarray
    target: np.ndarray
    feedforward: np.ndarray
    gain: float = 10.0

    def compute_error(self, c: Configuration) -> np.ndarray:
        return c.q[self.idx_q] - self.target

    def compute_jacobian(self, c: Configuration) -> np.ndarray:
        jac = np.zeros((len(self.idx_v), c.model.nv))
        jac[np.arange(len(self.idx_v)), self.idx_v] = 1.0
        return jac

    def compute_desired_velocity(self, c: Configuration) -> np.ndarray:
        return self.feedforward - self.gain * self.compute_error(c)


@dataclass
class BaseOrientationTask(Task):
    """Base orientation: error = log3(target^T R_base) (3,) rad in the base frame; Jacobian (3, nv)."""

    target: np.ndarray
    gain: float = 5.0

    def compute_error(self, c: Configuration) -> np.ndarray:
        rot = pin.Quaternion(c.q[6], c.q[3], c.q[4], c.q[5]).toRotationMatrix()
        return pin.log3(self.target.T @ rot)

    def compute_jacobian(self, c: Configuration) -> np.ndarray:
        jac = np.zeros((3, c.model.nv))
        jac[:, 3:6] = np.eye(3)
        return jac
