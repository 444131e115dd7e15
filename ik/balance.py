"""Balanced tracking: the two-task IK driven by the LIPM stabiliser, frame by frame, feet fixed.

Per frame k -> k+1 (dt = 1 / fps):

1. kinematics of q_k (:class:`ik.tasks.Configuration`);
2. the stabiliser (:class:`stabiliser.lipm.LipmController`) takes the CoM, its velocity and the
   latest multibody ZMP (frame k-1, central differences) and returns the CoM velocity reference;
3. primary task: CoM velocity (x, y from the stabiliser; z held at the standing height) and both
   soles stationary at their initial placement (6-D each, with error feedback so nothing drifts);
4. secondary task: imitation -- the limited human joint velocities as feedforward plus posture
   feedback towards the limited joint angles, and the base orientation towards its reference;
5. the solver (``qp`` or ``pinv``) returns v; q_{k+1} = pin.integrate(q_k, v dt).

Shapes: joint arrays (N, J) in ``Robot.joint_names`` order; configurations (N, nq).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ik.robot import Robot
from ik.solvers import make_solver
from ik.tasks import BaseOrientationTask, Configuration, FrameTask, PostureTask
from stabiliser.lipm import LipmController, LipmGains
from stabiliser.support import polygon_centre, signed_distance, support_polygon
from stabiliser.zmp import finite_difference_motion, multibody_zmp, zmp_constraint


@dataclass
class BalanceOptions:
    """Gains of the balanced tracking (1/s unless stated).

    Attributes:
        solver: ``"qp"`` or ``"pinv"``.
        lipm: stabiliser gains.
        sole_gain: sole placement error feedback (fraction of fps, so the error halves each frame).
        com_height_gain: feedback holding the CoM height.
        posture_gain: imitation posture feedback.
        base_gain: base orientation feedback (secondary).
        velocity_margin: fraction of the URDF velocity limit the QP may use.
        sole_projection: after each step, one Gauss-Newton correction (minimal-norm, joints kept
            inside their limits) puts the soles back on their placements, removing the
            second-order drift of the velocity integration.
        base_weight: QP weight of the base angular velocity in the imitation objective.
        zmp_margin: the QP keeps the multibody ZMP this far (m) inside the support polygon as a hard
            constraint, linearised per frame (``stabiliser.zmp.zmp_constraint``); 0 disables it.
            The pinv solver has no such constraint (it is the paper's reference form).
    """

    solver: str = "qp"
    lipm: LipmGains = field(default_factory=LipmGains)
    sole_gain: float = 1.0
    com_height_gain: float = 5.0
    posture_gain: float = 10.0
    base_gain: float = 4.0
    velocity_margin: float = 0.95
    base_weight: float = 1.0
    zmp_margin: float = 0.025
    zmp_iterations: int = 4
    sole_projection: bool = True


@dataclass
class BalancedMotion:
    """Result of :func:`track`.

    Attributes:
        configurations: (N, nq); velocities: (N, nv) (finite differences of the configurations).
        com: (N, 3) m; zmp_reference: (N, 2) m; support_polygon: (K, 2) m; centre: (2,) m.
        relaxed_frames: frames at which the QP had to relax the CoM task.
    """

    configurations: np.ndarray
    velocities: np.ndarray
    com: np.ndarray
    zmp_reference: np.ndarray
    support_polygon: np.ndarray
    centre: np.ndarray
    relaxed_frames: int = 0


def sole_polygon(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Support polygon (K, 2) of both soles at configuration q."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    corners = []
    for side, fid in robot.sole_frame_ids.items():
        placement = data.oMf[fid]
        local = robot.profile.soles[side].corners()
        corners.append(local @ placement.rotation.T + placement.translation)
    return support_polygon(corners)


def track(robot: Robot, joint_targets: np.ndarray, joint_velocities: np.ndarray, fps: float,
          base_orientations: np.ndarray | None = None, options: BalanceOptions | None = None,
          q_start: np.ndarray | None = None, progress: Callable[[int], None] | None = None) -> BalancedMotion:
    """Balanced joint trajectory that imitates ``joint_targets`` with both feet fixed.

    Args:
        robot: the robot.
        joint_targets: (N, J) limited joint angles to imitate, rad.
        joint_velocities: (N, J) their velocities, rad/s.
        fps: frame rate, Hz.
        base_orientations: (N, 3, 3) base orientation references (world), or None (keep initial).
        options: gains and solver.
        q_start: (nq,) initial configuration (default: standing).
        progress: called with the number of frames done.
    """
    opts = options or BalanceOptions()
    model = robot.model
    n = joint_targets.shape[0]
    dt = 1.0 / fps
    q = (robot.q_standing if q_start is None else q_start).copy()
    q[robot.idx_q] = joint_targets[0] if q_start is None else q[robot.idx_q]
    config = Configuration(model, q)
    polygon = sole_polygon(robot, q)
    centre = polygon_centre(polygon)
    soles = [FrameTask(fid, config.frame_placement(fid).copy(), gain=opts.sole_gain * fps)
             for fid in robot.sole_frame_ids.values()]
    com_height = float(config.com[2])
    controller = LipmController(centre=centre, com_height=com_height, dt=dt, gains=opts.lipm)
    solver = make_solver(opts.solver)
    rzmp_data = model.createData()

    posture = PostureTask(robot.idx_q, robot.idx_v, joint_targets[0], joint_velocities[0], gain=opts.posture_gain)
    base_task = BaseOrientationTask(
        base_orientations[0] if base_orientations is not None else config.data.oMi[1].rotation.copy(),
        gain=opts.base_gain)
    fixed_base = base_task.target.copy()
    vmax = opts.velocity_margin * robot.velocity_limit
    margin = 1e-3
    weights = np.zeros(model.nv)
    weights[robot.idx_v] = 1.0
    weights[3:6] = opts.base_weight
    weights[0:3] = 1e-3

    qs = np.empty((n, model.nq))
    coms = np.empty((n, 3))
    zmp_ref = np.empty((n, 2))
    qs[0] = q
    coms[0] = config.com
    zmp_ref[0] = centre
    relaxed = 0
    zmp_measured = None
    for k in range(n - 1):
        com = config.com
        com_vel = (coms[k] - coms[k - 1]) * fps if k > 0 else np.zeros(3)
        if k >= 2:
            window = qs[k - 2:k + 1]
            v_fd, a_fd = finite_difference_motion(model, window, fps)
            zmp_measured = multibody_zmp(model, rzmp_data, window[1], v_fd[1], a_fd[1])
        v_com_xy, _ = controller.step(com, com_vel, zmp_measured)
        zmp_ref[k + 1] = controller.zmp_ref
        v_com = np.array([v_com_xy[0], v_com_xy[1], opts.com_height_gain * (com_height - com[2])])

        rows = [config.com_jacobian] + [t.jacobian(config) for t in soles]
        rhs = [v_com] + [t.desired(config) for t in soles]
        a = np.vstack(rows)
        b = np.concatenate(rhs)

        posture.target = joint_targets[k]
        posture.feedforward = joint_velocities[k + 1]
        base_task.target = base_orientations[k + 1] if base_orientations is not None else fixed_base
        v_sec = np.zeros(model.nv)
        v_sec[robot.idx_v] = posture.desired(config)
        v_sec[3:6] = base_task.desired(config)

        qj = config.q[robot.idx_q]
        lower = np.full(model.nv, -np.inf)
        upper = np.full(model.nv, np.inf)
        lower[robot.idx_v] = np.maximum(-vmax, (robot.lower + margin - qj) * fps)
        upper[robot.idx_v] = np.minimum(vmax, (robot.upper - margin - qj) * fps)
        bad = lower > upper
        lower[bad] = upper[bad] = 0.0

        v_prev = pin.difference(model, qs[k - 1], qs[k]) * fps if k > 0 else np.zeros(model.nv)
        use_zmp = opts.solver == "qp" and opts.zmp_margin > 0
        q_now = config.q.copy()
        guess, offset = None, np.zeros(model.nv)
        for _ in range(opts.zmp_iterations if use_zmp else 1):
            if use_zmp:
                g, h = zmp_constraint(model, rzmp_data, q_now, v_prev, dt, polygon, opts.zmp_margin, guess)
                result = solver.solve(a, b, v_sec, lower, upper, weights=weights, com_rows=3, g=g, h=h - g @ offset)
            else:
                result = solver.solve(a, b, v_sec, lower, upper, weights=weights, com_rows=3)
            q = pin.integrate(model, q_now, result.velocity * dt)
            if opts.sole_projection:
                config.update(q)
                q = _project_soles(model, config, soles, robot)
            if not use_zmp:
                break
            # the velocity actually realised (projection included) decides frame k's ZMP
            v_eff = pin.difference(model, q_now, q) * fps
            zmp_k = multibody_zmp(model, rzmp_data, q_now, 0.5 * (v_prev + v_eff), (v_eff - v_prev) * fps)
            if result.relaxed or signed_distance(zmp_k[None], polygon)[0] >= opts.zmp_margin - 1e-3:
                break
            offset = v_eff - result.velocity
            guess = v_eff
        relaxed += int(result.relaxed)
        config.update(q)
        qs[k + 1] = q
        coms[k + 1] = config.com
        if progress is not None:
            progress(k + 2)
    v_all, _ = finite_difference_motion(model, qs, fps)
    return BalancedMotion(qs, v_all, coms, zmp_ref, polygon, centre, relaxed)


def _project_soles(model: pin.Model, config: Configuration, soles: list[FrameTask], robot: Robot) -> np.ndarray:
    """One minimal-norm Gauss-Newton step on the sole placement errors; joints clamped to limits."""
    err = np.concatenate([t.error(config) for t in soles])
    if np.max(np.abs(err)) < 1e-10:
        return config.q
    jac = np.vstack([t.jacobian(config) for t in soles])
    step = -np.linalg.lstsq(jac, err, rcond=None)[0]
    q = pin.integrate(model, config.q, step)
    q[robot.idx_q] = np.clip(q[robot.idx_q], robot.lower, robot.upper)
    return q
