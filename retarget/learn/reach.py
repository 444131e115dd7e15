"""Reaching with balance: learn a stabilised demonstration's upper-body DMPs towards a new hand goal.

The task (paper section 4): a stabilised demonstration (a :class:`retarget.trajectory.Trajectory`)
is encoded as DMPs for the selected joints (default the upper body: the profile groups arms + head +
torso; TALOS 18 joints x 21 parameters = 378). A rollout integrates the DMPs on a uniform time grid
(default 100 Hz) and puts them into the demonstration's configurations. By default the forcing
terms are scaled by a constant per joint (``forcing_scaling="amplitude"``), so a rollout is affine
in the parameters: with Ijspeert's g - y0 scaling, exploring the goal of a joint that ends near its
start (the raise clip's arm returns to rest) rescales its whole movement and drives it through its
velocity limits, and the learner stalls (measured: 49 mm left after 50 updates for a 10 cm goal,
against 9 mm with the constant scale).

**Learning** (:func:`learn_reach`): by default it starts from the DMPs' own generalisation
(:meth:`ReachingTask.warm_start`): the goals of the joints that carry the effector move so that the
unchanged shape ends on the new goal pose, the smallest change in the exploration metric (the torso
moves four times less than the arm), and, where that would run a joint through its position or
velocity limit (raise clip, hand 10 cm higher: 0.24 rad past a limit), the weights of the joints
concerned change too (one regularised least-squares problem); then the base and legs are
re-balanced for that motion and the goals re-solved for the moved base. PI^BB then trades
reaching accuracy, balance and the other terms as the weights say. ``warm_start=False`` starts from
the demonstration's parameters, as in the paper. The initial exploration of the goals is shaped by
the effector's Jacobian (:meth:`ReachingTask.initial_covariance`).

**What the base and the legs do.** The feet stay fixed and the base is not re-solved per rollout.
By default (``lower_body="balanced"``) the base and the joints that are not learnt follow, frame by
frame, the two-task IK (:func:`ik.balance.track`, run once when the task is built, about 1 s) that
balances the *DMP reproduction* of the demonstration's upper body, re-solved by the warm start for
the goal-adapted motion: the lower body then compensates exactly the motion the learner starts from
(without the re-solve, the wave clip with the hand 10 cm lower leans the torso forward and starts
with the ZMP 21 mm outside the polygon), so the initial rollout is as balanced as the
demonstration (raise clip: ZMP margin 68 mm, C_stab 0.03), and the multibody ZMP of each rollout
shows what the learner's change of the upper body does to balance; keeping it inside is the job of
the stability cost. Measured alternatives (raise clip, TALOS, 100 Hz): the demonstration's own lower
body frame by frame (``"demo"``) no longer matches the smoother DMP arms (the IK compensated the
demonstration's limiter kinks, up to 75 rad/s^2), so its ZMP rings and starts 9 mm from the border;
holding base and legs at the first frame (``"initial"``, the paper's "fixed, maintaining their
initial values") starts with C_stab 1.56 and 17 mm margin, at the last frame (``"final"``) with 0.13
and 48 mm; with either, the stability term dominates the first hundred updates and the reach
converges later. Re-solving the balance for every rollout (4500 rollouts per run, about 1 s each)
is too slow and would change the reached pose the learner chose.

**Cost** (:mod:`retarget.learn.cost`): the multibody ZMP from Pinocchio's RNEA on the floating base at every
rollout sample (velocities and accelerations of the learnt joints are the DMP's own, analytic; the
base's and the other joints' come from finite differences of the lower body described above), the
effector's final pose by forward kinematics, DTW to the demonstration's joint trajectory, the mean
squared joint acceleration, and a joint-limit penalty (position limits 0.01 rad inside the URDF
range, velocity limits 0.95 x URDF). Frames: world, z up, ground z = 0; effector pose of the frame
:data:`EFFECTORS` names (TALOS ``right_hand`` = ``gripper_right_base_link``, the gripper's mounting
link, rigidly fixed to the last wrist link ``arm_right_7_link``; ``right_wrist`` = that link).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from ik.robot import Robot
from retarget.learn.cost import (
    CostWeights,
    StabilityBarrier,
    acceleration_cost,
    limit_cost,
    orientation_error,
    position_error,
    total,
    trajectory_similarity,
)
from retarget.learn.dmp import Dmp, fit, formulation
from retarget.learn.pibb import History, PibbOptions, optimise
from retarget.errors import OptionError
from retarget.trajectory import Trajectory
from stabiliser.support import signed_distance
from ik.dynamics import finite_difference_motion, trajectory_zmp

#: Effector names -> model frames, per robot.
EFFECTORS: dict[str, dict[str, str]] = {
    "talos": {"right_hand": "gripper_right_base_link", "left_hand": "gripper_left_base_link",
              "right_wrist": "arm_right_7_link", "left_wrist": "arm_left_7_link"},
    "g1": {"right_hand": "right_rubber_hand", "left_hand": "left_rubber_hand",
           "right_wrist": "right_wrist_yaw_link", "left_wrist": "left_wrist_yaw_link"},
}

#: Joint-set names -> profile groups.
JOINT_SETS = {"upper-body": ("arms", "head", "torso"), "arms": ("arms",), "torso": ("torso",), "head": ("head",),
              "legs": ("legs",), "all": ("legs", "torso", "arms", "head", "other")}


def effector_frame(robot: Robot, name: str) -> str:
    """The model frame an effector name (``right_hand``...) or a frame name stands for."""
    frame = EFFECTORS.get(robot.name, {}).get(name, name)
    if not robot.model.existFrame(frame):
        known = ", ".join(EFFECTORS.get(robot.name, {}))
        raise OptionError(f"effector {name!r}: no frame {frame!r} in the {robot.name} model (use {known} or a frame name)")
    return frame


def select_joints(robot: Robot, spec: str) -> list[str]:
    """Joint names, in model order, of a joint set: ``upper-body``, ``arms``, group names joined by
    ``+`` (``arms+torso``), or a comma-separated list of joint names."""
    groups = robot.profile.groups
    chosen: set[str] = set()
    if "," in spec or spec in robot.joint_names:
        names = [n.strip() for n in spec.split(",") if n.strip()]
        bad = [n for n in names if n not in robot.joint_names]
        if bad:
            raise OptionError(f"joints {bad} are not actuated joints of {robot.name}")
        chosen = set(names)
    else:
        for part in spec.split("+"):
            part = part.strip()
            if part in JOINT_SETS:
                for g in JOINT_SETS[part]:
                    chosen |= set(groups.get(g, []))
            elif part in groups:
                chosen |= set(groups[part])
            else:
                options = sorted(set(JOINT_SETS) | set(groups))
                raise OptionError(f"unknown joint set {part!r} (use {', '.join(options)}, or joint names with commas)")
    names = [n for n in robot.joint_names if n in chosen]
    if not names:
        raise OptionError(f"joint set {spec!r} is empty for {robot.name}")
    return names


@dataclass(frozen=True)
class ReachOptions:
    """Settings of a :class:`ReachingTask`.

    Attributes:
        effector: effector name or frame (:data:`EFFECTORS`).
        joints: the learnt joint set (:func:`select_joints`).
        weights: cost weights.
        rate: rollout sample rate, Hz (None: the demonstration's).
        n_basis: Gaussians per DMP; formulation and fit method: see :func:`retarget.learn.dmp.fit`.
        stability_eps: eps of f_stab, m.
        exploration_std: initial exploration per learnt joint, as an angle (rad): the arm joints,
            then the others (torso, head), as in the paper; the weights' standard
            deviations are scaled so that each moves its joint by about that angle times
            ``weight_exploration`` (:meth:`retarget.learn.dmp.Dmp.weight_sensitivity`).
        weight_exploration: factor on the weights' exploration relative to the goals' (1: each
            weight can move its joint as far as the goal's exploration does). The weights change the
            shape without moving the final pose; with too little of their exploration (0.03 was
            the earlier default) the learner improves balance by shifting the goals, i.e. the whole
            motion, and pays in reaching accuracy (wave clip, 60 updates: 13-22 mm left against
            0.2-5 mm with 1.0).
        limit_margin: position limits this far (rad) inside the URDF range for the limit cost.
        velocity_factor: velocity limits as a fraction of the URDF's for the limit cost.
        frames: (start, stop) frame window of the demonstration (Python slice bounds), or None.
        lower_body: what the base and the joints that are not learnt do: ``"balanced"`` (default:
            frame by frame as the two-task IK balances the DMP reproduction of the demonstration,
            see the module docstring), ``"initial"`` (held at the demonstration's first frame, as in
            the paper), ``"final"`` (held at its last frame), or ``"demo"`` (the demonstration's
            values frame by frame).
        exploration: ``"task"`` or ``"joint"``: the shape of the initial exploration of the goals
            (:meth:`ReachingTask.initial_covariance`).
        task_exploration: (m, rad) how far the ``"task"`` exploration moves the effector's final
            position and orientation.
        forcing_scaling: replaces the formulation's forcing-term scaling (``"amplitude"``: fixed
            per joint at the fit, so a rollout is affine in the parameters); None keeps it.
        warm_start_margin: (rad, fraction) how far inside the cost's position and velocity limits
            the warm start puts the rollout (:meth:`ReachingTask.adapted_parameters`), so that the first
            explorations do not start on a limit.
        min_goal_amplitude: with goal scaling, joints that move less than this (rad, |g - y0|) get a
            fixed forcing-term scale (:func:`retarget.learn.dmp.fit`), so that exploring their goal cannot
            multiply their forcing term.
        twist_radius: the balance IK's twist bound for the lower body
            (:class:`ik.balance.BalanceOptions`); default None: the lever between the feet only. With
            the TALOS profile's 0.01 m the IK switches between the two bounds from frame to frame and
            the wave's hand-10-cm-lower goal ended 20 mm off on both seeds (2.7 mm without it).
    """

    effector: str = "right_hand"
    joints: str = "upper-body"
    weights: CostWeights = field(default_factory=CostWeights)
    rate: float | None = 100.0
    n_basis: int = 20
    formulation: str = "ijspeert2013"
    fit_method: str = "batch"
    stability_eps: float = 0.01
    exploration_std: tuple[float, float] = (0.02, 0.005)
    weight_exploration: float = 1.0
    limit_margin: float = 0.01
    velocity_factor: float = 0.95
    frames: tuple[int | None, int | None] | None = None
    lower_body: str = "balanced"
    forcing_scaling: str | None = "amplitude"
    min_goal_amplitude: float = 0.1
    exploration: str = "task"
    task_exploration: tuple[float, float] = (0.02, 0.02)
    warm_start_margin: tuple[float, float] = (0.002, 0.0)
    twist_radius: float | str | None = None


LOWER_BODY_MODES = ("balanced", "initial", "final", "demo")


@dataclass
class Evaluation:
    """Rollouts of K parameter vectors.

    Attributes:
        terms: unweighted cost terms, each (K,) (only those computed).
        total: (K,) weighted sum.
        zmp: (K, T, 2) multibody ZMP, m; effector_position (K, 3) m, effector_orientation (K, 4) x,y,z,w at T.
        zmp_centre_distance: (K,) mean distance of the ZMP from the polygon centre, m.
        zmp_margin: (K,) smallest signed distance of the ZMP to the polygon border (positive inside), m.
    """

    terms: dict[str, np.ndarray]
    total: np.ndarray
    zmp: np.ndarray
    effector_position: np.ndarray
    effector_orientation: np.ndarray
    zmp_centre_distance: np.ndarray
    zmp_margin: np.ndarray


class ReachingTask:
    """The reaching-with-balance learning problem for one demonstration and one goal.

    Args:
        robot: the robot of the demonstration.
        demo: the stabilised demonstration.
        goal_position: (3,) world, m; default the demonstration's final effector position plus
            ``goal_offset``.
        goal_orientation: (4,) x, y, z, w, world; default the demonstration's final effector orientation.
        options: :class:`ReachOptions`.
        goal_offset: (3,) m, added to the demonstration's final effector position when
            ``goal_position`` is not given (default zero).

    Attributes:
        dmp: the DMPs fitted to the demonstration's learnt joints.
        times: (T,) rollout times, s; fps: the rollout rate, Hz.
        joint_names: (J,) learnt joints; barrier: f_stab of the demonstration's support polygon.
        demo_final_position (3,), demo_final_orientation (4,): the demonstration's final effector pose.
    """

    def __init__(self, robot: Robot, demo: Trajectory, goal_position: np.ndarray | None = None,
                 goal_orientation: np.ndarray | None = None, options: ReachOptions | None = None,
                 goal_offset: np.ndarray | None = None):
        opts = options or ReachOptions()
        self.robot, self.options = robot, opts
        if demo.robot != robot.name or list(demo.joint_names) != list(robot.joint_names):
            raise OptionError(f"the demonstration is for {demo.robot!r} with {len(demo.joint_names)} joints, "
                              f"not for {robot.name!r} with {len(robot.joint_names)}")
        if opts.frames is not None:
            demo = _window(demo, *opts.frames)
        if demo.n_frames < 4:
            raise OptionError(f"the demonstration has {demo.n_frames} frames; at least 4 are needed")
        self.demo = demo
        model = robot.model
        self.model, self.data = model, model.createData()
        self.joint_names = select_joints(robot, opts.joints)
        cols = np.array([robot.joint_index(n) for n in self.joint_names])
        self._iq, self._iv = robot.idx_q[cols], robot.idx_v[cols]
        self.effector = effector_frame(robot, opts.effector)
        self._fid = model.getFrameId(self.effector)

        # demonstration on the rollout grid
        demo_times = np.arange(demo.n_frames) / demo.fps
        duration = float(demo_times[-1])
        rate = demo.fps if opts.rate is None else float(opts.rate)
        if not rate > 0:
            raise OptionError(f"rollout rate must be > 0 Hz, got {rate}")
        n = max(int(round(duration * rate)) + 1, 2)
        self.times = np.linspace(0.0, duration, n)
        self.fps = (n - 1) / duration
        if opts.lower_body not in LOWER_BODY_MODES:
            raise OptionError(f"lower_body must be one of {', '.join(LOWER_BODY_MODES)}, got {opts.lower_body!r}")
        self._q = _resample_configurations(demo, demo_times, self.times)
        self.demo_joints = self._q[:, self._iq].copy()                 # (T, J) the demonstration, learnt joints

        # DMPs of the learnt joints, fitted on the demonstration's own samples
        demo_cols = demo.joint_positions[:, cols]
        form = formulation(opts.formulation)
        if opts.forcing_scaling is not None and form.scaling != "none":
            form = replace(form, scaling=opts.forcing_scaling)
        self.dmp: Dmp = fit(demo_cols, demo_times, self.joint_names, n_basis=opts.n_basis, form=form,
                            method=opts.fit_method, min_amplitude=opts.min_goal_amplitude)

        # the base and the joints that are not learnt
        self._cols = cols
        self._q_demo = self._q.copy()
        self._held = np.setdiff1d(np.arange(model.nq), self._iq)
        if opts.lower_body == "balanced":
            self.balance_lower_body()
        else:
            if opts.lower_body in ("initial", "final"):
                self._q[:, self._held] = self._q[0 if opts.lower_body == "initial" else -1, self._held]
            self._set_motion()

        # limits of the learnt joints
        self._lower = robot.lower[cols] + opts.limit_margin
        self._upper = robot.upper[cols] - opts.limit_margin
        self._vmax = robot.velocity_limit[cols] * opts.velocity_factor
        self.barrier = StabilityBarrier.of(demo.support_polygon, opts.stability_eps)

        pin.framesForwardKinematics(model, self.data, demo.configurations()[-1])   # the demonstration itself
        final = self.data.oMf[self._fid]
        self.demo_final_position = final.translation.copy()
        self.demo_final_orientation = pin.Quaternion(final.rotation).coeffs().copy()
        if goal_position is not None and goal_offset is not None:
            raise OptionError("give a goal position or a goal offset, not both")
        if goal_position is not None:
            self.goal_position = np.asarray(goal_position, dtype=float).reshape(3)
        else:
            offset = np.zeros(3) if goal_offset is None else np.asarray(goal_offset, dtype=float).reshape(3)
            self.goal_position = self.demo_final_position + offset
        if not np.all(np.isfinite(self.goal_position)):
            raise OptionError("the goal position must be finite")
        self.goal_orientation = (self.demo_final_orientation.copy() if goal_orientation is None
                                 else _unit_quaternion(goal_orientation))
        self.weights = opts.weights
        self._fk_data = model.createData()
        g = self.goal_orientation
        self._goal_rotation = pin.Quaternion(g[3], g[0], g[1], g[2]).toRotationMatrix()

    # -- parameters ----------------------------------------------------------------------------------
    @property
    def n_parameters(self) -> int:
        return self.dmp.n_parameters

    def initial_parameters(self) -> np.ndarray:
        """(P,) the DMP parameters fitted to the demonstration."""
        return self.dmp.parameters()

    def parameter_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(P,) lower and upper bounds: goals inside the (margin-reduced) joint limits, weights free."""
        lower = np.full(self.n_parameters, -np.inf)
        upper = np.full(self.n_parameters, np.inf)
        goal = self.dmp.goal_mask()
        lower[goal], upper[goal] = self._lower, self._upper
        return lower, upper

    def initial_covariance(self, theta: np.ndarray | None = None) -> np.ndarray:
        """(P, P) initial exploration covariance (see :class:`ReachOptions`).

        ``exploration="joint"``: diagonal, the goal of each learnt joint with the standard deviation
        ``exploration_std`` gives it (arm joints, other joints: torso, head).
        ``exploration="task"`` (default): the goals of the joints that carry the effector explore
        so that the effector's final pose moves by about ``task_exploration`` (m, rad) in every
        direction: Sigma_goals = (Jw^T Jw + diag(1 / sigma_q^2))^-1, with Jw the effector's frame
        Jacobian at the end of the rollout of ``theta`` (default the demonstration's; world-aligned, position rows divided by the
        position scale, rotation rows by the rotation scale) and sigma_q the joint-space values of
        ``exploration_std`` for the directions the pose does not see. The other joints' goals are
        independent with the second ``exploration_std``.
        Weights: independent, each with the standard deviation that moves its joint by
        ``weight_exploration`` times that joint's goal standard deviation; basis functions that can
        move their joint by less than 1 % of the joint's most effective one do not explore.
        """
        opts = self.options
        arm_std, other_std = opts.exploration_std
        chain = set(self.effector_chain())
        arms = set(self.robot.profile.groups.get("arms", []))
        joint_std = np.array([arm_std if n in arms else other_std for n in self.joint_names])
        goal_cov = np.diag(joint_std**2)
        if opts.exploration == "task":
            on_chain = np.array([n in chain for n in self.joint_names])
            q_end, _ = self.configurations(self.initial_parameters() if theta is None else theta)
            data = self.model.createData()
            jac = pin.computeFrameJacobian(self.model, data, q_end[-1], self._fid, pin.LOCAL_WORLD_ALIGNED)
            pos_scale, rot_scale = opts.task_exploration
            jw = np.vstack([jac[:3] / pos_scale, jac[3:] / rot_scale])[:, self._iv[on_chain]]
            block = np.linalg.inv(jw.T @ jw + np.diag(1.0 / joint_std[on_chain] ** 2))
            goal_cov[np.ix_(on_chain, on_chain)] = block
        elif opts.exploration != "joint":
            raise OptionError(f"exploration must be task or joint, got {opts.exploration!r}")
        goal_std = np.sqrt(np.diag(goal_cov))
        sens = self.dmp.weight_sensitivity(self.times)                    # (J, N) rad per unit weight
        live = sens >= 0.01 * sens.max(axis=1, keepdims=True)             # bases that can move their joint
        w_std = np.where(live, opts.weight_exploration * goal_std[:, None] / np.where(live, sens, 1.0), 0.0)
        n_j, n_b = len(self.joint_names), self.dmp.n_basis + 1
        cov = np.zeros((n_j * n_b, n_j * n_b))
        weights = np.zeros((n_j, n_b), dtype=bool)
        weights[:, :-1] = True
        idx_w = np.flatnonzero(weights.ravel())
        cov[idx_w, idx_w] = (w_std**2).ravel()
        goals = np.arange(n_j) * n_b + n_b - 1
        cov[np.ix_(goals, goals)] = goal_cov
        return cov

    def balance_lower_body(self, theta: np.ndarray | None = None) -> None:
        """Make the base and the joints that are not learnt balance the rollout of theta (P,).

        Default theta: the demonstration's DMPs (what the task starts with, ``lower_body="balanced"``).
        The two-task IK (:func:`ik.balance.track`) tracks the rollout's learnt joints and the
        demonstration's other joints, feet fixed; its base and non-learnt joints replace the task's
        (every later rollout uses them). The learnt joints' rollout itself is not changed.
        """
        self._q[:, self._held] = self._rebalanced(self._cols, theta)[:, self._held]
        self._set_motion()

    def _set_motion(self) -> None:
        """Velocities, accelerations and base placements of the held configurations (after a change)."""
        self._v, self._a = finite_difference_motion(self.model, self._q, self.fps)
        rot = np.array([pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix() for q in self._q])
        self._base_rotation, self._base_position = rot, self._q[:, :3].copy()

    def _rebalanced(self, cols: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """Configurations (T, nq) of the two-task IK tracking the rollout of theta (default the DMP
        reproduction) on the learnt joints and the demonstration's other joints, feet fixed, from the
        demonstration's first frame."""
        from ik.balance import BalanceOptions, track

        robot = self.robot
        roll = self.dmp.integrate(self.times, theta)
        targets = robot.joint_positions(self._q_demo).copy()
        velocities = np.gradient(targets, self.times, axis=0)
        targets[:, cols], velocities[:, cols] = roll.positions, roll.velocities
        rot = np.array([pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix() for q in self._q_demo])
        start = self._q_demo[0].copy()
        start[robot.idx_q] = targets[0]
        return track(robot, targets, velocities, self.fps, base_orientations=rot, q_start=start,
                     options=BalanceOptions(twist_radius=self.options.twist_radius)).configurations

    def warm_start(self, rounds: int = 2) -> np.ndarray:
        """(P,) the start of learning: the goal-adapted DMPs (:meth:`adapted_parameters`) with a lower
        body that balances them.

        With ``lower_body="balanced"``, each round re-solves the base and legs for the adapted motion
        (:meth:`balance_lower_body`: a goal far from the demonstration's can need the torso to lean,
        which the demonstration's legs do not compensate: wave clip, hand 10 cm lower, ZMP up to 21 mm
        outside the polygon otherwise) and adapts the goals again to the moved base; the other
        lower-body modes adapt once. The task's lower body is changed in place.
        """
        theta = self.adapted_parameters()
        if self.options.lower_body != "balanced":
            return theta
        for _ in range(max(rounds, 0)):
            self.balance_lower_body(theta)
            theta = self.adapted_parameters()
        return theta

    def effector_chain(self) -> list[str]:
        """Actuated joints between the root and the effector frame, root first."""
        model = self.model
        joint = model.frames[self._fid].parentJoint
        chain = []
        while joint > 0:
            chain.append(model.names[joint])
            joint = model.parents[joint]
        return [n for n in reversed(chain) if n in self.robot.joint_names]

    def _pose_residual(self, q_final: np.ndarray) -> np.ndarray:
        """[position error (m); orientation error (rad) x w_ori / w_pos] of a final configuration."""
        w = self.weights
        ratio = w.ori / w.pos if w.pos > 0 else 1.0
        data = self._fk_data
        pin.framesForwardKinematics(self.model, data, q_final)
        m = data.oMf[self._fid]
        return np.concatenate([m.translation - self.goal_position, ratio * pin.log3(m.rotation @ self._goal_rotation.T)])

    def _chain_goals(self) -> np.ndarray:
        """Parameter indices (C,) of the goals of the learnt joints that carry the effector."""
        n_b = self.dmp.n_basis + 1
        chain = [self.joint_names.index(n) for n in self.effector_chain() if n in self.joint_names]
        return np.array(chain, dtype=int) * n_b + n_b - 1

    def goal_reachability(self) -> dict[str, float]:
        """How closely a static posture reaches the goal pose within the joint limits.

        Bounded least squares over the goals of the learnt joints that carry the effector, posed at
        the end of the demonstration, on :meth:`_pose_residual` (the cost's relative weighting of
        position and orientation). More than a few mm left means that no motion of those joints
        reaches the goal without leaving the limits.

        Returns:
            ``position_mm`` and ``orientation_rad`` of the best static posture found.
        """
        from scipy.optimize import least_squares

        idx = self._chain_goals()
        lower, upper = self.parameter_bounds()
        q0 = self._q[-1].copy()
        q0[self._iq] = self.dmp.goal
        cols = self._iq[idx // (self.dmp.n_basis + 1)]

        def residual(x):
            q = q0.copy()
            q[cols] = x
            return self._pose_residual(q)

        fit = least_squares(residual, q0[cols], bounds=(lower[idx], upper[idx]), xtol=1e-10, ftol=1e-12)
        return self._pose_figures(residual(fit.x))

    def _pose_figures(self, r: np.ndarray) -> dict[str, float]:
        w = self.weights
        ratio = w.ori / w.pos if w.pos > 0 else 1.0
        return {"position_mm": 1e3 * float(np.linalg.norm(r[:3])), "orientation_rad": float(np.linalg.norm(r[3:]) / ratio)}

    def adapted_parameters(self, theta: np.ndarray | None = None, limits: bool = True) -> np.ndarray:
        """theta adapted so that its rollout ends on the goal pose, inside the joint limits: the warm start.

        The DMPs' own generalisation, a new goal with (almost) the same shape, found by regularised
        least squares on the parameters that can serve it: first the goals of the learnt joints that
        carry the effector; then, with ``limits`` and where some joint still leaves its limits, those
        goals together with the weights of the joints concerned. Residuals (dimensionless):

        * the final effector pose error (:meth:`_pose_residual`, m and weighted rad) / 0.01 mm;
        * with ``limits``, per joint, the root sum of squares over the samples of its excess over the
          position limits tightened by a further ``warm_start_margin[0]`` (rad) and over the velocity
          limits scaled by ``1 - warm_start_margin[1]`` (relative excess), / 1e-3: below the pose, as
          an excess that the start forces (a joint starting on its limit) must not cost reaching accuracy;
        * the change of each goal, and of each weight as the largest angle it moves its joint by
          (:meth:`retarget.learn.dmp.Dmp.weight_sensitivity`), divided by the joint's ``exploration_std``: the
          smallest change in that metric wins, so the torso and head (smaller ``exploration_std``)
          move four times less than the arm instead of, say, bending the torso forward to lower the hand.

        A rollout is affine in the parameters (constant forcing-term scale), so positions and
        velocities are a fixed matrix times the change; the Jacobian of the pose is the frame
        Jacobian at the final configuration (exact, no finite differences).

        Args:
            theta: (P,) the start (default the demonstration's parameters).
            limits: also keep the rollout inside the limits (otherwise only the chain goals move).

        Returns:
            (P,) the adapted parameters.
        """
        opts = self.options
        theta = self.initial_parameters() if theta is None else np.asarray(theta, dtype=float).copy()
        lo_p, hi_p = self.parameter_bounds()
        theta = np.clip(theta, lo_p, hi_p)
        n_b = self.dmp.n_basis + 1
        chain = np.array([self.joint_names.index(n) for n in self.effector_chain() if n in self.joint_names], dtype=int)
        pos_margin, vel_margin = opts.warm_start_margin
        # the start y0 is not a parameter: where it lies beyond the tightened limits, they give way to it
        lower = np.minimum(self._lower + pos_margin, self.dmp.y0)
        upper = np.maximum(self._upper - pos_margin, self.dmp.y0)
        vmax = np.maximum(self._vmax * (1.0 - vel_margin), np.abs(self.dmp.yd0))
        joint_std = self._joint_std()
        sens = self.dmp.weight_sensitivity(self.times)                          # (J, N) rad per unit weight
        goals = chain * n_b + n_b - 1
        out = self._adapt(theta, goals, limits, lower, upper, vmax, joint_std, sens)
        if limits:
            roll = self.dmp.integrate(self.times, out)
            excess = limit_cost(roll.positions, roll.velocities, lower, upper, vmax, per_joint=True)
            bad = np.flatnonzero(excess > 1e-6)
            if len(bad):
                # the goals alone cannot keep these joints inside: let their weights help as well
                live = sens >= 0.01 * sens.max(axis=1, keepdims=True)
                weights = np.concatenate([j * n_b + np.flatnonzero(live[j]) for j in bad])
                out = self._adapt(theta, np.concatenate([goals, weights]), limits, lower, upper, vmax, joint_std, sens)
        return out

    def _adapt(self, theta: np.ndarray, idx: np.ndarray, limits: bool, lower: np.ndarray, upper: np.ndarray,
               vmax: np.ndarray, joint_std: np.ndarray, sens: np.ndarray) -> np.ndarray:
        """The least-squares problem of :meth:`adapted_parameters` on the parameters ``idx`` (V,) of theta (P,).

        ``lower``, ``upper``, ``vmax`` (J,): the limits to keep to (rad, rad/s); ``joint_std`` (J,) rad;
        ``sens`` (J, N) rad per unit weight.
        """
        from scipy.optimize import least_squares

        n_b = self.dmp.n_basis + 1
        lo_p, hi_p = self.parameter_bounds()
        base = self.dmp.integrate(self.times, theta)
        chain = np.array([self.joint_names.index(n) for n in self.effector_chain() if n in self.joint_names], dtype=int)
        n_var = len(idx)
        joint_of = idx // n_b
        is_goal = (idx % n_b) == n_b - 1
        # metric of a unit change of each variable, rad of its joint / the joint's exploration std
        unit = np.where(is_goal, 1.0, sens[joint_of, np.where(is_goal, 0, idx % n_b)]) / joint_std[joint_of]

        # affine rollout: positions(x) = P0 + sum_i x_i dP_i on the joints that have variables
        probes = np.broadcast_to(theta, (n_var, len(theta))).copy()
        probes[np.arange(n_var), idx] += 1.0
        moved = self.dmp.integrate(self.times, probes)
        cols = np.unique(np.append(joint_of, chain))
        d_pos = moved.positions[..., cols] - base.positions[..., cols]         # (n_var, T, C)
        d_vel = moved.velocities[..., cols] - base.velocities[..., cols]
        p0, v0 = base.positions[:, cols], base.velocities[:, cols]
        hi_c, lo_c, vm_c = upper[cols], lower[cols], vmax[cols]
        end_rows = d_pos[:, -1, :].T                                            # (C, n_var) final positions
        end0 = base.positions[-1].copy()
        q_end = self._q[-1].copy()
        tol_pose, tol_limit = 1e-5, 1e-3
        w = self.weights
        ratio = w.ori / w.pos if w.pos > 0 else 1.0
        data = self._fk_data
        model = self.model

        def final_configuration(x):
            q = q_end.copy()
            end = end0.copy()
            end[cols] += end_rows @ x
            q[self._iq] = end
            return q

        def excess(x):
            """Per-sample limit excesses (T, C) and their derivatives (V, T, C) at x."""
            p = p0 + np.tensordot(x, d_pos, axes=1)
            v = v0 + np.tensordot(x, d_vel, axes=1)
            e = np.maximum(p - hi_c, 0.0) + np.maximum(lo_c - p, 0.0) + np.maximum(np.abs(v) - vm_c, 0.0) / vm_c
            sign_p = (p > hi_c).astype(float) - (p < lo_c)
            sign_v = np.where(np.abs(v) > vm_c, np.sign(v), 0.0) / vm_c
            return e, d_pos * sign_p + d_vel * sign_v

        def fun(x):
            q = final_configuration(x)
            parts = [self._pose_residual(q) / tol_pose, unit * x]
            if limits:
                # one residual per joint: the root sum of squares of its excesses over all samples
                parts.append(np.sqrt(np.sum(excess(x)[0] ** 2, axis=0)) / tol_limit)
            return np.concatenate(parts)

        def jac(x):
            q = final_configuration(x)
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            frame_jac = pin.getFrameJacobian(model, data, self._fid, pin.LOCAL_WORLD_ALIGNED)
            m = data.oMf[self._fid]
            rel = m.rotation @ self._goal_rotation.T
            rot = ratio * pin.Jlog3(rel) @ rel.T @ frame_jac[3:]
            full = np.vstack([frame_jac[:3], rot])[:, self._iv]                 # (6, J) per learnt joint
            parts = [full[:, cols] @ end_rows / tol_pose, np.diag(unit)]
            if limits:
                e, de = excess(x)
                norm = np.sqrt(np.sum(e**2, axis=0))                             # (C,)
                grad = np.einsum("tc,vtc->cv", e, de) / np.where(norm > 0, norm, 1.0)[:, None]
                parts.append(grad / tol_limit)
            return np.vstack(parts)

        fit = least_squares(fun, np.zeros(n_var), jac=jac, bounds=(lo_p[idx] - theta[idx], hi_p[idx] - theta[idx] + 1e-12),
                            method="trf", xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=100)
        out = theta.copy()
        out[idx] += fit.x
        return out

    def _joint_std(self) -> np.ndarray:
        """(J,) the initial exploration std of each learnt joint's goal: arm joints, the others (rad)."""
        arm_std, other_std = self.options.exploration_std
        arms = set(self.robot.profile.groups.get("arms", []))
        return np.array([arm_std if n in arms else other_std for n in self.joint_names])

    # -- rollouts ----------------------------------------------------------------------------------
    def evaluate(self, thetas: np.ndarray, terms: str = "weighted") -> Evaluation:
        """Roll out K parameter vectors (K, P) (or one (P,)) and cost them.

        Args:
            terms: ``"weighted"`` computes only the terms with a non-zero weight (faster: DTW is the
                slow one), ``"all"`` every term.
        """
        thetas = np.atleast_2d(np.asarray(thetas, dtype=float))
        k_count, n = len(thetas), len(self.times)
        roll = self.dmp.integrate(self.times, thetas)                    # (K, T, J)
        model, data = self.model, self.data
        q, v, a = self._q.copy(), self._v.copy(), self._a.copy()
        wrench = np.empty((k_count, n, 6))
        ee_pos = np.empty((k_count, 3))
        ee_quat = np.empty((k_count, 4))
        rnea = pin.rnea
        for k in range(k_count):
            q[:, self._iq] = roll.positions[k]
            v[:, self._iv] = roll.velocities[k]
            a[:, self._iv] = roll.accelerations[k]
            w = wrench[k]
            for t in range(n):
                w[t] = rnea(model, data, q[t], v[t], a[t])[:6]
            pin.forwardKinematics(model, data, q[-1])
            pin.updateFramePlacement(model, data, self._fid)
            placement = data.oMf[self._fid]
            ee_pos[k] = placement.translation
            ee_quat[k] = pin.Quaternion(placement.rotation).coeffs()
        zmp = self._zmp_of(wrench)
        need = {name for name, w in self.weights.as_dict().items() if w != 0.0} if terms == "weighted" else None
        out: dict[str, np.ndarray] = {}
        if need is None or "stab" in need:
            out["stab"] = self.barrier.cost(zmp)
        if need is None or "pos" in need:
            out["pos"] = position_error(ee_pos, self.goal_position)
        if need is None or "ori" in need:
            out["ori"] = orientation_error(ee_quat, self.goal_orientation)
        if need is None or "traj" in need:
            out["traj"] = np.atleast_1d(trajectory_similarity(roll.positions, self.demo_joints))
        if need is None or "acc" in need:
            out["acc"] = acceleration_cost(roll.accelerations)
        if need is None or "limit" in need:
            out["limit"] = limit_cost(roll.positions, roll.velocities, self._lower, self._upper, self._vmax)
        flat = zmp.reshape(-1, 2)
        margin = signed_distance(flat, self.barrier.polygon).reshape(k_count, n).min(axis=1)
        centre = np.linalg.norm(zmp - self.barrier.centre, axis=-1).mean(axis=1)
        return Evaluation(terms=out, total=total(out, self.weights) * np.ones(k_count), zmp=zmp,
                          effector_position=ee_pos, effector_orientation=ee_quat,
                          zmp_centre_distance=centre, zmp_margin=margin)

    def _zmp_of(self, wrench: np.ndarray) -> np.ndarray:
        """ZMP (K, T, 2) on z = 0 from base-frame ground wrenches (K, T, 6) [f, n] at the base origin."""
        rot, pos = self._base_rotation, self._base_position
        force = np.einsum("tij,ktj->kti", rot, wrench[..., :3])
        moment = np.einsum("tij,ktj->kti", rot, wrench[..., 3:]) + np.cross(pos, force)
        return np.stack([-moment[..., 1] / force[..., 2], moment[..., 0] / force[..., 2]], axis=-1)

    def cost(self, thetas: np.ndarray) -> np.ndarray:
        """(K,) total costs of parameter vectors (K, P): the batched cost for :func:`retarget.learn.pibb.optimise`."""
        return self.evaluate(thetas).total

    def report(self, theta: np.ndarray) -> tuple[float, dict[str, Any]]:
        """Cost of one parameter vector and its figures (all terms), for the learning curve."""
        ev = self.evaluate(theta, terms="all")
        w = self.weights.as_dict()
        terms = {k: float(v[0]) for k, v in ev.terms.items()}
        info = {
            "cost": float(ev.total[0]),
            "terms": terms,
            "weighted": {k: w[k] * v for k, v in terms.items()},
            "position_error_mm": 1e3 * terms["pos"],
            "orientation_error_rad": terms["ori"],
            "zmp_centre_distance_mm": 1e3 * float(ev.zmp_centre_distance[0]),
            "zmp_margin_min_mm": 1e3 * float(ev.zmp_margin[0]),
            "zmp_inside": bool(ev.zmp_margin[0] > 0),
        }
        return float(ev.total[0]), info

    # -- the learnt motion -------------------------------------------------------------------------
    def configurations(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Configurations (T, nq) and velocities (T, nv) of the rollout of theta (P,)."""
        roll = self.dmp.integrate(self.times, theta)
        q, v = self._q.copy(), self._v.copy()
        q[:, self._iq] = roll.positions
        v[:, self._iv] = roll.velocities
        return q, v

    def trajectory(self, theta: np.ndarray, metadata: dict[str, Any] | None = None) -> Trajectory:
        """The rollout of theta as a standard :class:`Trajectory` (CoM, multibody ZMP and polygon recomputed)."""
        robot, model = self.robot, self.model
        q, v = self.configurations(theta)
        data = model.createData()
        com = np.array([pin.centerOfMass(model, data, qk) for qk in q])
        zmp = trajectory_zmp(model, q, self.fps)
        traj = Trajectory(fps=self.fps, robot=robot.name, joint_names=list(robot.joint_names),
                          base_position=q[:, :3].copy(), base_orientation=q[:, 3:7].copy(),
                          joint_positions=robot.joint_positions(q).copy(), joint_velocities=v[:, robot.idx_v].copy(),
                          com=com, zmp=zmp, support_polygon=self.demo.support_polygon.copy(), metadata={})
        traj.metadata = {**(metadata or {}), "summary": self.summary(traj)}
        return traj

    def summary(self, traj: Trajectory) -> dict[str, Any]:
        """Figures of a learnt trajectory: reaching errors, ZMP, limits, sole drift."""
        robot, model = self.robot, self.model
        data = model.createData()
        qs = traj.configurations()
        pin.framesForwardKinematics(model, data, qs[-1])
        final = data.oMf[self._fid]
        quat = pin.Quaternion(final.rotation).coeffs()
        margin = signed_distance(traj.zmp, traj.support_polygon)
        centre = np.linalg.norm(traj.zmp - self.barrier.centre, axis=1)
        drift = 0.0
        pin.framesForwardKinematics(model, data, qs[0])
        start = {s: data.oMf[f].translation.copy() for s, f in robot.sole_frame_ids.items()}
        for qk in qs:
            pin.framesForwardKinematics(model, data, qk)
            for s, f in robot.sole_frame_ids.items():
                drift = max(drift, float(np.linalg.norm(data.oMf[f].translation - start[s])))
        qj = traj.joint_positions
        return {
            "frames": traj.n_frames, "duration_s": traj.n_frames / traj.fps, "fps": traj.fps,
            "effector": self.effector,
            "goal_position": self.goal_position.tolist(), "goal_orientation": self.goal_orientation.tolist(),
            "final_position": final.translation.tolist(), "final_orientation": quat.tolist(),
            "position_error_mm": 1e3 * float(position_error(final.translation, self.goal_position)),
            "orientation_error_rad": float(orientation_error(quat, self.goal_orientation)),
            "zmp_margin_min_mm": 1e3 * float(margin.min()), "zmp_margin_mean_mm": 1e3 * float(margin.mean()),
            "zmp_inside_all_frames": bool(np.all(margin > 0)),
            "zmp_centre_distance_mean_mm": 1e3 * float(centre.mean()),
            "zmp_centre_distance_max_mm": 1e3 * float(centre.max()),
            "position_limit_violations": int(np.sum((qj < robot.lower - 1e-9) | (qj > robot.upper + 1e-9))),
            "velocity_limit_violations": int(np.sum(np.abs(traj.joint_velocities) > robot.velocity_limit + 1e-9)),
            "sole_drift_mm": 1e3 * drift,
        }


@dataclass
class ReachResult:
    """A learning run: the task, the PI^BB history, the final parameters, their figures and trajectory."""

    task: ReachingTask
    history: History
    theta: np.ndarray
    final: dict[str, Any]
    trajectory: Trajectory
    seconds: float
    converged_update: int | None = None

    def learnt_dmp(self) -> Dmp:
        return self.task.dmp.with_parameters(self.theta)


def tolerance_update(history: History, position_mm: float = 5.0, orientation_rad: float = 0.02) -> int | None:
    """First update from which the mean stays within the reaching tolerances with the ZMP inside, or None."""
    ok = np.array([i.get("position_error_mm", np.inf) <= position_mm and i.get("orientation_error_rad", np.inf)
                   <= orientation_rad and i.get("zmp_inside", False) for i in history.mean_info])
    for u in range(len(ok)):
        if ok[u:].all():
            return u
    return None


def learn_reach(task: ReachingTask, options: PibbOptions | None = None, seed: int = 0,
                warm_start: bool = True, callback=None) -> ReachResult:
    """Run PI^BB-CMA on a reaching task from the demonstration's DMP parameters.

    Args:
        task: the task.
        options: PI^BB settings (default: 150 updates, 30 rollouts, h = 10, lambda = 0.3); goal
            bounds default to the task's (joint limits).
        seed: seed of the numpy Generator (the whole run is reproducible from it).
        warm_start: start from :meth:`ReachingTask.adapted_parameters` (the demonstration's DMPs with
            the effector joints' goals moved to the new goal pose) instead of the demonstration's
            own parameters (the paper's start).
        callback: called with (update, history) after every update.
    """
    opts = options or PibbOptions()
    if opts.lower is None and opts.upper is None:
        lower, upper = task.parameter_bounds()
        opts = replace(opts, lower=lower, upper=upper)
    started = time.perf_counter()
    demo_figures = task.report(task.initial_parameters())[1]
    start = task.warm_start() if warm_start else task.initial_parameters()
    history = optimise(task.cost, start, task.initial_covariance(start), opts,
                       rng=np.random.default_rng(seed), evaluate_mean=task.report, callback=callback)
    seconds = time.perf_counter() - started
    theta = history.final
    final = history.mean_info[-1]
    conv = tolerance_update(history)
    meta = {
        "source": task.demo.metadata.get("source"), "tool": "humanoid-retarget learn reach",
        "learning": {"seed": seed, "updates": opts.n_updates, "rollouts": opts.n_samples, "eliteness": opts.eliteness,
                     "covariance_rate": opts.covariance_rate, "diagonal": opts.diagonal, "seconds": seconds,
                     "converged_update": conv, "weights": task.weights.as_dict(), "warm_start": warm_start,
                     "demonstration": demo_figures,
                     "options": {k: v for k, v in asdict(task.options).items() if k != "weights"},
                     "initial": history.mean_info[0], "final": final},
    }
    traj = task.trajectory(theta, meta)
    return ReachResult(task=task, history=history, theta=theta, final=final, trajectory=traj, seconds=seconds,
                       converged_update=conv)


# ------------------------------------------------------------------------------------------------------
def _unit_quaternion(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float).reshape(4)
    norm = np.linalg.norm(q)
    if not norm > 1e-9:
        raise OptionError("goal orientation quaternion must be non-zero (x y z w)")
    return q / norm


def _window(demo: Trajectory, start: int | None, stop: int | None) -> Trajectory:
    sl = slice(start, stop)
    return Trajectory(fps=demo.fps, robot=demo.robot, joint_names=list(demo.joint_names),
                      base_position=demo.base_position[sl], base_orientation=demo.base_orientation[sl],
                      joint_positions=demo.joint_positions[sl], joint_velocities=demo.joint_velocities[sl],
                      com=demo.com[sl], zmp=demo.zmp[sl], support_polygon=demo.support_polygon,
                      metadata={**demo.metadata, "window": [start, stop]})


def _resample_configurations(demo: Trajectory, demo_times: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Demonstration configurations (T, nq) at ``times``: cubic splines of the base position and joints,
    and of the base orientation's rotation vector relative to the first frame."""
    if len(times) == demo.n_frames and np.allclose(times, demo_times):
        return demo.configurations().copy()
    joints = CubicSpline(demo_times, demo.joint_positions, axis=0)(times)
    position = CubicSpline(demo_times, demo.base_position, axis=0)(times)
    quats = demo.base_orientation
    r0 = pin.Quaternion(quats[0, 3], quats[0, 0], quats[0, 1], quats[0, 2]).toRotationMatrix()
    rotvec = np.array([pin.log3(r0.T @ pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix()) for q in quats])
    rv = CubicSpline(demo_times, rotvec, axis=0)(times)
    orient = np.array([pin.Quaternion(r0 @ pin.exp3(r)).coeffs() for r in rv])
    return np.hstack([position, orient, joints])
