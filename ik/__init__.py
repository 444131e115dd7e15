"""The robot and the balanced inverse kinematics (the middle layer: imports :mod:`stabiliser`, never
:mod:`retarget`).

The robot model and its profile (:mod:`ik.robot`), IK tasks on a :class:`Configuration`
(:mod:`ik.tasks`), the limits of the QP as :class:`Constraint` s (:mod:`ik.limits`), the two-task
solvers (:mod:`ik.solvers`), and balanced tracking (:mod:`ik.balance`: :func:`track`,
:class:`BalanceTracker`) with its two engines of one step (:mod:`ik.balance_step`, :mod:`ik.native`).
"""

from ik.balance import BalancedMotion, BalanceTracker, TrackedFrames, make_engine, sole_polygon, track
from ik.balance_options import ENGINES, BalanceOptions
from ik.balance_parameters import BalanceParameters, balance_parameters
from ik.balance_step import PythonBalanceStep
from ik.dynamics import (
    FiniteDifferences,
    TrajectoryDynamics,
    finite_difference_motion,
    trajectory_dynamics,
    trajectory_zmp,
)
from ik.errors import ProfileError
from ik.limits import Bounds, Constraint, FrictionLimit, JointVelocityLimit, ZmpLimit
from ik.models import bundled_robots
from ik.native.balance_step import NativeBalanceStep
from ik.robot import ChainSpec, Robot, RobotProfile, SoleSpec, load_profile, load_robot
from ik.solvers import PseudoInverseSolver, QPSolver, SolverResult, make_solver
from ik.tasks import BaseOrientationTask, ComTask, Configuration, FrameTask, PostureTask, Task

__all__ = [
    "ENGINES",
    "BalanceOptions",
    "BalanceParameters",
    "BalanceTracker",
    "BalancedMotion",
    "BaseOrientationTask",
    "Bounds",
    "ChainSpec",
    "ComTask",
    "Configuration",
    "Constraint",
    "FiniteDifferences",
    "FrameTask",
    "FrictionLimit",
    "JointVelocityLimit",
    "NativeBalanceStep",
    "PostureTask",
    "ProfileError",
    "PseudoInverseSolver",
    "PythonBalanceStep",
    "QPSolver",
    "Robot",
    "RobotProfile",
    "SoleSpec",
    "SolverResult",
    "Task",
    "TrackedFrames",
    "TrajectoryDynamics",
    "ZmpLimit",
    "balance_parameters",
    "bundled_robots",
    "finite_difference_motion",
    "load_profile",
    "load_robot",
    "make_engine",
    "make_solver",
    "sole_polygon",
    "track",
    "trajectory_dynamics",
    "trajectory_zmp",
]
