"""The arguments of the learning stage's commands (``retarget dmp``, ``retarget learn reach``,
``retarget learn sweep``): argument parsing only, so that building the ``retarget`` parser does not
import the learning stage (DMPs, PI^BB, SciPy's interpolation: docs/speed.md has the time); the
commands themselves run in :mod:`retarget.learn.cli`."""

from __future__ import annotations

import argparse

__all__ = ["add_dmp_arguments", "add_reach_arguments", "add_sweep_arguments"]


def _add_robot_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("robot (default: the trajectory's own: bundled, or the profile it records)")
    g.add_argument("--urdf", help="the robot's URDF (with --profile)")
    g.add_argument("--profile", help="its robot profile YAML")


def add_dmp_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``retarget dmp TRAJ.npz --joints upper-body -o DMP.json``."""
    p.add_argument("trajectory", help="trajectory file (NPZ or CSV) written by retarget convert")
    p.add_argument("--joints", default="upper-body",
                   help="joint set: upper-body (arms + head + torso), arms, torso, head, legs, all, "
                        "groups joined by + (arms+torso), or joint names separated by commas "
                        "(default upper-body)")
    p.add_argument("-o", "--output", help="DMP JSON file (default: <trajectory stem>_dmp.json here)")
    p.add_argument("--basis", type=int, default=20, help="Gaussian basis functions per joint (default 20)")
    p.add_argument("--formulation", default="ijspeert2013",
                   help="ijspeert2013 (default) or kulvicius2012 (the paper authors' variant: linear phase, "
                        "delayed goal, sigmoid gate)")
    p.add_argument("--fit", choices=("batch", "lwr"), default="batch",
                   help="least-squares fit (default batch)")
    p.add_argument("--frames", help="START:STOP window of the trajectory's frames")
    p.add_argument("--json", action="store_true", help="print the fit figures as JSON")
    _add_robot_arguments(p)


def _add_task_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("demo", help="stabilised demonstration: a trajectory NPZ written by retarget convert")
    p.add_argument("--effector", default="right_hand",
                   help="right_hand (TALOS gripper_right_base_link), left_hand, right_wrist "
                        "(arm_right_7_link), left_wrist, or a model frame name (default right_hand)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--goal", nargs=3, type=float, metavar=("X", "Y", "Z"),
                   help="goal position, world frame, m")
    g.add_argument("--goal-offset", nargs=3, type=float, metavar=("DX", "DY", "DZ"),
                   help="goal = the demonstration's final effector position + this offset, m")
    p.add_argument("--goal-quat", nargs=4, type=float, metavar=("X", "Y", "Z", "W"),
                   help="goal orientation quaternion "
                        "(default: the demonstration's final effector orientation)")
    p.add_argument("--weights", default="",
                   help="cost weights, e.g. stab=20,pos=20,ori=4,traj=0,acc=0,limit=100 "
                        "(those defaults for unnamed terms)")
    p.add_argument("--updates", type=int, default=150, help="PI^BB updates (default 150)")
    p.add_argument("--rollouts", type=int, default=30, help="rollouts per update (default 30)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--joints", default="upper-body", help="learnt joint set (default upper-body)")
    p.add_argument("--rate", type=float, default=100.0, help="rollout sample rate, Hz (default 100)")
    p.add_argument("--basis", type=int, default=20, help="basis functions per DMP (default 20)")
    p.add_argument("--formulation", default="ijspeert2013",
                   help="DMP formulation (ijspeert2013 or kulvicius2012)")
    p.add_argument("--lower-body", choices=("balanced", "final", "initial", "demo"), default="balanced",
                   help="base and legs: as the two-task IK balances the DMP reproduction (default), "
                        "held at the demonstration's final or initial frame, or following the demonstration")
    p.add_argument("--frames", help="START:STOP window of the demonstration's frames")
    p.add_argument("--diagonal", action="store_true", help="adapt a diagonal covariance only")
    p.add_argument("--no-warm-start", dest="warm_start", action="store_false",
                   help="start from the demonstration's DMPs (the paper) instead of moving the effector "
                        "joints' goals onto the new goal first")
    p.add_argument("--exploration", nargs=2, type=float, metavar=("ARM", "OTHER"),
                   help="initial exploration, rad: the effector's arm joints and the other joints")


def add_reach_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``retarget learn reach DEMO.npz --goal X Y Z ... -o OUTDIR``."""
    _add_task_arguments(p)
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    _add_robot_arguments(p)


def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``retarget learn sweep DEMO.npz --goal ... --w-stab 0:60:5 [--jobs N] -o OUTDIR``."""
    _add_task_arguments(p)
    for term in ("stab", "pos", "ori", "traj", "acc"):
        p.add_argument(f"--w-{term}", metavar="RANGE", help=f"values of w_{term}: START:STOP:STEP or a,b,c")
    p.add_argument("--seeds", type=int, default=1,
                   help="runs per grid point, seeds seed..seed+N-1 (default 1)")
    p.add_argument("--tail", type=int, default=50, help="updates averaged per run (the last N, default 50)")
    p.add_argument("--jobs", type=int, default=None, help="parallel processes (default: CPU count)")
    p.add_argument("-o", "--output", required=True, help="output folder")
    _add_robot_arguments(p)
