"""Balanced tracking: the two-task IK driven by the LIPM stabiliser, frame by frame, feet fixed.

Per frame k -> k+1 (dt = 1 / fps):

1. kinematics of q_k (:class:`ik.tasks.Configuration`);
2. the stabiliser (:class:`stabiliser.lipm.LipmController`) takes the CoM, its velocity and the
   latest multibody ZMP (frame k-1, central differences) and returns the CoM velocity reference;
3. primary task: CoM velocity (x, y from the stabiliser; z held at the standing height) and both
   soles stationary at their initial placement (6-D each, with error feedback so nothing drifts);
4. secondary task: imitation -- the limited human joint velocities as feedforward plus posture
   feedback towards the limited joint angles, and the base orientation towards its reference;
5. the solver (``qp`` or ``pinv``) returns v; q_{k+1} = pin.integrate(q_k, v dt). With ``qp`` the
   multibody ZMP of the frame is kept ``zmp_margin`` inside the polygon and the ground wrench inside
   a friction and twist bound: the equality-constrained step is tried first and kept when its
   realised wrench meets both; otherwise the sequential QP linearises the wrench (RNEA
   derivatives) and re-linearises about what was realised; the twist bound with the profile's small
   lever is tried before the lever between the feet; where the imitation asks for more than the feet
   can give, the step coasts (joints keep their rates).

The same step is compiled in ``ik/native/balance_core.cpp`` (``BalanceOptions.engine``); this module
is its reference and the fallback where it is not built.

Shapes: joint arrays (N, J) in ``Robot.joint_names`` order; configurations (N, nq).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ik.dynamics import finite_difference_motion
from ik.robot import Robot
from ik.solvers import damped_solve, make_solver
from ik.tasks import BaseOrientationTask, Configuration, FrameTask, PostureTask
from stabiliser.errors import OptionError
from stabiliser.lipm import LipmController, LipmGains
from stabiliser.support import halfplanes, polygon_centre, support_polygon
from stabiliser.wrench_cone import feet_wrench_cone
from stabiliser.zmp import (
    contact_wrench,
    friction_rows,
    halfplane_rows,
    linearised_wrench,
    multibody_zmp,
    zmp_from_wrench,
    zmp_rows,
)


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
        friction: sole-floor friction coefficient the QP assumes (0 disables the constraint): the
            ground wrench's tangential force stays in the friction pyramid and its vertical moment
            about the polygon centre below ``friction x r x f_z`` (r: half the distance between the
            soles), so the feet can hold the motion without sliding or twisting.
        friction_model: ``"total"`` (the bound above) or ``"feet"`` (the exact contact wrench cone of the
            two soles, :mod:`stabiliser.wrench_cone`; on the real clips it changed the physics check's
            slip by less than its run-to-run spread, so it stays an option).
        twist_radius: the lever (m) the QP first assumes the soles resist a twist with (the vertical
            moment bound ``friction x twist_radius x f_z``, tangential rows as above); frames where
            that cannot be met are solved again with the lever between the feet (``yaw_radius``, half
            the distance between the sole centres). None: the lever between the feet only;
            ``"profile"`` (default): the robot profile's ``balance: twist_radius`` (TALOS 0.01 m; G1
            none: with it the narrow-footed G1's kick became infeasible and diverged). In
            MuJoCo the soles of a robot under joint servos resist twist mostly by their own friction,
            not by the lever between them: with 0.01 m TALOS's foot slip on the kick fell from 13.2
            to 3.3 mm and on CMU 131_01 from 7.1 to 2.2 mm, with the same imitation fidelity.
        load_share: the least fraction of the weight each foot must carry (default 0: off; 0.2 cut the
            physics check's foot slip on the kick from 13 to 11 mm but made the G1 kick infeasible
            and unstable, so it stays an option): the ZMP stays
            within (1 - 2 load_share) of the half-distance between the sole centres, across the feet,
            so neither foot is unloaded and slides (a foot carrying ~2% of the weight slides under
            the tangential force the motion asks for).
        zmp_margin: the QP keeps the multibody ZMP this far (m) inside the support polygon as a hard
            constraint, linearised per frame (``stabiliser.zmp.zmp_constraint``); 0 disables it.
            The pinv solver has no such constraint (it is the paper's reference form).
        engine: ``"auto"`` (the compiled step, ``ik._balance_native``, when it is built and matches
            the installed Pinocchio; else Python), ``"native"`` (the compiled step or an error) or
            ``"python"`` (this module's reference implementation). Both run the same algorithm; the
            tests hold them equal on real clips.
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
    zmp_iterations: int = 8
    friction: float = 0.7
    friction_model: str = "total"
    twist_radius: float | str | None = "profile"
    load_share: float = 0.0
    sole_projection: bool = True
    engine: str = "auto"


@dataclass
class BalancedMotion:
    """Result of :func:`track`.

    Attributes:
        configurations: (N, nq); velocities: (N, nv) (finite differences of the configurations).
        com: (N, 3) m; zmp_reference: (N, 2) m; support_polygon: (K, 2) m; centre: (2,) m.
        relaxed_frames: frames at which the QP had to relax the CoM task (or more).
        margin_shortfalls: frames whose ZMP the sequential QP could not bring inside the margin.
    """

    configurations: np.ndarray
    velocities: np.ndarray
    com: np.ndarray
    zmp_reference: np.ndarray
    support_polygon: np.ndarray
    centre: np.ndarray
    relaxed_frames: int = 0
    margin_shortfalls: int = 0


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


class BalanceTracker:
    """The balanced two-task IK one frame at a time; :func:`track` runs it over a clip.

    Args:
        robot: the robot.
        fps: frame rate, Hz.
        q_start: (nq,) initial configuration, both soles flat on the ground.
        options: gains and solver.
        base_orientation: (3, 3) initial base orientation reference (default: the start's).

    After construction, :attr:`q` is the current configuration; :meth:`step` moves it one frame.
    """

    def __init__(self, robot: Robot, fps: float, q_start: np.ndarray, options: BalanceOptions | None = None,
                 base_orientation: np.ndarray | None = None):
        self.robot = robot
        self.opts = opts = options or BalanceOptions()
        self.fps = fps
        self.dt = 1.0 / fps
        model = self.model = robot.model
        self.config = Configuration(model, q_start)
        self.polygon = sole_polygon(robot, q_start)
        self.centre = polygon_centre(self.polygon)
        self._normals, self._offsets = halfplanes(self.polygon)
        sole_xy = [self.config.frame_placement(fid).translation[:2] for fid in robot.sole_frame_ids.values()]
        self.yaw_radius = 0.5 * float(np.linalg.norm(sole_xy[0] - sole_xy[1]))
        # load sharing: two half-planes across the line between the soles
        self._share_normals = np.zeros((0, 2))
        self._share_offsets = np.zeros(0)
        if opts.load_share > 0:
            across = (sole_xy[0] - sole_xy[1]) / max(2.0 * self.yaw_radius, 1e-9)
            mid = 0.5 * (sole_xy[0] + sole_xy[1])
            reach = (1.0 - 2.0 * opts.load_share) * self.yaw_radius
            self._share_normals = np.stack([across, -across])
            self._share_offsets = np.array([across @ mid + reach, -across @ mid + reach])
        self._friction_rows = None
        if opts.friction > 0 and opts.friction_model == "feet":
            placements, corners = [], []
            for side, fid in robot.sole_frame_ids.items():
                m = self.config.frame_placement(fid)
                placements.append((m.rotation.copy(), m.translation.copy()))
                corners.append(robot.profile.soles[side].corners())
            self._friction_rows = feet_wrench_cone(placements, corners, opts.friction)
        elif opts.friction > 0:
            self._friction_rows = friction_rows(self.centre, opts.friction, self.yaw_radius)
        self._twist_rows = None
        twist = robot.profile.balance.get("twist_radius") if opts.twist_radius == "profile" else opts.twist_radius
        if isinstance(twist, str) or (twist is not None and not twist > 0):
            raise OptionError(f"twist radius must be a positive number of metres, None or 'profile', got {twist!r}")
        if opts.friction > 0 and twist is not None and twist < self.yaw_radius:
            self._twist_rows = friction_rows(self.centre, opts.friction, float(twist))
        self._active_rows = self._friction_rows
        self.soles = [FrameTask(fid, self.config.frame_placement(fid).copy(), gain=opts.sole_gain * fps)
                      for fid in robot.sole_frame_ids.values()]
        self.com_height = float(self.config.com[2])
        self.controller = LipmController(centre=self.centre, com_height=self.com_height, dt=self.dt, gains=opts.lipm)
        self.solver = make_solver(opts.solver)
        self._dyn = model.createData()
        q0 = self.config.q
        self.posture = PostureTask(robot.idx_q, robot.idx_v, q0[robot.idx_q], np.zeros(robot.n_joints),
                                   gain=opts.posture_gain)
        start_rot = self.config.data.oMi[1].rotation.copy()
        self.base_task = BaseOrientationTask(start_rot if base_orientation is None else base_orientation,
                                             gain=opts.base_gain)
        self.vmax = opts.velocity_margin * robot.velocity_limit
        self.weights = np.zeros(model.nv)
        self.weights[robot.idx_v] = 1.0
        self.weights[3:6] = opts.base_weight
        self.weights[0:3] = 1e-3
        self._history = [q0.copy()]          # the last three configurations
        self.com_history = [self.config.com.copy()]
        self._relaxed_frames = 0
        self._margin_shortfalls = 0      # frames whose ZMP margin the sequential QP could not reach
        self._core = _native_core(self, opts.engine)

    @property
    def engine(self) -> str:
        """``"native"`` or ``"python"``: which implementation steps this tracker."""
        return "python" if self._core is None else "native"

    @property
    def q(self) -> np.ndarray:
        return self.config.q if self._core is None else self._core.q

    @property
    def com(self) -> np.ndarray:
        return self.config.com if self._core is None else self._core.com

    @property
    def zmp_ref(self) -> np.ndarray:
        """(2,) the stabiliser's reference ZMP of the latest step, m."""
        return self.controller.zmp_ref if self._core is None else self._core.zmp_ref

    @property
    def history(self) -> list[np.ndarray]:
        """The last (up to three) configurations, oldest first."""
        return self._history if self._core is None else list(self._core.history)

    @property
    def relaxed_frames(self) -> int:
        return self._relaxed_frames if self._core is None else self._core.relaxed_frames

    @property
    def margin_shortfalls(self) -> int:
        return self._margin_shortfalls if self._core is None else self._core.margin_shortfalls

    def step(self, joint_target: np.ndarray, joint_velocity: np.ndarray,
             base_orientation: np.ndarray | None = None) -> np.ndarray:
        """One frame: imitate ``joint_target`` (J,) (posture at the current frame) with feedforward
        ``joint_velocity`` (J,) (towards the next frame), base orientation reference (3, 3) or None.

        Returns:
            (nq,) the next configuration.
        """
        if self._core is not None:
            target = np.asarray(joint_target, dtype=float)
            velocity = np.asarray(joint_velocity, dtype=float)
            if base_orientation is None:
                return self._core.step(target, velocity)
            return self._core.step(target, velocity, np.asarray(base_orientation, dtype=float))
        opts, model, robot, config, fps = self.opts, self.model, self.robot, self.config, self.fps
        hist = self._history
        com = config.com
        com_vel = (com - self.com_history[-2]) * fps if len(self.com_history) > 1 else np.zeros(3)
        zmp_measured = None
        if len(hist) == 3:
            v_fd, a_fd = finite_difference_motion(model, np.array(hist), fps)
            zmp_measured = multibody_zmp(model, self._dyn, hist[1], v_fd[1], a_fd[1])
        v_com_xy, _ = self.controller.step(com, com_vel, zmp_measured)
        v_com = np.array([v_com_xy[0], v_com_xy[1], opts.com_height_gain * (self.com_height - com[2])])
        a = np.vstack([config.com_jacobian] + [t.jacobian(config) for t in self.soles])
        b = np.concatenate([v_com] + [t.desired(config) for t in self.soles])

        self.posture.target = joint_target
        self.posture.feedforward = joint_velocity
        if base_orientation is not None:
            self.base_task.target = base_orientation
        v_sec = np.zeros(model.nv)
        v_sec[robot.idx_v] = self.posture.desired(config)
        v_sec[3:6] = self.base_task.desired(config)

        qj = config.q[robot.idx_q]
        lower = np.full(model.nv, -np.inf)
        upper = np.full(model.nv, np.inf)
        margin = 1e-3
        lower[robot.idx_v] = np.maximum(-self.vmax, (robot.lower + margin - qj) * fps)
        upper[robot.idx_v] = np.minimum(self.vmax, (robot.upper - margin - qj) * fps)
        bad = lower > upper
        lower[bad] = upper[bad] = 0.0

        v_prev = pin.difference(model, hist[-2], hist[-1]) * fps if len(hist) > 1 else np.zeros(model.nv)
        use_zmp = opts.solver == "qp" and opts.zmp_margin > 0
        q_now = config.q.copy()
        # first with the twist bound (vertical moment within what the soles hold by themselves), then,
        # where that cannot be met, with the lever between the feet (half their distance)
        variants = [(self._twist_rows, False), (self._friction_rows, True)] if use_zmp and self._twist_rows is not None \
            else [(self._friction_rows, True)]
        probe = self._probe(a, b, v_sec, lower, upper, q_now, v_prev) if use_zmp else None
        for rows, may_coast in variants:
            self._active_rows = rows
            best = self._frame(a, b, v_sec, lower, upper, q_now, v_prev, use_zmp, may_coast, probe)
            if not use_zmp or (not best[2].relaxed and best[0][0] <= 1e-3 and best[0][1] <= 1e-3):
                break
        _, q, result, actual = best
        if use_zmp and actual < opts.zmp_margin - 1e-3:
            self._margin_shortfalls += 1
        self._relaxed_frames += int(result.relaxed)
        config.update(q)
        hist.append(q.copy())
        self.com_history.append(config.com.copy())
        if len(hist) > 3:
            del hist[0]
            del self.com_history[0]
        return q


    def _probe(self, a, b, v_sec, lower, upper, q_now, v_prev):
        """The step without the ZMP and friction rows, when it is the equality-constrained optimum
        inside the bounds: (SolverResult, q, realised wrench), or None. If its wrench already meets
        the rows they are inactive and the linearisation (RNEA derivatives) is not needed."""
        opts, model, config = self.opts, self.model, self.config
        probe = self.solver.equality_step(a, b, v_sec, lower, upper, self.weights)
        if probe is None:
            return None
        q = pin.integrate(model, q_now, probe.velocity * self.dt)
        if opts.sole_projection:
            config.update(q)
            q = _project_soles(model, config, self.soles, self.robot)
        return probe, q, self._realised_wrench(q_now, q, v_prev)

    def _frame(self, a, b, v_sec, lower, upper, q_now, v_prev, use_zmp, may_coast, probe=None):
        """This frame's step with the active friction rows: the probe (:meth:`_probe`, computed once
        per frame), else the sequential QP, else (``may_coast``) coasting; returns (score, q,
        SolverResult, ZMP margin)."""
        opts, robot = self.opts, self.robot
        if use_zmp and probe is not None:
            result, q, wrench = probe
            actual, slide = self._margins(wrench)
            if actual >= opts.zmp_margin - 1e-3 and slide <= 1e-3:
                self.solver.accept(result.velocity)
                return (0.0, 0.0), q, result, actual
        best = self._sequential_qp(a, b, v_sec, lower, upper, q_now, v_prev, use_zmp)
        if may_coast and use_zmp and (best[2].relaxed or best[0][0] > 1e-3):
            # the imitation asks for more than the feet can give: coast instead (joints keep their
            # current rates, the smallest change of momentum), unless that is no better
            coast = v_sec.copy()
            coast[robot.idx_v] = v_prev[robot.idx_v]
            alt = self._sequential_qp(a, b, coast, lower, upper, q_now, v_prev, use_zmp)
            if (alt[2].relaxed, alt[0]) < (best[2].relaxed, best[0]):
                best = alt
        return best

    def _sequential_qp(self, a, b, v_sec, lower, upper, q_now, v_prev, use_zmp):
        """The QP step with the ZMP and friction rows linearised and re-linearised about what was
        realised (up to ``zmp_iterations`` times); returns the best iterate as
        (score (margin shortfall, friction excess), q, SolverResult, ZMP margin)."""
        opts, model, robot, config, fps, dt = self.opts, self.model, self.robot, self.config, self.fps, self.dt
        guess, offset = None, np.zeros(model.nv)
        margin = opts.zmp_margin
        fr = self._active_rows
        best = None
        for _ in range(opts.zmp_iterations if use_zmp else 1):
            if use_zmp:
                w_lin, w0 = linearised_wrench(model, self._dyn, q_now, v_prev, dt, guess)
                rows = np.vstack([zmp_rows(self.polygon, margin),
                                  halfplane_rows(self._share_normals, self._share_offsets)])
                g, h = rows @ w_lin, -rows @ w0 - rows @ w_lin @ offset
                g2 = h2 = None
                if fr is not None:
                    g2, h2 = fr @ w_lin, -fr @ w0 - fr @ w_lin @ offset
                result = self.solver.solve(a, b, v_sec, lower, upper, weights=self.weights, com_rows=3, g=g, h=h,
                                           g2=g2, h2=h2)
            else:
                result = self.solver.solve(a, b, v_sec, lower, upper, weights=self.weights, com_rows=3)
            q = pin.integrate(model, q_now, result.velocity * dt)
            if opts.sole_projection:
                config.update(q)
                q = _project_soles(model, config, self.soles, robot)
            if not use_zmp:
                return (0.0, 0.0), q, result, np.inf
            v_eff = pin.difference(model, q_now, q) * fps
            actual, slide = self._realised(q_now, q, v_prev)
            score = (max(opts.zmp_margin - actual, 0.0), max(slide, 0.0))
            if best is None or score < best[0]:
                best = (score, q, result, actual)
            if result.relaxed or (actual >= opts.zmp_margin - 1e-3 and slide <= 1e-3):
                break
            # sequential QP: re-linearise about what was realised, and tighten the margin by what
            # the linearisation missed (fast motion makes the velocity terms strongly nonlinear)
            offset = v_eff - result.velocity
            guess = 0.5 * (v_eff + (guess if guess is not None else v_prev))
            if actual < opts.zmp_margin:
                margin = min(margin + (opts.zmp_margin - actual), 0.5 * float(np.max(self._offsets)))
        return best

    def _realised(self, q_now: np.ndarray, q: np.ndarray, v_prev: np.ndarray) -> tuple[float, float]:
        """(ZMP margin m, friction excess per newton) of the step q_now -> q actually realised
        (projection included), against the active friction rows (:meth:`_realised_wrench`)."""
        return self._margins(self._realised_wrench(q_now, q, v_prev))

    def _realised_wrench(self, q_now: np.ndarray, q: np.ndarray, v_prev: np.ndarray) -> np.ndarray:
        """The ground wrench (6,) of this frame for the step q_now -> q, from the finite differences
        the reported ZMP uses."""
        v_eff = pin.difference(self.model, q_now, q) * self.fps
        return contact_wrench(self.model, self._dyn, q_now, 0.5 * (v_prev + v_eff), (v_eff - v_prev) * self.fps)

    def _margins(self, wrench: np.ndarray) -> tuple[float, float]:
        """(ZMP margin m, friction excess per newton) of a wrench. Inside a convex polygon the distance
        to the boundary is the smallest half-plane distance; a load-sharing shortfall counts like a
        margin shortfall."""
        opts, fr = self.opts, self._active_rows
        zmp_k = zmp_from_wrench(wrench)
        actual = float(np.min(self._offsets - self._normals @ zmp_k))
        if len(self._share_offsets):
            actual = min(actual, opts.zmp_margin + float(np.min(self._share_offsets - self._share_normals @ zmp_k)))
        slide = float(np.max(fr @ wrench) / max(wrench[2], 1e-6)) if fr is not None else 0.0
        return actual, slide

    def run(self, joint_targets: np.ndarray, joint_velocities: np.ndarray, base_orientations: np.ndarray | None = None,
            progress: Callable[[int], None] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step through a block of frames as :func:`track` does: frame k+1 from ``joint_targets[k]``,
        ``joint_velocities[k + 1]`` and ``base_orientations[k + 1]``; row 0 is the current state.

        Args:
            joint_targets, joint_velocities: (n, J) rad, rad/s. base_orientations: (n, 3, 3) or None.
            progress: called with the number of frames done (blocks of 256 frames on the native engine).

        Returns:
            configurations (n, nq), CoM (n, 3) m, reference ZMP (n, 2) m.
        """
        n = len(joint_targets)
        qs = np.empty((n, self.model.nq))
        coms = np.empty((n, 3))
        zmp_ref = np.empty((n, 2))
        qs[0], coms[0], zmp_ref[0] = self.q, self.com, self.zmp_ref
        if self._core is not None:
            targets = np.ascontiguousarray(joint_targets, dtype=float)
            velocities = np.ascontiguousarray(joint_velocities, dtype=float)
            rots = (np.zeros((0, 3)) if base_orientations is None
                    else np.ascontiguousarray(np.asarray(base_orientations, dtype=float).reshape(-1, 3)))
            block = 256 if progress is not None else max(n, 1)
            for start in range(0, max(n - 1, 0), block):
                stop = min(start + block, n - 1)       # frames start+1 .. stop
                sl = slice(start, stop + 1)
                out_q, out_c, out_z = self._core.run(targets[sl], velocities[sl],
                                                     rots[3 * start:3 * (stop + 1)] if len(rots) else rots)
                qs[start + 1:stop + 1], coms[start + 1:stop + 1], zmp_ref[start + 1:stop + 1] = out_q[1:], out_c[1:], out_z[1:]
                if progress is not None:
                    progress(stop + 1)
            return qs, coms, zmp_ref
        for k in range(n - 1):
            rot = base_orientations[k + 1] if base_orientations is not None else None
            qs[k + 1] = self.step(joint_targets[k], joint_velocities[k + 1], rot)
            coms[k + 1] = self.com
            zmp_ref[k + 1] = self.zmp_ref
            if progress is not None:
                progress(k + 2)
        return qs, coms, zmp_ref


def track(robot: Robot, joint_targets: np.ndarray, joint_velocities: np.ndarray, fps: float,
          base_orientations: np.ndarray | None = None, options: BalanceOptions | None = None,
          q_start: np.ndarray | None = None, progress: Callable[[int], None] | None = None) -> BalancedMotion:
    """Balanced joint trajectory that imitates ``joint_targets`` with both feet fixed.

    Args:
        robot: the robot.
        joint_targets: (N, J) limited joint angles to imitate, rad.
        joint_velocities: (N, J) their velocities, rad/s (``joint_velocities[k]`` leads from frame
            k-1 to k).
        fps: frame rate, Hz.
        base_orientations: (N, 3, 3) base orientation references (world), or None (keep initial).
        options: gains and solver.
        q_start: (nq,) initial configuration (default: standing, with the first targets).
        progress: called with the number of frames done.
    """
    q = robot.q_standing.copy() if q_start is None else np.asarray(q_start, dtype=float).copy()
    if q_start is None:
        q[robot.idx_q] = joint_targets[0]
    tracker = BalanceTracker(robot, fps, q, options,
                             base_orientations[0] if base_orientations is not None else None)
    qs, coms, zmp_ref = tracker.run(joint_targets, joint_velocities, base_orientations, progress)
    v_all, _ = finite_difference_motion(robot.model, qs, fps)
    return BalancedMotion(qs, v_all, coms, zmp_ref, tracker.polygon, tracker.centre, tracker.relaxed_frames,
                          tracker.margin_shortfalls)


def _project_soles(model: pin.Model, config: Configuration, soles: list[FrameTask], robot: Robot) -> np.ndarray:
    """One minimal-norm Gauss-Newton step on the sole placement errors; joints clamped to limits."""
    err = np.concatenate([t.error(config) for t in soles])
    if np.max(np.abs(err)) < 1e-10:
        return config.q
    jac = np.vstack([t.jacobian(config) for t in soles])
    step = -damped_solve(jac, err, damping=1e-9)
    q = pin.integrate(model, config.q, step)
    q[robot.idx_q] = np.clip(q[robot.idx_q], robot.lower, robot.upper)
    return q


ENGINES = ("auto", "native", "python")


def _native_core(tracker: BalanceTracker, engine: str):
    """The compiled step configured exactly like ``tracker`` (None for the Python engine)."""
    from ik.native import balance_module, unavailable_reason

    if engine not in ENGINES:
        raise OptionError(f"unknown balance engine {engine!r} (use {', '.join(ENGINES)})")
    if engine == "python":
        return None
    module = balance_module()
    if module is None:
        if engine == "native":
            raise OptionError(f"balance engine 'native' unavailable: {unavailable_reason()}")
        return None
    opts, robot = tracker.opts, tracker.robot
    p = module.BalanceParams()
    p.fps = float(tracker.fps)
    p.sole_frames = np.array([t.frame_id for t in tracker.soles], dtype=np.int32)
    p.sole_target_0 = tracker.soles[0].target.homogeneous
    p.sole_target_1 = tracker.soles[1].target.homogeneous
    p.sole_gain = float(tracker.soles[0].gain)
    p.com_height_gain = float(opts.com_height_gain)
    p.com_height = float(tracker.com_height)
    p.posture_gain = float(opts.posture_gain)
    p.base_gain = float(opts.base_gain)
    p.idx_q = robot.idx_q.astype(np.int32)
    p.idx_v = robot.idx_v.astype(np.int32)
    p.lower, p.upper, p.vmax = robot.lower.astype(float), robot.upper.astype(float), tracker.vmax.astype(float)
    p.weights = tracker.weights.astype(float)
    p.normals, p.offsets = np.asarray(tracker._normals, dtype=float), np.asarray(tracker._offsets, dtype=float)
    p.share_normals = np.asarray(tracker._share_normals, dtype=float).reshape(-1, 2)
    p.share_offsets = np.asarray(tracker._share_offsets, dtype=float)
    p.friction_rows = (np.zeros((0, 6)) if tracker._friction_rows is None
                       else np.asarray(tracker._friction_rows, dtype=float))
    p.twist_rows = (np.zeros((0, 6)) if tracker._twist_rows is None
                    else np.asarray(tracker._twist_rows, dtype=float))
    p.zmp_margin = float(opts.zmp_margin)
    p.zmp_iterations = int(opts.zmp_iterations)
    p.use_qp = opts.solver == "qp"
    p.sole_projection = bool(opts.sole_projection)
    lipm = tracker.controller
    p.centre = np.asarray(lipm.centre, dtype=float)
    p.gamma, p.k_xi, p.integral_limit = float(lipm.gains.gamma), float(lipm.gains.k_xi), float(lipm.gains.integral_limit)
    p.variable_height = bool(lipm.gains.variable_height)
    p.z_ground = float(lipm.z_ground)
    solver = tracker.solver
    if opts.solver == "qp":
        p.regularisation, p.relax_weight = float(solver.regularisation), float(solver.relax_weight)
    else:
        p.pinv_damping = float(solver.damping)
    return module.BalanceCore(tracker.model, p, tracker.config.q.copy(), np.asarray(tracker.base_task.target, dtype=float))
