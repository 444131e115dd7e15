"""Kinematic stepping: whole-body IK with both soles on prescribed placements, frame by frame.

A sole in stance is held at its footstep, a swinging sole follows its swing path; both are hard
equality constraints of the step (6-D each, dead-beat: the sole reaches its frame's placement in one
frame). The imitation lives in what the soles leave free: the actuated joints track their limited
targets, the base its position and orientation reference, weighted so the base reference wins over
the legs' own posture. Joint position and velocity limits are box bounds of the QP, so they hold by
construction; a frame whose soles cannot be met inside them is solved with the soles in the
objective (counted in :attr:`SteppingTracker.relaxed_frames`).

Per frame k (dt = 1 / fps), from q_{k-1}:

1. v = argmin sum_i w_i (v_i - v*_i)^2 subject to J_s v = -log6(T_s^-1 T_s(q))/dt for both soles s
   and the joint bounds, with v* the velocity that reaches every target in one frame (base linear
   velocity in the base frame, base angular velocity, joint rates);
2. q_k = integrate(q_{k-1}, v dt), then Gauss-Newton corrections about q_k (the same weights, the
   same bounds on the frame's total motion; the first solve leaves :data:`CORRECTION_SHARE` of every
   bound to them) until the soles are within ``tolerance`` of their placements.

Frames: world z up, ground z = 0; sole placements are the sole frames' (origin on the sole plane),
positions (3,) m and yaw rad about z (the soles are flat: roll = pitch = 0). Shapes: joints (J,) in
``Robot.joint_names`` order, q (nq,), v (nv,).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ik.balance_parameters import contact_free_joints
from ik.limits import Bounds, Constraint, JointVelocityLimit
from ik.robot import Robot
from ik.solvers import QPSolver
from ik.tasks import Configuration

__all__ = ["SteppingTracker", "SteppingWeights", "bent_knee_limits", "sole_placement"]


#: Weight of a swinging sole's rows when they cannot all be met (per squared m/s or rad/s).
SWING_WEIGHT = 3.0
#: How far (rad) the knees stay from straight.
KNEE_BEND = 0.1
#: A standing sole missing its placement by more than this (m, rad) after a frame's corrections
#: makes the frame be solved again without the swinging soles' rows.
STANCE_TOLERANCE = 1e-5
#: Largest number of corrections per frame.
CORRECTIONS = 10
#: Share of every velocity bound the first solve of a frame leaves to the corrections.
CORRECTION_SHARE = 0.1
#: The speed (m/s, rad/s) at which a lagging swing sole is asked to catch up with its path.
SWING_CATCH_UP = (3.0, 6.0)
#: Bounds of the base velocity (3 linear m/s, 3 angular rad/s, base frame).
BASE_SPEED = np.array([4.0, 4.0, 4.0, 8.0, 8.0, 8.0])


@dataclass(frozen=True)
class SteppingWeights:
    """Weights of the imitation objective (per squared m/s or rad/s of the model velocity).

    Attributes:
        base_position, base_orientation: the base's reference (the person's pelvis, scaled).
        legs: the leg joints' own targets (what the soles and the base leave free).
        joints: every other actuated joint (the upper body: met exactly unless a bound stops it).
    """

    base_position: float = 100.0
    base_orientation: float = 10.0
    legs: float = 0.05
    joints: float = 1.0


def sole_placement(position: np.ndarray, yaw: float) -> pin.SE3:
    """The flat sole placement at ``position`` (3,) m (world) with heading ``yaw`` rad."""
    c, s = np.cos(yaw), np.sin(yaw)
    return pin.SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.asarray(position, dtype=float))


class SteppingTracker:
    """Frame-by-frame kinematic stepping (see the module docstring).

    Args:
        robot: the robot. fps: frame rate, Hz. q_start: (nq,) the first configuration.
        weights: the imitation weights. tolerance: sole placement accuracy, m (and rad).
        leg_joints: (L,) velocity indices of the leg joints (default: every joint on a chain from
            the base to a sole).
    """

    def __init__(self, robot: Robot, fps: float, q_start: np.ndarray, weights: SteppingWeights | None = None,
                 tolerance: float = 1e-6, leg_joints: np.ndarray | None = None):
        self.robot, self.model, self.fps, self.dt = robot, robot.model, float(fps), 1.0 / float(fps)
        self.weights = weights or SteppingWeights()
        self.tolerance = tolerance
        self.config = Configuration(self.model, q_start)
        self.q = self.config.q.copy()
        lower, upper = bent_knee_limits(robot)
        self.limit = JointVelocityLimit(robot.idx_q, robot.idx_v, lower, upper, robot.velocity_limit,
                                        self.model.nv)
        self.frames = list(robot.sole_frame_ids.values())
        self.corners = [robot.profile.soles[side].corners() for side in robot.sole_frame_ids]
        if leg_joints is None:
            legs = np.setdiff1d(np.arange(robot.n_joints), contact_free_joints(robot))
            leg_joints = robot.idx_v[legs]
        legs = leg_joints
        w = np.full(self.model.nv, self.weights.joints)
        w[:3], w[3:6] = self.weights.base_position, self.weights.base_orientation
        w[np.asarray(legs, dtype=int)] = self.weights.legs
        self.w = w
        self.solver, self.corrector = QPSolver(), QPSolver()
        # a swing sole that cannot be reached lags: its rows, scaled by this, weigh SWING_WEIGHT in
        # the objective (less than the base reference), the standing soles' the solver's relax weight
        self.swing_scale = np.sqrt(SWING_WEIGHT / self.solver.relax_weight)
        self.relaxed_frames = 0
        self.worst_sole_error = 0.0

    def step(self, joint_target: np.ndarray, base_position: np.ndarray, base_rotation: np.ndarray,
             soles: list[pin.SE3], stance: list[bool] | None = None) -> np.ndarray:
        """Move one frame: the configuration (nq,) with the soles at ``soles`` (one placement per
        sole, in ``Robot.sole_frame_ids`` order) that best imitates the joint targets (J,) rad and
        the base reference (position (3,) m, rotation (3, 3), world).

        ``stance`` (one flag per sole, default all True) says which soles stand: where the soles
        cannot all be met inside the joint bounds, the swinging ones give way first (their rows
        move into the objective, their corners kept above the floor; if the standing soles still
        miss, the frame is solved again without the swinging soles' rows), then the standing ones."""
        c = self.config
        stance = [True] * len(self.frames) if stance is None else list(stance)
        order = [i for i, s in enumerate(stance) if not s] + [i for i, s in enumerate(stance) if s]
        swinging = len(order) - sum(stance)
        start = c.q.copy()
        bounds = self.limit.compute_bounds(start, self.fps)
        bounds.lower[:6], bounds.upper[:6] = -BASE_SPEED, BASE_SPEED
        v_star = self._reaching_velocity(start, joint_target, base_position, base_rotation)
        q, relaxed, missed = self._solve_frame(start, soles, order, swinging, v_star, bounds, True)
        if swinging and missed > STANCE_TOLERANCE:
            q, relaxed, missed = self._solve_frame(start, soles, order, swinging, v_star, bounds, False)
        c.update(q)
        self.worst_sole_error = max(self.worst_sole_error, missed)
        self.relaxed_frames += int(relaxed)
        self.q = c.q.copy()
        return self.q

    def state(self) -> tuple[np.ndarray, int, float]:
        """What :meth:`restore` puts back: the configuration and the counters."""
        return self.q.copy(), self.relaxed_frames, self.worst_sole_error

    def restore(self, state: tuple[np.ndarray, int, float]) -> None:
        """Undo the steps since :meth:`state` returned ``state``."""
        q, self.relaxed_frames, self.worst_sole_error = state
        self.q = q.copy()
        self.config.update(q)

    def _solve_frame(self, start: np.ndarray, soles: list[pin.SE3], order: list[int], swinging: int,
                     v_star: np.ndarray, bounds: Bounds,
                     follow_swing: bool) -> tuple[np.ndarray, bool, float]:
        """One frame from ``start``: the step, then the corrections. Returns the configuration,
        whether the soles' rows were relaxed, and the standing soles' largest error. Without
        ``follow_swing`` the swinging soles' rows are left out (only kept above the floor)."""
        c, dt = self.config, self.dt
        soft = 6 * swinging
        c.update(start)
        # the first solve keeps a share of every bound for the corrections of its linearisation
        first = Bounds(bounds.lower * (1.0 - CORRECTION_SHARE), bounds.upper * (1.0 - CORRECTION_SHARE))
        a, b = self._sole_rows(soles, order, swinging)
        b[:soft] = _capped(b[:soft], self.swing_scale * dt)
        rows = slice(0 if follow_swing else soft, None)
        self.solver.accept(None)          # no warm start: proxsuite's warm-started answers missed the rows
        result = self.solver.solve(a[rows], b[rows] / dt, v_star, first, self.w, com_rows=soft - rows.start,
                                   inequalities=self._floor_rows(order[:swinging], 0.0))
        relaxed = result.relaxed or not follow_swing
        total = result.velocity * dt
        q = pin.integrate(self.model, start, total)
        for it in range(CORRECTIONS):
            c.update(q)
            a, b = self._sole_rows(soles, order, swinging)
            if np.max(np.abs(b[soft:]), initial=0.0) <= self.tolerance and (
                    relaxed or np.max(np.abs(b[:soft]), initial=0.0) <= self.tolerance):
                break
            # the first corrections also move a lagging swing sole (no faster than the step did), the
            # last ones only the standing soles
            b[:soft] = _capped(b[:soft], self.swing_scale * dt * CORRECTION_SHARE)
            rows = slice(0 if (it < CORRECTIONS // 3 or not relaxed) and follow_swing else soft, None)
            self.corrector.accept(None)
            fix = self.corrector.solve(a[rows], b[rows], np.zeros_like(total),
                                       Bounds(bounds.lower * dt - total, bounds.upper * dt - total), self.w,
                                       com_rows=soft - rows.start,
                                       inequalities=self._floor_rows(order[:swinging], 1.0))
            relaxed = relaxed or fix.relaxed
            q = pin.integrate(self.model, q, fix.velocity)      # the correction is about q
            total = pin.difference(self.model, start, q)
        c.update(q)
        missed = float(np.max(np.abs(self._sole_rows(soles, order)[1][soft:]), initial=0.0))
        return q, relaxed, missed

    def _sole_rows(self, soles: list[pin.SE3], order: list[int],
                   swinging: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The soles' Jacobians (6S, nv) (LOCAL) and minus their errors (6S,) [m, rad], in ``order``;
        the first ``swinging`` soles' rows scaled by :attr:`swing_scale`."""
        c = self.config
        rows = [c.frame_jacobian(self.frames[i]) for i in order]
        errors = [pin.log6(soles[i].actInv(c.frame_placement(self.frames[i]))).vector for i in order]
        a, b = np.vstack(rows), -np.concatenate(errors)
        a[:6 * swinging] *= self.swing_scale
        b[:6 * swinging] *= self.swing_scale
        return a, b

    def _floor_rows(self, sides: list[int], per: float) -> tuple[Constraint, ...]:
        """Every corner of the soles ``sides`` at or above z = 0 after the step: ``-J_z v <= z / u``
        with u = dt for a velocity (``per`` 0) or 1 for a displacement (``per`` 1)."""
        if not sides:
            return ()
        c = self.config
        unit = 1.0 if per else self.dt
        g, h = [], []
        for i in sides:
            placement = c.frame_placement(self.frames[i])
            jac = c.frame_jacobian(self.frames[i])
            for corner in self.corners[i]:
                row = placement.rotation[2] @ (jac[:3] - pin.skew(corner) @ jac[3:])
                g.append(-row)
                h.append((placement.translation[2] + placement.rotation[2] @ corner) / unit)
        return (Constraint(np.array(g), np.array(h)),)

    def _reaching_velocity(self, q: np.ndarray, joint_target: np.ndarray, base_position: np.ndarray,
                           base_rotation: np.ndarray) -> np.ndarray:
        """v* (nv,): the velocity that reaches every target in one frame."""
        robot, fps = self.robot, self.fps
        v = np.zeros(self.model.nv)
        rot = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        v[:3] = rot.T @ (np.asarray(base_position) - q[:3]) * fps
        v[3:6] = pin.log3(rot.T @ np.asarray(base_rotation)) * fps
        v[robot.idx_v] = (np.asarray(joint_target) - q[robot.idx_q]) * fps
        return v


def bent_knee_limits(robot: Robot, bend: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The joint position limits (J,) rad with every knee (the one joint of a profile chain from a
    thigh to a shank) kept ``bend`` rad (default :data:`KNEE_BEND`) from straight (0) on its bending
    side: a straight knee is a singularity of the leg, where the IK's steps stop converging."""
    bend = KNEE_BEND if bend is None else bend
    lower, upper = robot.lower.copy(), robot.upper.copy()
    for spec in robot.profile.chains:
        if spec.child_segment.endswith("_shank") and len(spec.joints) == 1:
            j = robot.joint_index(spec.joints[0])
            if lower[j] < 0.0 < upper[j] or lower[j] == 0.0 or upper[j] == 0.0:
                if upper[j] >= -lower[j]:
                    lower[j] = max(lower[j], min(bend, upper[j]))
                else:
                    upper[j] = min(upper[j], max(-bend, lower[j]))
    return lower, upper


def _capped(b: np.ndarray, scale: float) -> np.ndarray:
    """Swing rows' errors (6k,) (scaled by ``scale / dt`` per m/s) with each sole's linear and angular
    part capped at :data:`SWING_CATCH_UP` m/s and rad/s: a lagging sole catches up at that speed."""
    out = b.copy()
    for i in range(0, len(b), 6):
        for part, cap in ((slice(i, i + 3), SWING_CATCH_UP[0]), (slice(i + 3, i + 6), SWING_CATCH_UP[1])):
            norm = float(np.linalg.norm(out[part]))
            if norm > cap * scale:
                out[part] *= cap * scale / norm
    return out
