"""Balanced tracking: the two-task IK driven by the LIPM stabiliser, frame by frame, feet fixed.

:func:`track` converts a clip; :class:`BalanceTracker` steps one frame or one block at a time (a
stream, a clip read in chunks). Either runs one of two engines of the same step, chosen by
:attr:`BalanceOptions.engine`: the compiled one (:class:`ik.native.balance_step.NativeBalanceStep`)
or the Python reference (:class:`ik.balance_step.PythonBalanceStep`, where the algorithm is
described); both read the same :class:`~ik.balance_parameters.BalanceParameters`.

Shapes: joint arrays (N, J) in ``Robot.joint_names`` order; configurations (N, nq).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ik import native
from ik.balance_options import ENGINES, BalanceOptions
from ik.balance_parameters import BalanceParameters, balance_parameters, sole_polygon
from ik.balance_step import PythonBalanceStep, TrackedFrames
from ik.dynamics import finite_difference_motion
from ik.native.balance_step import NativeBalanceStep
from ik.robot import Robot
from ik.robot_cache import derived
from ik.tasks import Configuration
from stabiliser.errors import OptionError

__all__ = ["BalanceOptions", "BalanceTracker", "BalancedMotion", "TrackedFrames", "sole_polygon", "track"]


@dataclass
class BalancedMotion:
    """Result of :func:`track`.

    Attributes:
        configurations: (N, nq); velocities: (N, nv) (finite differences of the configurations).
        com: (N, 3) m; zmp_reference: (N, 2) m; support_polygon: (K, 2) m; centre: (2,) m (world).
        relaxed_frames: frames at which the QP had to relax the CoM task (or more).
        margin_shortfalls: frames whose ZMP the sequential QP could not bring inside the margin.
        loaded_frames: frames whose QP bounded the torques of the joints the contacts load (their
            realised torques exceeded the bounds without those rows, :mod:`ik.contact_torque_limit`).
    """

    configurations: np.ndarray
    velocities: np.ndarray
    com: np.ndarray
    zmp_reference: np.ndarray
    support_polygon: np.ndarray
    centre: np.ndarray
    relaxed_frames: int = 0
    margin_shortfalls: int = 0
    loaded_frames: int = 0


def make_engine(model: pin.Model, params: BalanceParameters, q_start: np.ndarray,
                base_orientation: np.ndarray, engine: str = "auto") -> PythonBalanceStep | NativeBalanceStep:
    """The balance step named by ``engine`` (:data:`ik.balance_options.ENGINES`).

    Raises:
        OptionError: an unknown engine, or ``"native"`` where the compiled step cannot be used.
    """
    if engine not in ENGINES:
        raise OptionError(f"unknown balance engine {engine!r} (use {', '.join(ENGINES)})")
    if engine != "python":
        module = native.balance_module()
        if module is not None:
            return NativeBalanceStep(module, model, params, q_start, base_orientation)
        if engine == "native":
            raise OptionError(f"balance engine 'native' unavailable: {native.unavailable_reason()}")
    return PythonBalanceStep(model, params, q_start, base_orientation)


def _parameters(robot: Robot, fps: float, start: Configuration, polygon: np.ndarray,
                options: BalanceOptions) -> BalanceParameters:
    """:func:`ik.balance_parameters.balance_parameters`, computed once per robot for each start
    configuration, polygon, rate and options (every conversion of a process starts from the same
    standing posture, so a short clip no longer pays its cones and torque limits each time). The
    engines only read the parameters."""
    key = ("balance_parameters", float(fps), start.q.tobytes(), np.asarray(polygon).tobytes(), repr(options))
    return derived(robot, key, lambda: balance_parameters(robot, fps, start, polygon, options))


class BalanceTracker:
    """The balanced two-task IK one frame at a time; :func:`track` runs it over a clip.

    Args:
        robot: the robot.
        fps: frame rate, Hz.
        q_start: (nq,) initial configuration, both soles flat on the ground.
        options: gains and solver.
        base_orientation: (3, 3) initial base orientation reference (default: the start's).

    Attributes:
        parameters: the step's fixed numbers. polygon: (K, 2) the support polygon, m (world).

    After construction, :attr:`q` is the current configuration; :meth:`step` moves it one frame.
    """

    def __init__(self, robot: Robot, fps: float, q_start: np.ndarray, options: BalanceOptions | None = None,
                 base_orientation: np.ndarray | None = None):
        self.robot = robot
        self.opts = options or BalanceOptions()
        self.fps = fps
        self.model = robot.model
        self._start = Configuration(robot.model, q_start)
        self.polygon = sole_polygon(robot, q_start)
        self.parameters = _parameters(robot, fps, self._start, self.polygon, self.opts)
        if base_orientation is None:
            base_orientation = self._start.data.oMi[1].rotation.copy()
        self._engine = make_engine(robot.model, self.parameters, self._start.q, base_orientation,
                                   self.opts.engine)

    @property
    def engine(self) -> str:
        """``"native"`` or ``"python"``: which implementation steps this tracker."""
        return "native" if isinstance(self._engine, NativeBalanceStep) else "python"

    @property
    def centre(self) -> np.ndarray:
        """(2,) the support polygon centre (the stabiliser's target), m (world)."""
        return self.parameters.centre

    @property
    def config(self) -> Configuration:
        """Kinematics: the Python engine's current ones; with the compiled engine, the start's."""
        return self._engine.config if isinstance(self._engine, PythonBalanceStep) else self._start

    @property
    def q(self) -> np.ndarray:
        """(nq,) the current configuration."""
        return self._engine.q

    @property
    def com(self) -> np.ndarray:
        """(3,) its centre of mass, m (world)."""
        return self._engine.com

    @property
    def zmp_ref(self) -> np.ndarray:
        """(2,) the stabiliser's reference ZMP of the latest step, m."""
        return self._engine.zmp_ref

    @property
    def history(self) -> list[np.ndarray]:
        """The last (up to three) configurations, oldest first."""
        return self._engine.history

    @property
    def relaxed_frames(self) -> int:
        return self._engine.relaxed_frames

    @property
    def margin_shortfalls(self) -> int:
        return self._engine.margin_shortfalls

    @property
    def loaded_frames(self) -> int:
        return self._engine.loaded_frames

    def step(self, joint_target: np.ndarray, joint_velocity: np.ndarray,
             base_orientation: np.ndarray | None = None) -> np.ndarray:
        """One frame: imitate ``joint_target`` (J,) (posture at the current frame) with feedforward
        ``joint_velocity`` (J,) (towards the next frame), base orientation reference (3, 3) or None.

        Returns:
            (nq,) the next configuration.
        """
        return self._engine.step(joint_target, joint_velocity, base_orientation)

    def run(self, joint_targets: np.ndarray, joint_velocities: np.ndarray,
            base_orientations: np.ndarray | None = None,
            progress: Callable[[int], None] | None = None) -> TrackedFrames:
        """Step through a block of frames as :func:`track` does: frame k+1 from ``joint_targets[k]``,
        ``joint_velocities[k + 1]`` and ``base_orientations[k + 1]``; row 0 is the current state.

        Args:
            joint_targets, joint_velocities: (n, J) rad, rad/s. base_orientations: (n, 3, 3) or None.
            progress: called with the number of frames done (blocks of 256 frames on the native engine).

        Returns:
            configurations (n, nq), CoM (n, 3) m, reference ZMP (n, 2) m.
        """
        return self._engine.run(joint_targets, joint_velocities, base_orientations, progress)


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
    frames = tracker.run(joint_targets, joint_velocities, base_orientations, progress)
    v_all, _ = finite_difference_motion(robot.model, frames.configurations, fps)
    return BalancedMotion(frames.configurations, v_all, frames.com, frames.zmp_reference, tracker.polygon,
                          tracker.centre, tracker.relaxed_frames, tracker.margin_shortfalls,
                          tracker.loaded_frames)
