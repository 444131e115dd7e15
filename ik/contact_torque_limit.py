"""The torques of the joints the contacts load (legs), bounded with the soles' wrenches as variables.

A joint on a chain from the base to a sole carries a torque that depends on how the ground wrench is
split between the soles: ``tau_c = [M a + h]_c - J_c^T w`` (``J_c`` the rows of the joint in the soles'
stacked LOCAL Jacobians, ``w`` (6S,) the soles' wrenches, each [f, n] at its sole frame's origin, in
its frame, N and N m). The balance QP therefore bounds them with the wrenches as decision variables.
The base rows of the equations of motion fix the wrenches' total, ``B w = tau_b`` (``B = J[:6]``, (6,
6S); ``tau_b = [M a + h]_b`` the base rows of the inverse dynamics, root joint frame), so the
wrenches are written ``w = B^+ tau_b + N z`` with ``B^+ = B^T (B B^T)^-1`` and ``N = I - B^+ B``
(6S, 6S) the projector onto B's null space (unique, so both engines build the same rows), and ``z``
(6S,) in units of ``wrench_scale`` (the robot's weight, so that z is of the order of v): the QP's
variables become ``x = [v, z]`` and only inequalities are added. The QP weighs z lightly
(``BalanceParameters.internal_wrench_weight``): that keeps it in N's range, where ``s N z`` is the
internal wrench, and prefers the least-norm split where the rows leave a choice.

With the inverse dynamics linearised in v (:func:`stabiliser.zmp.linearised_wrench` asked for the
rows ``[0..5] + joints``: ``tau = S (v + offset) + c``, ``offset`` the linearisation's miss), the rows
are, on x:

* each sole inside its contact wrench cone: ``R (B^+ S_b v + N z) <= -R B^+ (S_b offset + c_b)``;
* each loaded joint's motor torque (rigid-body torque plus its damping and dry friction at the
  frame's central velocity, as :class:`ik.limits.TorqueLimit`) within its bound:
  ``|(S_c' - J_c B^+ S_b) v - J_c N z + k| <= limit``.

What the step realises is judged with the split the trajectory file reports
(:func:`ik.contact_wrenches.least_torque_split`: the least normalised torques inside the cones).

Shapes: v (nv,); the soles S = 2; C loaded joints (velocity indices); J actuated joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ik.contact_wrenches import least_torque_split
from ik.limits import Constraint

__all__ = ["ContactTorqueLimit", "SoleJacobians"]


@dataclass(frozen=True)
class SoleJacobians:
    """One configuration's sole Jacobians and what the limit derives from them.

    Attributes:
        stacked: (nv, 6S) the soles' LOCAL Jacobians, transposed, side by side.
        particular: (6S, 6) B^+ = B^T (B B^T)^-1, the pseudo-inverse of the base rows B = stacked[:6].
        null: (6S, 6S) s (I - B^+ B): the projector onto B's null space (the internal wrenches)
            times the wrench scale s.
        split_joints: (J, 6S) the actuated joints' rows of ``stacked``.
        split_hess: (6S, 6S) the split's Hessian (normalised torques of the actuated joints, plus
            the wrench regularisation).
    """

    stacked: np.ndarray
    particular: np.ndarray
    null: np.ndarray
    split_joints: np.ndarray
    split_hess: np.ndarray


@dataclass(frozen=True)
class ContactTorqueLimit:
    """``|tau_motor,c| <= limit_c`` for the joints the contacts load, and each sole's wrench in its cone.

    Attributes:
        joints: (C,) velocity indices. limits: (C,) N m (the margin applied).
        damping, friction: (C,) the joints' viscous damping (N m s/rad) and dry friction (N m).
        friction_speed: rad/s over which the dry friction's sign is smoothed.
        cone_rows: (M, 6S) the soles' block cone rows the QP keeps (``cone_rows @ w <= 0``).
        split_rows, split_loose: (M', 6S) the split's cones with and without the CoP margin.
        split_idx_v: (J,) the actuated joints' velocity indices; split_scale: (J,) 1 / tau_max^2.
        split_regularisation: the split's weight on the wrenches.
        sole_frames: (S,) the sole frame ids.
        wrench_scale: N (N m) per unit of z.
    """

    joints: np.ndarray
    limits: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    friction_speed: float
    cone_rows: np.ndarray
    split_rows: np.ndarray
    split_loose: np.ndarray
    split_idx_v: np.ndarray
    split_scale: np.ndarray
    split_regularisation: float
    sole_frames: np.ndarray
    wrench_scale: float

    @property
    def extra_variables(self) -> int:
        """How many variables (z) the rows add to v: 6S."""
        return 6 * len(self.sole_frames)

    def jacobians(self, model: pin.Model, data: pin.Data, q: np.ndarray) -> SoleJacobians:
        """The soles' Jacobians at q (nq,) and the split's Hessian (once per frame)."""
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        stacked = np.hstack([pin.getFrameJacobian(model, data, int(f), pin.ReferenceFrame.LOCAL).T
                             for f in self.sole_frames])
        base = stacked[:6]
        particular = base.T @ np.linalg.inv(base @ base.T)
        null = np.eye(base.shape[1]) - particular @ base
        joints = stacked[self.split_idx_v]
        hess = joints.T @ (self.split_scale[:, None] * joints)
        hess[np.diag_indices_from(hess)] += self.split_regularisation
        return SoleJacobians(stacked, particular, self.wrench_scale * null, joints, hess)

    def compute_constraint(self, soles: SoleJacobians, slope: np.ndarray, constant: np.ndarray,
                           offset: np.ndarray, v_prev: np.ndarray,
                           v_guess: np.ndarray | None = None) -> Constraint:
        """The rows on x = [v, z] ((M + 2C), nv + 6S).

        Args:
            soles: :meth:`jacobians` of the frame.
            slope, constant: (6 + C, nv), (6 + C,) the inverse dynamics' base rows then the joints'
                rows, linearised in v (rigid body).
            offset: (nv,) the linearisation's miss. v_prev: (nv,) the velocity into the frame.
            v_guess: (nv,) the linearisation point (default v_prev).
        """
        j = self.joints
        guess = v_prev if v_guess is None else v_guess
        base_slope, base_const = slope[:6], constant[:6] + slope[:6] @ offset
        joint_slope = slope[6:].copy()
        joint_slope[np.arange(len(j)), j] += 0.5 * self.damping
        centre = 0.5 * (v_prev[j] + guess[j])
        joint_const = (constant[6:] + 0.5 * self.damping * v_prev[j]
                       + self.friction * np.tanh(centre / self.friction_speed)) + joint_slope @ offset
        wrench_slope = soles.particular @ base_slope            # (6S, nv): w = this v + N z + w0
        wrench_const = soles.particular @ base_const
        loaded = soles.stacked[j]                               # (C, 6S)
        cone_g = np.hstack([self.cone_rows @ wrench_slope, self.cone_rows @ soles.null])
        cone_h = -self.cone_rows @ wrench_const
        torque_g = np.hstack([joint_slope - loaded @ wrench_slope, -loaded @ soles.null])
        torque_k = joint_const - loaded @ wrench_const
        return Constraint(np.vstack([cone_g, torque_g, -torque_g]),
                          np.concatenate([cone_h, self.limits - torque_k, self.limits + torque_k]))

    def excess(self, soles: SoleJacobians, rigid: np.ndarray, motor: np.ndarray) -> float:
        """``max(|tau_motor,c| / limit_c) - 1`` with the least-torque split of the inverse dynamics
        ``rigid`` (nv,) (base rows, then the joints); ``motor`` (nv,) the same plus the joints' friction."""
        grad = -soles.split_joints.T @ (self.split_scale * rigid[self.split_idx_v])
        # where the soles cannot supply the base wrench at all (the ZMP or friction rows already
        # count that), the loaded joints are judged with the split without the cones
        w, _ = least_torque_split(soles.split_hess, grad, soles.stacked[:6], rigid[:6], self.split_rows,
                                  self.split_loose, closest=False)
        loaded = motor[self.joints] - soles.stacked[self.joints] @ w
        return float(np.max(np.abs(loaded) / self.limits)) - 1.0
