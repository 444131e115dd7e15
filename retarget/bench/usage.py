"""Speed as users meet it, each figure beside the kinematic floor of the same frames in the same run.

* :func:`library_call`: ``load_motion(clip)`` + ``convert(motion, robot)`` as a script converting
  a library calls it (the robot by name, so the process's cached model is used after the first
  call), best of ``repeat`` calls; clip frames per second (the captured frames, not the lead-in
  and held end the trajectory adds); also the first call of the process, model build included;
* :func:`whole_process`: ``retarget convert CLIP -o OUT.npz`` as a new process (interpreter start,
  imports, model, conversion, file), best of ``repeat``; with the time a bare ``import`` of the
  command line takes, so what is left is visible.

The floor (:func:`kinematic_floor`) is Pinocchio forward kinematics with all joint Jacobians, the
CoM Jacobian and both sole Jacobians for every configuration of the result, in a Python loop:
what any IK needs at least for those frames. A ratio is the figure's seconds over the floor's.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from ik.robot import Robot, load_robot
from retarget.conversion import convert
from retarget.readers import load_motion

__all__ = ["kinematic_floor", "library_call", "robot_arguments", "whole_process"]


def kinematic_floor(robot: Robot, configurations: np.ndarray) -> float:
    """Seconds for FK + joint Jacobians + CoM Jacobian + both sole Jacobians over the configurations
    (N, nq)."""
    model = robot.model
    data = model.createData()
    fids = list(robot.sole_frame_ids.values())
    start = time.perf_counter()
    for q in configurations:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.jacobianCenterOfMass(model, data, False)
        for fid in fids:
            pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL)
    return time.perf_counter() - start


def robot_arguments(robot: str | Robot) -> list[str]:
    """The command-line arguments naming a robot: ``--robot NAME`` for a bundled one, else its
    profile and URDF."""
    if isinstance(robot, Robot):
        return ["--profile", str(robot.profile.source), "--urdf", str(robot.profile.urdf)]
    return ["--robot", str(robot)]


def _call(clip: str | Path, robot: str | Robot, engine: str):
    """One library call: (seconds, trajectory, clip frames)."""
    start = time.perf_counter()
    motion = load_motion(clip)
    traj = convert(motion, robot, engine=engine)
    return time.perf_counter() - start, traj, motion.n_frames


def library_call(clip: str | Path, robot: str | Robot = "talos", repeat: int = 3,
                 engine: str = "auto") -> dict:
    """``load_motion + convert`` on one clip; see the module docstring.

    Returns:
        clip, engine, clip_frames, output_frames, seconds (best), first_seconds (the first call of
        this benchmark, which builds the robot when this process has not yet), fps (clip frames per
        second of the best call), floor_seconds, ratio_to_floor.
    """
    target = robot if isinstance(robot, Robot) else str(robot)
    first, traj, frames = _call(clip, target, engine)
    best = first
    for _ in range(max(repeat - 1, 1)):
        best = min(best, _call(clip, target, engine)[0])
    rob = robot if isinstance(robot, Robot) else load_robot(robot)
    configurations = traj.configurations()
    floor = min(kinematic_floor(rob, configurations) for _ in range(max(repeat, 3)))
    return {"clip": str(clip), "engine": engine, "clip_frames": int(frames),
            "output_frames": int(len(configurations)), "seconds": best, "first_seconds": first,
            "fps": frames / best, "floor_seconds": floor, "ratio_to_floor": best / floor}


def _timed(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def whole_process(clip: str | Path, robot: str | Robot = "talos", repeat: int = 3,
                  floor_seconds: float | None = None) -> dict:
    """``retarget convert CLIP -o OUT.npz -q`` as a new process, best of ``repeat`` (wall time).

    Returns:
        clip, seconds, import_seconds (``python -c "import retarget.cli.main"``, best of
        ``repeat``), and with ``floor_seconds`` (the floor of the same clip's frames) ratio_to_floor.
    """
    with tempfile.TemporaryDirectory(prefix="retarget-bench-") as tmp:
        out = Path(tmp) / "out.npz"
        command = [sys.executable, "-m", "retarget.cli", "convert", str(clip), *robot_arguments(robot),
                   "-o", str(out), "-q"]
        seconds = min(_timed(command) for _ in range(repeat))
    imports = min(_timed([sys.executable, "-c", "import retarget.cli.main"]) for _ in range(repeat))
    result = {"clip": str(clip), "seconds": seconds, "import_seconds": imports}
    if floor_seconds:
        result["ratio_to_floor"] = seconds / floor_seconds
    return result
