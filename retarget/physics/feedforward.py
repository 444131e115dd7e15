"""Feed-forward joint torques of a reference motion: inverse dynamics, contact forces shared by the soles.

For a floating-base robot standing on both soles, the equation of motion is
``M(q) a + h(q, v) = S^T tau + sum_s J_s(q)^T f_s``: Pinocchio's RNEA gives the left side
``rnea(q, v, a)`` (nv,); its first six rows (the floating base) cannot be produced by the joints, so
they must come from the contact wrenches ``f_s`` (6,) of the soles. This module finds the sole
wrenches that produce the base rows (:func:`sole_wrenches`), then the joint torques
``tau = rnea(q, v, a)[6:] - sum_s J_s[:, 6:]^T f_s`` (:func:`feedforward`).

Sole wrenches are expressed in each sole frame (LOCAL: z up, origin on the sole plane), force (N)
then moment about the sole origin (N m). They satisfy, per sole, unilateral contact (f_z >= 0), a
friction pyramid and the centre of pressure inside the sole rectangle; the base rows are matched in
least squares, so a reference motion whose ZMP leaves the support polygon gets the best wrench the
feet can give (and a physics check that shows the consequence), not an impossible one.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from proxsuite import proxqp

from ik.dynamics import finite_difference_motion
from ik.robot import Robot

#: Friction coefficient assumed when sharing the forces (below the simulated one, for margin).
SHARING_FRICTION = 0.6
#: Weight of the wrench regularisation relative to matching the base rows (dimensionless: the
#: moments of the base rows are in N m about the base, its forces in N).
REGULARISATION = 1e-6
#: Length (m) that makes a sole moment cost as much as a force: the sharing prefers moving load
#: between the feet to moving each foot's centre of pressure more than this from its sole origin.
MOMENT_ARM = 0.03


def sole_constraints(x: tuple[float, float], y: tuple[float, float], friction: float) -> np.ndarray:
    """Rows C (9, 6) with ``C f <= 0`` for a sole wrench f = [f_x, f_y, f_z, n_x, n_y, n_z] in its frame.

    Unilateral (f_z >= 0), friction pyramid |f_x|, |f_y| <= mu f_z, and the centre of pressure
    (-n_y / f_z, n_x / f_z) inside the rectangle x, y (m).
    """
    (x0, x1), (y0, y1) = x, y
    mu = friction
    return np.array([
        [0, 0, -1, 0, 0, 0],
        [1, 0, -mu, 0, 0, 0],
        [-1, 0, -mu, 0, 0, 0],
        [0, 1, -mu, 0, 0, 0],
        [0, -1, -mu, 0, 0, 0],
        [0, 0, -x1, 0, -1, 0],   # cop_x <= x1
        [0, 0, x0, 0, 1, 0],     # cop_x >= x0
        [0, 0, -y1, 1, 0, 0],    # cop_y <= y1
        [0, 0, y0, -1, 0, 0],    # cop_y >= y0
    ], dtype=float)


def sole_wrenches(base_rows: np.ndarray, base_jacobians: list[np.ndarray], constraints: list[np.ndarray],
                  regularisation: float = REGULARISATION, moment_arm: float = MOMENT_ARM) -> np.ndarray:
    """Sole wrenches (S, 6) that best produce the floating-base rows of the inverse dynamics.

    Solves ``min ||sum_s G_s^T f_s - b||^2 + eps ||W f||^2`` s.t. ``C_s f_s <= 0`` (proxsuite), where
    ``G_s`` (6, 6) = the base columns of sole s's LOCAL frame Jacobian and W weighs each sole's
    moments by ``1 / moment_arm`` against its forces (so each foot's centre of pressure stays near its
    sole origin where the load can be shared between the feet instead).

    Args:
        base_rows: (6,) ``rnea(q, v, a)[:6]``.
        base_jacobians: S arrays (6, 6), ``J_s[:, :6]``.
        constraints: S arrays (m_s, 6) from :func:`sole_constraints`.
    """
    n = 6 * len(base_jacobians)
    a = np.hstack([g.T for g in base_jacobians])  # (6, n)
    scale = max(1.0, float(np.linalg.norm(base_rows)))
    weights = np.tile(np.r_[np.ones(3), np.full(3, 1.0 / moment_arm)], len(base_jacobians))
    hess = (a.T @ a + regularisation * np.diag(weights**2)) / scale**2
    grad = -a.T @ base_rows / scale**2
    c = np.zeros((sum(len(k) for k in constraints), n))
    row = 0
    for s, k in enumerate(constraints):
        c[row:row + len(k), 6 * s:6 * s + 6] = k
        row += len(k)
    upper = np.zeros(len(c))
    lower = np.full(len(c), -1e20)
    res = proxqp.dense.solve(hess, grad, None, None, c, lower, upper, eps_abs=1e-10, max_iter=2000)
    return res.x.reshape(len(base_jacobians), 6)


def feedforward(robot: Robot, configurations: np.ndarray, fps: float, friction: float = SHARING_FRICTION,
                damping: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint feed-forward torques of a reference trajectory standing on both soles.

    Args:
        robot: the robot (Pinocchio model and profile soles).
        configurations: (N, 7 + J) reference configurations at ``fps``.
        damping: (J,) viscous joint damping the physics model applies (N m s/rad), added as
            ``damping * v_ref`` so the servo need not fight it; None for none.

    Returns:
        tau_ff (N, J) N m, sole wrenches (N, 2, 6) [left, right] in the sole frames, and the
        residual (N, 6) base rows the feet could not produce (zero when the reference ZMP is inside
        the support polygon with a friction margin).
    """
    model = robot.model
    data = model.createData()
    v, a = finite_difference_motion(model, configurations, fps)
    sides = ("left", "right")
    frames = [robot.sole_frame_ids[s] for s in sides]
    soles = robot.profile.soles
    constraints = [sole_constraints(soles[s].x, soles[s].y, friction) for s in sides]
    n = len(configurations)
    tau_ff = np.empty((n, robot.n_joints))
    wrenches = np.empty((n, 2, 6))
    residual = np.empty((n, 6))
    for k in range(n):
        q = configurations[k]
        tau = pin.rnea(model, data, q, v[k], a[k])
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = [pin.getFrameJacobian(model, data, f, pin.LOCAL) for f in frames]
        f = sole_wrenches(tau[:6], [j[:, :6] for j in jac], constraints)
        generalised = sum(j.T @ w for j, w in zip(jac, f, strict=True))
        residual[k] = tau[:6] - generalised[:6]
        tau_ff[k] = (tau - generalised)[robot.idx_v]
        wrenches[k] = f
    if damping is not None:
        tau_ff += damping[None, :] * v[:, robot.idx_v]
    return tau_ff, wrenches, residual
