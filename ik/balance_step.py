"""The balance step in Python (:class:`PythonBalanceStep`): the reference implementation of the
compiled step (:class:`ik.native.balance_step.NativeBalanceStep`, the same interface) and the
fallback where that is not built.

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
   a friction and twist bound (:mod:`ik.limits`): the equality-constrained step is tried first and
   kept when its realised wrench meets both; otherwise the sequential QP linearises the wrench (RNEA
   derivatives) and re-linearises about what was realised; the twist bound with the small lever is
   tried before the lever between the feet; where the imitation asks for more than the feet can
   give, the step coasts (joints keep their rates).

Shapes: joint arrays (J,) in ``Robot.joint_names`` order; q (nq,), v (nv,); blocks (n, ...).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ik.balance_parameters import BalanceParameters
from ik.contact_torque_limit import ContactTorqueLimit, SoleJacobians
from ik.dynamics import finite_difference_motion
from ik.joint_friction import friction_torque
from ik.limits import Bounds, Constraint, FrictionLimit, JointVelocityLimit, TorqueLimit, ZmpLimit
from ik.solvers import PseudoInverseSolver, QPSolver, SolverResult, damped_solve
from ik.tasks import BaseOrientationTask, Configuration, FrameTask, PostureTask
from stabiliser.lipm import LipmController, LipmGains
from stabiliser.zmp import linearised_wrench, multibody_zmp

#: a step meets a limit when it misses it by at most this (m for the ZMP margin, per newton for friction,
#: a fraction of the limit for torques)
TOLERANCE = 1e-3


class TrackedFrames(NamedTuple):
    """A block of frames from either engine's ``run``; row 0 is the state before the block.

    Attributes:
        configurations: (n, nq). com: (n, 3) m (world). zmp_reference: (n, 2) the stabiliser's
            reference ZMP, m (world).
    """

    configurations: np.ndarray
    com: np.ndarray
    zmp_reference: np.ndarray


@dataclass(frozen=True)
class StepCandidate:
    """One candidate step of a frame.

    Attributes:
        shortfall: how much (m) its ZMP misses the required margin (0 when it does not).
        excess: how much its ground wrench exceeds the friction rows, per newton of normal force, or a
            torque its limit, as a fraction of the limit, whichever is more (>= 0).
        q: (nq,) the configuration it reaches.
        result: the solver's velocity and whether it relaxed the primary task.
        zmp_margin: its ZMP's distance inside the support polygon, m.
    """

    shortfall: float
    excess: float
    q: np.ndarray
    result: SolverResult
    zmp_margin: float

    @property
    def score(self) -> tuple[float, float]:
        """(shortfall, excess): smaller is better."""
        return self.shortfall, self.excess

    @property
    def rank(self) -> tuple[bool, float, float]:
        """(relaxed, shortfall, excess): smaller is better."""
        return self.result.relaxed, self.shortfall, self.excess

    def meets_limits(self) -> bool:
        return not self.result.relaxed and self.shortfall <= TOLERANCE and self.excess <= TOLERANCE


@dataclass(frozen=True)
class Probe:
    """The equality-constrained step of a frame (computed once per frame): the solver's result, the
    configuration (nq,) it reaches, its realised ground wrench (6,) [f, n] (world origin, N, N m),
    motor torques (nv,) (the inverse dynamics plus the joints' friction) and inverse dynamics (nv,)
    (base wrench, then joint torques N m)."""

    result: SolverResult
    q: np.ndarray
    wrench: np.ndarray
    torques: np.ndarray
    rigid: np.ndarray


class PythonBalanceStep:
    """The balanced two-task IK, one frame at a time, in Python.

    Args:
        model: the Pinocchio model (free-flyer root).
        params: the fixed numbers of the tracking.
        q_start: (nq,) initial configuration, both soles flat on the ground.
        base_orientation: (3, 3) initial base orientation reference (world).
    """

    def __init__(self, model: pin.Model, params: BalanceParameters, q_start: np.ndarray,
                 base_orientation: np.ndarray):
        self.model, self.params = model, params
        self.fps, self.dt = params.fps, 1.0 / params.fps
        self.config = Configuration(model, q_start)
        targets = (params.sole_target_0, params.sole_target_1)
        self.soles = [FrameTask(int(fid), pin.SE3(target), gain=params.sole_gain)
                      for fid, target in zip(params.sole_frames, targets, strict=True)]
        gains = LipmGains(params.gamma, params.k_xi, params.integral_limit, params.variable_height)
        self.controller = LipmController(centre=params.centre, com_height=params.com_height, dt=self.dt,
                                         gains=gains, z_ground=params.z_ground)
        self.solver = (QPSolver(params.regularisation, params.relax_weight, params.qp_preconditioner)
                       if params.use_qp else PseudoInverseSolver(params.pinv_damping))
        q0 = self.config.q
        self.posture = PostureTask(params.idx_q, params.idx_v, q0[params.idx_q], np.zeros(len(params.idx_q)),
                                   gain=params.posture_gain)
        self.base_task = BaseOrientationTask(base_orientation, gain=params.base_gain)
        self.joint_limit = JointVelocityLimit(params.idx_q, params.idx_v, params.lower, params.upper,
                                              params.vmax, model.nv)
        self.zmp_limit = ZmpLimit(params.normals, params.offsets, params.share_normals, params.share_offsets)
        self.friction_limit = FrictionLimit(params.friction_rows) if len(params.friction_rows) else None
        self.twist_limit = FrictionLimit(params.twist_rows) if len(params.twist_rows) else None
        joints = params.torque_joints
        self.torque_limit = (TorqueLimit(joints, params.torque_limits, params.joint_damping[joints],
                                         params.joint_friction[joints], params.friction_speed)
                             if len(joints) else None)
        self.contact_limit = (ContactTorqueLimit(
            params.contact_joints, params.contact_torque_limits, params.joint_damping[params.contact_joints],
            params.joint_friction[params.contact_joints], params.friction_speed, params.sole_cone_rows,
            params.split_rows, params.split_loose, params.idx_v, params.split_scale,
            params.split_regularisation, params.sole_frames, params.internal_wrench_scale)
            if len(params.contact_joints) else None)
        self._soles: SoleJacobians | None = None     # the frame's sole Jacobians (contact_limit)
        self._frame_q = self.config.q.copy()          # the configuration the frame starts from
        self._jac_data = model.createData()
        self._dyn = model.createData()
        self._history = [q0.copy()]          # the last three configurations
        self._com_history = [self.config.com.copy()]
        self.relaxed_frames = 0          # frames at which the QP relaxed the primary task (or more)
        self.margin_shortfalls = 0       # frames whose ZMP margin the sequential QP could not reach
        self.loaded_frames = 0           # frames whose QP carried the loaded joints' torque rows
        self._loaded_used = False

    @property
    def q(self) -> np.ndarray:
        """(nq,) the current configuration."""
        return self.config.q

    @property
    def com(self) -> np.ndarray:
        """(3,) its centre of mass, m (world)."""
        return self.config.com

    @property
    def zmp_ref(self) -> np.ndarray:
        """(2,) the stabiliser's reference ZMP of the latest step, m (world)."""
        return self.controller.zmp_ref

    @property
    def history(self) -> list[np.ndarray]:
        """The last (up to three) configurations (nq,), oldest first."""
        return self._history

    def step(self, joint_target: np.ndarray, joint_velocity: np.ndarray,
             base_orientation: np.ndarray | None = None) -> np.ndarray:
        """One frame: imitate ``joint_target`` (J,) rad with feedforward ``joint_velocity`` (J,) rad/s;
        ``base_orientation`` (3, 3) world, or None to keep the last; returns the next q (nq,)."""
        p, model, config, fps = self.params, self.model, self.config, self.fps
        hist = self._history
        com = config.com
        com_vel = (com - self._com_history[-2]) * fps if len(self._com_history) > 1 else np.zeros(3)
        v_com_xy, _ = self.controller.step(com, com_vel, self._measured_zmp())
        a, b = self._primary_task(v_com_xy)
        v_sec = self._imitation_velocity(joint_target, joint_velocity, base_orientation)
        bounds = self.joint_limit.compute_bounds(config.q, fps)
        v_prev = pin.difference(model, hist[-2], hist[-1]) * fps if len(hist) > 1 else np.zeros(model.nv)
        self._soles, self._loaded_used = None, False
        best = self._best_step(a, b, v_sec, bounds, v_prev)
        self.loaded_frames += int(self._loaded_used)
        if p.use_qp and p.zmp_margin > 0 and best.zmp_margin < p.zmp_margin - TOLERANCE:
            self.margin_shortfalls += 1
        self.relaxed_frames += int(best.result.relaxed)
        q = best.q
        config.update(q)
        hist.append(q.copy())
        self._com_history.append(config.com.copy())
        if len(hist) > 3:
            del hist[0]
            del self._com_history[0]
        return q

    def run(self, targets: np.ndarray, velocities: np.ndarray, orientations: np.ndarray | None = None,
            progress: Callable[[int], None] | None = None) -> TrackedFrames:
        """Frames 1 .. n-1 of a block: frame k+1 from ``targets[k]`` (n, J), ``velocities[k + 1]``
        (n, J) and ``orientations[k + 1]`` ((n, 3, 3) or None); ``progress`` is called with the
        number of rows done after each frame."""
        n = len(targets)
        qs, coms, zmp_ref = np.empty((n, self.model.nq)), np.empty((n, 3)), np.empty((n, 2))
        qs[0], coms[0], zmp_ref[0] = self.q, self.com, self.zmp_ref
        for k in range(n - 1):
            rot = orientations[k + 1] if orientations is not None else None
            qs[k + 1] = self.step(targets[k], velocities[k + 1], rot)
            coms[k + 1] = self.com
            zmp_ref[k + 1] = self.zmp_ref
            if progress is not None:
                progress(k + 2)
        return TrackedFrames(qs, coms, zmp_ref)

    # -- the parts of a step -----------------------------------------------------------------------
    def _measured_zmp(self) -> np.ndarray | None:
        """(2,) the multibody ZMP of the previous frame (central differences), once three are known."""
        hist = self._history
        if len(hist) != 3:
            return None
        v_fd, a_fd = finite_difference_motion(self.model, np.array(hist), self.fps)
        return multibody_zmp(self.model, self._dyn, hist[1], v_fd[1], a_fd[1])

    def _primary_task(self, v_com_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A (15, nv), b (15,): the CoM velocity (3 rows), then both soles held (6 rows each)."""
        p, config = self.params, self.config
        v_com = np.array([v_com_xy[0], v_com_xy[1], p.com_height_gain * (p.com_height - config.com[2])])
        a = np.vstack([config.com_jacobian] + [t.compute_jacobian(config) for t in self.soles])
        b = np.concatenate([v_com] + [t.compute_desired_velocity(config) for t in self.soles])
        return a, b

    def _imitation_velocity(self, joint_target: np.ndarray, joint_velocity: np.ndarray,
                            base_orientation: np.ndarray | None) -> np.ndarray:
        """v_sec (nv,): the posture task's joint rates and the base orientation task's angular velocity."""
        self.posture.target = joint_target
        self.posture.feedforward = joint_velocity
        if base_orientation is not None:
            self.base_task.target = base_orientation
        v_sec = np.zeros(self.model.nv)
        v_sec[self.params.idx_v] = self.posture.compute_desired_velocity(self.config)
        v_sec[3:6] = self.base_task.compute_desired_velocity(self.config)
        return v_sec

    def _best_step(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, bounds: Bounds,
                   v_prev: np.ndarray) -> StepCandidate:
        """The frame's step: first with the twist bound (the vertical moment the soles hold by
        themselves), then, where that cannot be met, with the lever between the feet."""
        p = self.params
        use_zmp = p.use_qp and p.zmp_margin > 0
        q_now = self.config.q.copy()
        self._frame_q = q_now
        variants = ([(self.twist_limit, False), (self.friction_limit, True)]
                    if use_zmp and self.twist_limit is not None else [(self.friction_limit, True)])
        probe = self._probe(a, b, v_sec, bounds, q_now, v_prev) if use_zmp else None
        for friction, may_coast in variants:
            best = self._frame(a, b, v_sec, bounds, q_now, v_prev, use_zmp, friction, may_coast, probe)
            if not use_zmp or best.meets_limits():
                break
        return best

    def _probe(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, bounds: Bounds, q_now: np.ndarray,
               v_prev: np.ndarray) -> Probe | None:
        """The step without the ZMP and friction rows, when it is the equality-constrained optimum
        inside the bounds, or None. If its wrench already meets the rows they are inactive and the
        linearisation (RNEA derivatives) is not needed."""
        result = self.solver.equality_step(a, b, v_sec, bounds, self.params.weights)
        if result is None:
            return None
        q = self._integrate(q_now, result.velocity)
        return Probe(result, q, *self._realised_dynamics(q_now, q, v_prev))

    def _frame(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, bounds: Bounds, q_now: np.ndarray,
               v_prev: np.ndarray, use_zmp: bool, friction: FrictionLimit | None, may_coast: bool,
               probe: Probe | None) -> StepCandidate:
        """The step with the given friction limit: the probe, else the sequential QP, else
        (``may_coast``) coasting."""
        p = self.params
        loaded = False       # the loaded joints' torque rows are needed (their realised torques exceed)
        if use_zmp and probe is not None:
            margin, excess, loaded_excess = self._margins(probe.wrench, probe.torques, probe.rigid, friction)
            if margin >= p.zmp_margin - TOLERANCE and excess <= TOLERANCE:
                self.solver.accept(probe.result.velocity)
                return StepCandidate(0.0, 0.0, probe.q, probe.result, margin)
            loaded = loaded_excess > TOLERANCE
        best = self._sequential_qp(a, b, v_sec, bounds, q_now, v_prev, use_zmp, friction, loaded)
        if may_coast and use_zmp and (best.result.relaxed or best.shortfall > TOLERANCE):
            # the imitation asks for more than the feet can give: coast instead (joints keep their
            # current rates, the smallest change of momentum), unless that is no better
            coast = v_sec.copy()
            coast[p.idx_v] = v_prev[p.idx_v]
            alt = self._sequential_qp(a, b, coast, bounds, q_now, v_prev, use_zmp, friction, loaded)
            if alt.rank < best.rank:
                best = alt
        return best

    def _sequential_qp(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, bounds: Bounds,
                       q_now: np.ndarray, v_prev: np.ndarray, use_zmp: bool,
                       friction: FrictionLimit | None, loaded: bool = False) -> StepCandidate:
        """The QP step with the ZMP and friction rows linearised and re-linearised about what was
        realised (up to ``zmp_iterations`` times); the best iterate. With ``loaded`` (or from the
        first iterate whose loaded joints exceed their torque) the QP also carries the soles'
        internal wrench and the loaded joints' torque rows (:meth:`_inequalities`)."""
        p, fps = self.params, self.fps
        guess, offset = None, np.zeros(self.model.nv)
        margin = p.zmp_margin
        best = None
        loaded = loaded and self.contact_limit is not None
        for _ in range(p.zmp_iterations if use_zmp else 1):
            inequalities = (self._inequalities(q_now, v_prev, guess, offset, margin, friction, loaded)
                            if use_zmp else [])
            result = self._solve(a, b, v_sec, bounds, inequalities, loaded)
            q = self._integrate(q_now, result.velocity)
            if not use_zmp:
                return StepCandidate(0.0, 0.0, q, result, np.inf)
            v_eff = pin.difference(self.model, q_now, q) * fps
            actual, slide, loaded_excess = self._margins(*self._realised_dynamics(q_now, q, v_prev), friction)
            loaded = loaded or (loaded_excess > TOLERANCE and self.contact_limit is not None)
            candidate = StepCandidate(max(p.zmp_margin - actual, 0.0), max(slide, 0.0), q, result, actual)
            if best is None or candidate.score < best.score:
                best = candidate
            if result.relaxed or (actual >= p.zmp_margin - TOLERANCE and slide <= TOLERANCE):
                break
            # sequential QP: re-linearise about what was realised, and tighten the margin by what
            # the linearisation missed (fast motion makes the velocity terms strongly nonlinear)
            offset = v_eff - result.velocity
            guess = 0.5 * (v_eff + (guess if guess is not None else v_prev))
            if actual < p.zmp_margin:
                margin = min(margin + (p.zmp_margin - actual), 0.5 * float(np.max(p.offsets)))
        return best

    def _inequalities(self, q_now: np.ndarray, v_prev: np.ndarray, guess: np.ndarray | None,
                      offset: np.ndarray, margin: float, friction: FrictionLimit | None,
                      loaded: bool) -> list[Constraint]:
        """The frame's rows, linearised about ``guess``: the ZMP, friction, the free joints' torques
        and (``loaded``) the soles' cones and the loaded joints' torques on [v, z] (the others padded
        with zeros for z)."""
        torque, contact = self.torque_limit, self.contact_limit if loaded else None
        t = len(torque.joints) if torque is not None else 0
        rows = [torque.joints] if torque is not None else []
        if contact is not None:
            rows += [np.arange(6), contact.joints]
        joints = np.concatenate(rows) if rows else None
        wrench = linearised_wrench(self.model, self._dyn, q_now, v_prev, self.dt, guess, joints)
        free = wrench     # the free joints' rows of the torques
        if joints is not None:
            free = wrench._replace(torque_slope=wrench.torque_slope[:t],
                                   torque_constant=wrench.torque_constant[:t])
        out = [self.zmp_limit.compute_constraint(wrench, offset, margin)]
        if friction is not None:
            out.append(friction.compute_constraint(wrench, offset))
        if torque is not None:
            out.append(torque.compute_constraint(free, offset, v_prev, guess))
        if contact is None:
            return out
        extra = contact.extra_variables
        out = [Constraint(np.hstack([c.G, np.zeros((c.rows, extra))]), c.h) for c in out]
        out.append(contact.compute_constraint(self._sole_jacobians(), wrench.torque_slope[t:],
                                              wrench.torque_constant[t:], offset, v_prev, guess))
        return out

    def _solve(self, a: np.ndarray, b: np.ndarray, v_sec: np.ndarray, bounds: Bounds,
               inequalities: list[Constraint], loaded: bool) -> SolverResult:
        """The QP on v, or (``loaded``) on [v, z] with z free (the regularisation its only weight);
        the result's velocity is v."""
        p = self.params
        if not loaded:
            return self.solver.solve(a, b, v_sec, bounds, weights=p.weights, com_rows=3,
                                     inequalities=inequalities)
        self._loaded_used = True
        extra = self.contact_limit.extra_variables
        pad = np.zeros(extra)
        weights = np.concatenate([p.weights, np.full(extra, p.internal_wrench_weight)])
        wide = Bounds(np.concatenate([bounds.lower, np.full(extra, -np.inf)]),
                      np.concatenate([bounds.upper, np.full(extra, np.inf)]))
        result = self.solver.solve(np.hstack([a, np.zeros((len(a), extra))]), b, np.concatenate([v_sec, pad]),
                                   wide, weights=weights, com_rows=3,
                                   inequalities=inequalities)
        if not result.relaxed:
            return SolverResult(result.velocity[:self.model.nv].copy(), False)
        # the loaded joints cannot be held with the primary task and the other rows: give them up
        # (they are the least important), not the CoM (the solver's order)
        nv = self.model.nv
        return self.solver.solve(a, b, v_sec, bounds, weights=p.weights, com_rows=3,
                                 inequalities=[Constraint(c.G[:, :nv], c.h) for c in inequalities[:-1]])

    def _sole_jacobians(self) -> SoleJacobians:
        """The sole Jacobians at the frame's configuration (computed once per frame)."""
        if self._soles is None:
            self._soles = self.contact_limit.jacobians(self.model, self._jac_data, self._frame_q)
        return self._soles

    def _integrate(self, q_now: np.ndarray, v: np.ndarray) -> np.ndarray:
        """q_now moved by v (nv,) for one frame, then (``sole_projection``) the soles put back."""
        q = pin.integrate(self.model, q_now, v * self.dt)
        if self.params.sole_projection:
            self.config.update(q)
            q = self._project_soles()
        return q

    def _project_soles(self) -> np.ndarray:
        """One minimal-norm Gauss-Newton step on the sole placement errors; joints clamped to limits."""
        config, p = self.config, self.params
        err = np.concatenate([t.compute_error(config) for t in self.soles])
        if np.max(np.abs(err)) < 1e-10:
            return config.q
        jac = np.vstack([t.compute_jacobian(config) for t in self.soles])
        step = -damped_solve(jac, err, damping=1e-9)
        q = pin.integrate(self.model, config.q, step)
        q[p.idx_q] = np.clip(q[p.idx_q], p.lower, p.upper)
        return q

    def _realised_dynamics(self, q_now: np.ndarray, q: np.ndarray,
                           v_prev: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ground wrench (6,) (world origin, world frame), the motor torques (nv,) and the inverse
        dynamics (nv,) of this frame for the step q_now -> q, from the finite differences the
        reported ZMP uses (motor: the inverse dynamics plus the joints' friction,
        :mod:`ik.joint_friction`)."""
        p = self.params
        v_eff = pin.difference(self.model, q_now, q) * self.fps
        v_c = 0.5 * (v_prev + v_eff)
        tau = pin.rnea(self.model, self._dyn, q_now, v_c, (v_eff - v_prev) * self.fps)
        world = self._dyn.liMi[1].act(pin.Force(tau[:6]))      # root joint: liMi is its world placement
        motor = tau + friction_torque(v_c, p.joint_damping, p.joint_friction, p.friction_speed)
        return np.concatenate([world.linear, world.angular]), motor, tau

    def _margins(self, wrench: np.ndarray, torques: np.ndarray, rigid: np.ndarray,
                 friction: FrictionLimit | None) -> tuple[float, float, float]:
        """(ZMP margin m, limit excess, the loaded joints' excess) of a ground wrench (6,), motor
        torques (nv,) and inverse dynamics (nv,): the excess is the friction rows' per newton or a
        torque's as a fraction of its limit (the loaded joints' with the least-torque split of the
        soles), the largest."""
        excess = friction.excess(wrench) if friction is not None else 0.0
        if self.torque_limit is not None:
            excess = max(excess, self.torque_limit.excess(torques))
        loaded = (self.contact_limit.excess(self._sole_jacobians(), rigid, torques)
                  if self.contact_limit is not None else -1.0)
        return self.zmp_limit.margin_of(wrench, self.params.zmp_margin), max(excess, loaded), loaded
