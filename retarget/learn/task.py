"""The reaching-with-balance learning problem (paper section 4): its settings and its set-up.

A :class:`ReachingTask` encodes a stabilised demonstration's selected joints (default the upper
body) as DMPs, samples rollouts on a uniform time grid and puts them into configurations whose base
and other joints are held (:mod:`retarget.learn.motion`; feet fixed). Its jobs live in their own
modules, which its methods call: the warm start (:mod:`retarget.learn.adaptation`), the initial
exploration (:mod:`retarget.learn.exploration`), rollouts and their cost
(:mod:`retarget.learn.evaluation`), the learnt motion (:mod:`retarget.learn.motion`) and its summary
(:mod:`retarget.learn.summary`). Frames: world, z up, ground z = 0; lengths m, angles rad;
quaternions x, y, z, w. Design notes and measured alternatives: ``docs/learning.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin

from ik.robot import Robot
from retarget.errors import OptionError
from retarget.learn import adaptation, evaluation, exploration, motion
from retarget.learn.cost import CostWeights, StabilityBarrier
from retarget.learn.demonstration import frame_times, resample_configurations, rollout_times, window
from retarget.learn.dmp import Dmp, fit, formulation
from retarget.learn.evaluation import Evaluation
from retarget.learn.selection import effector_chain, effector_frame, select_joints
from retarget.learn.summary import learnt_summary
from retarget.trajectory import Trajectory

LOWER_BODY_MODES = ("balanced", "initial", "final", "demo")


@dataclass(frozen=True)
class ReachOptions:
    """Settings of a :class:`ReachingTask`.

    Attributes:
        effector: effector name or frame (:data:`retarget.learn.selection.EFFECTORS`).
        joints: the learnt joint set (:func:`retarget.learn.selection.select_joints`).
        weights: cost weights.
        rate: rollout sample rate, Hz (None: the demonstration's).
        n_basis: Gaussians per DMP; formulation and fit method: see :func:`retarget.learn.dmp.fit`.
        stability_eps: eps of f_stab, m.
        exploration_std: initial exploration per learnt joint, as an angle (rad): the arm joints,
            then the others (torso, head), as in the paper; the weights' standard deviations are
            scaled so that each moves its joint by about that angle times ``weight_exploration``
            (:meth:`retarget.learn.dmp.Dmp.weight_sensitivity`).
        weight_exploration: factor on the weights' exploration relative to the goals' (1: each
            weight can move its joint as far as the goal's exploration does). The weights change the
            shape without moving the final pose; with too little of their exploration the learner
            improves balance by shifting the goals, i.e. the whole motion, and pays in reaching accuracy.
        limit_margin: position limits this far (rad) inside the URDF range for the limit cost.
        velocity_factor: velocity limits as a fraction of the URDF's for the limit cost.
        frames: (start, stop) frame window of the demonstration (Python slice bounds), or None.
        lower_body: what the base and the joints that are not learnt do (:data:`LOWER_BODY_MODES`):
            ``"balanced"`` (default: frame by frame as the two-task IK balances the DMP
            reproduction of the demonstration, re-solved by the warm start for the goal-adapted
            motion), ``"initial"`` (held at the demonstration's first frame, as in the paper),
            ``"final"`` (held at its last frame), or ``"demo"`` (the demonstration's values frame by frame).
        exploration: ``"task"`` or ``"joint"``: the shape of the initial exploration of the goals
            (:func:`retarget.learn.exploration.initial_covariance`).
        task_exploration: (m, rad) how far the ``"task"`` exploration moves the effector's final
            position and orientation.
        forcing_scaling: replaces the formulation's forcing-term scaling (``"amplitude"``: fixed
            per joint at the fit, so a rollout is affine in the parameters); None keeps it.
        warm_start_margin: (rad, fraction) how far inside the cost's position and velocity limits
            the warm start puts the rollout (:mod:`retarget.learn.adaptation`), so that the first
            explorations do not start on a limit.
        min_goal_amplitude: with goal scaling, joints that move less than this (rad, |g - y0|) get a
            fixed forcing-term scale (:func:`retarget.learn.dmp.fit`), so that exploring their goal cannot
            multiply their forcing term.
        twist_radius: the balance IK's twist bound for the lower body
            (:class:`ik.balance.BalanceOptions`); default None: the lever between the feet only.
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
        joint_names: (J,) learnt joints; columns (J,): their indices in the robot's joint list;
            q_index (J,), v_index (J,): their entries in a configuration and a velocity.
        effector: the effector's model frame; frame_id: its id.
        demo: the demonstration (windowed); demo_configurations (T, nq): it on the rollout grid;
            demo_joints (T, J): its learnt joints there.
        held: the :class:`retarget.learn.motion.HeldMotion` every rollout starts from; held_index:
            the configuration entries it holds (base and joints that are not learnt).
        lower, upper (J,) rad, velocity_limit (J,) rad/s: the learnt joints' limits for the cost.
        barrier: f_stab of the demonstration's support polygon.
        demo_final_position (3,), demo_final_orientation (4,): the demonstration's final effector pose.
        goal_position (3,), goal_orientation (4,), goal_rotation (3, 3): the goal pose (world).
        weights: the cost weights; model, data: the robot's Pinocchio model and scratch data.
    """

    def __init__(self, robot: Robot, demo: Trajectory, goal_position: np.ndarray | None = None,
                 goal_orientation: np.ndarray | None = None, options: ReachOptions | None = None,
                 goal_offset: np.ndarray | None = None):
        opts = options or ReachOptions()
        self.robot, self.options = robot, opts
        self.demo = _checked_demo(robot, demo, opts.frames)
        self.model, self.data = robot.model, robot.model.createData()
        self.joint_names = select_joints(robot, opts.joints)
        self.columns = np.array([robot.joint_index(n) for n in self.joint_names])
        self.q_index, self.v_index = robot.idx_q[self.columns], robot.idx_v[self.columns]
        self.effector = effector_frame(robot, opts.effector)
        self.frame_id = self.model.getFrameId(self.effector)
        self.times, self.fps = rollout_times(self.demo, opts.rate)
        if opts.lower_body not in LOWER_BODY_MODES:
            raise OptionError(f"lower_body must be one of {', '.join(LOWER_BODY_MODES)}, "
                              f"got {opts.lower_body!r}")
        self.demo_configurations = resample_configurations(self.demo, self.times)
        self.demo_joints = self.demo_configurations[:, self.q_index].copy()
        self.dmp: Dmp = _fit_dmps(self.demo, self.columns, self.joint_names, opts)
        self.held_index = np.setdiff1d(np.arange(self.model.nq), self.q_index)
        self.held = motion.initial_held_motion(self)
        self.lower = robot.lower[self.columns] + opts.limit_margin
        self.upper = robot.upper[self.columns] - opts.limit_margin
        self.velocity_limit = robot.velocity_limit[self.columns] * opts.velocity_factor
        self.barrier = StabilityBarrier.of(self.demo.support_polygon, opts.stability_eps)
        self.weights = opts.weights
        self._set_goal(goal_position, goal_orientation, goal_offset)

    def _set_goal(self, position: np.ndarray | None, orientation: np.ndarray | None,
                  offset: np.ndarray | None) -> None:
        """The demonstration's final effector pose and the goal pose (see the class arguments)."""
        pin.framesForwardKinematics(self.model, self.data, self.demo.configurations()[-1])
        final = self.data.oMf[self.frame_id]
        self.demo_final_position = final.translation.copy()
        self.demo_final_orientation = pin.Quaternion(final.rotation).coeffs().copy()
        if position is not None and offset is not None:
            raise OptionError("give a goal position or a goal offset, not both")
        if position is not None:
            self.goal_position = np.asarray(position, dtype=float).reshape(3)
        else:
            shift = np.zeros(3) if offset is None else np.asarray(offset, dtype=float).reshape(3)
            self.goal_position = self.demo_final_position + shift
        if not np.all(np.isfinite(self.goal_position)):
            raise OptionError("the goal position must be finite")
        self.goal_orientation = (self.demo_final_orientation.copy() if orientation is None
                                 else _unit_quaternion(orientation))
        g = self.goal_orientation
        self.goal_rotation = pin.Quaternion(g[3], g[0], g[1], g[2]).toRotationMatrix()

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
        lower[goal], upper[goal] = self.lower, self.upper
        return lower, upper

    def effector_chain(self) -> list[str]:
        """Actuated joints between the root and the effector frame, root first."""
        return effector_chain(self.robot, self.frame_id)

    def initial_covariance(self, theta: np.ndarray | None = None) -> np.ndarray:
        """(P, P) the initial exploration covariance
        (:func:`retarget.learn.exploration.initial_covariance`)."""
        return exploration.initial_covariance(self, theta)

    # -- warm start ----------------------------------------------------------------------------------
    def balance_lower_body(self, theta: np.ndarray | None = None) -> None:
        """Make the base and the joints that are not learnt balance the rollout of theta (P,)
        (default the DMP reproduction); every later rollout uses them, the learnt joints' rollout is
        not changed (:func:`retarget.learn.motion.balanced_motion`)."""
        self.held = motion.balanced_motion(self, self.held.q, theta)

    def adapted_parameters(self, theta: np.ndarray | None = None, limits: bool = True) -> np.ndarray:
        """(P,) theta adapted to end on the goal pose
        (:func:`retarget.learn.adaptation.adapted_parameters`)."""
        return adaptation.adapted_parameters(self, theta, limits)

    def warm_start(self, rounds: int = 2) -> np.ndarray:
        """(P,) the start of learning (:func:`retarget.learn.adaptation.warm_start`; changes the held
        motion)."""
        return adaptation.warm_start(self, rounds)

    # -- rollouts ----------------------------------------------------------------------------------
    def evaluate(self, thetas: np.ndarray, terms: str = "weighted") -> Evaluation:
        """Roll out and cost parameter vectors (K, P) or (P,) (:func:`retarget.learn.evaluation.evaluate`)."""
        return evaluation.evaluate(self, thetas, terms)

    def cost(self, thetas: np.ndarray) -> np.ndarray:
        """(K,) total costs of parameter vectors (K, P): the batched cost for
        :func:`retarget.learn.pibb.optimise`."""
        return self.evaluate(thetas).total

    def report(self, theta: np.ndarray) -> tuple[float, dict[str, Any]]:
        """Cost of one parameter vector and its figures (:func:`retarget.learn.evaluation.figures`)."""
        return evaluation.figures(self, theta)

    # -- the learnt motion -------------------------------------------------------------------------
    def configurations(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Configurations (T, nq) and velocities (T, nv) of the rollout of theta (P,)."""
        return motion.rollout_configurations(self, theta)

    def trajectory(self, theta: np.ndarray, metadata: dict[str, Any] | None = None) -> Trajectory:
        """The rollout of theta as a :class:`Trajectory`
        (:func:`retarget.learn.motion.rollout_trajectory`)."""
        return motion.rollout_trajectory(self, theta, metadata)

    def summary(self, traj: Trajectory) -> dict[str, Any]:
        """Figures of a learnt trajectory (:func:`retarget.learn.summary.learnt_summary`)."""
        return learnt_summary(self, traj)


def _checked_demo(robot: Robot, demo: Trajectory, frames: tuple[int | None, int | None] | None) -> Trajectory:
    """The demonstration (its ``frames`` window), checked against the robot and for length."""
    if demo.robot != robot.name or list(demo.joint_names) != list(robot.joint_names):
        raise OptionError(f"the demonstration is for {demo.robot!r} with {len(demo.joint_names)} joints, "
                          f"not for {robot.name!r} with {len(robot.joint_names)}")
    if frames is not None:
        demo = window(demo, *frames)
    if demo.n_frames < 4:
        raise OptionError(f"the demonstration has {demo.n_frames} frames; at least 4 are needed")
    return demo


def _fit_dmps(demo: Trajectory, columns: np.ndarray, joint_names: list[str], opts: ReachOptions) -> Dmp:
    """DMPs of the learnt joints (robot joint list ``columns``), fitted on the demonstration's own samples."""
    form = formulation(opts.formulation)
    if opts.forcing_scaling is not None and form.scaling != "none":
        form = replace(form, scaling=opts.forcing_scaling)
    return fit(demo.joint_positions[:, columns], frame_times(demo), joint_names, n_basis=opts.n_basis,
               form=form, method=opts.fit_method, min_amplitude=opts.min_goal_amplitude)


def _unit_quaternion(q: np.ndarray) -> np.ndarray:
    """(4,) q (x, y, z, w) normalised."""
    q = np.asarray(q, dtype=float).reshape(4)
    norm = np.linalg.norm(q)
    if not norm > 1e-9:
        raise OptionError("goal orientation quaternion must be non-zero (x y z w)")
    return q / norm
