"""The demonstration a reaching task learns from: a frame window of it, and it on the rollout time grid.

Times in s from the demonstration's first frame (frame k at k / fps); configurations (T, nq) are
Pinocchio's [base xyz (world, m), base quaternion x, y, z, w, joints (rad)].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from retarget.errors import OptionError
from retarget.trajectory import Trajectory


def window(demo: Trajectory, start: int | None, stop: int | None) -> Trajectory:
    """The frames ``start:stop`` (Python slice bounds) of a demonstration, as a trajectory."""
    sl = slice(start, stop)
    return Trajectory(fps=demo.fps, robot=demo.robot, joint_names=list(demo.joint_names),
                      base_position=demo.base_position[sl], base_orientation=demo.base_orientation[sl],
                      joint_positions=demo.joint_positions[sl], joint_velocities=demo.joint_velocities[sl],
                      com=demo.com[sl], zmp=demo.zmp[sl], support_polygon=demo.support_polygon,
                      metadata={**demo.metadata, "window": [start, stop]})


def frame_times(demo: Trajectory) -> np.ndarray:
    """(N,) the times of the demonstration's frames, s."""
    return np.arange(demo.n_frames) / demo.fps


def rollout_times(demo: Trajectory, rate: float | None) -> tuple[np.ndarray, float]:
    """The rollout grid: (T,) uniform times over the demonstration's duration, s, about ``rate`` Hz
    apart (None: the demonstration's rate), and the grid's exact rate (T - 1) / duration, Hz."""
    duration = float(frame_times(demo)[-1])
    rate = demo.fps if rate is None else float(rate)
    if not rate > 0:
        raise OptionError(f"rollout rate must be > 0 Hz, got {rate}")
    n = max(int(round(duration * rate)) + 1, 2)
    return np.linspace(0.0, duration, n), (n - 1) / duration


def resample_configurations(demo: Trajectory, times: np.ndarray) -> np.ndarray:
    """Demonstration configurations (T, nq) at ``times`` (T,) s: cubic splines of the base position
    and joints, and of the base orientation's rotation vector relative to the first frame."""
    demo_times = frame_times(demo)
    if len(times) == demo.n_frames and np.allclose(times, demo_times):
        return demo.configurations().copy()
    joints = CubicSpline(demo_times, demo.joint_positions, axis=0)(times)
    position = CubicSpline(demo_times, demo.base_position, axis=0)(times)
    quats = demo.base_orientation
    r0 = pin.Quaternion(quats[0, 3], quats[0, 0], quats[0, 1], quats[0, 2]).toRotationMatrix()
    rotations = [pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix() for q in quats]
    rotvec = np.array([pin.log3(r0.T @ r) for r in rotations])
    rv = CubicSpline(demo_times, rotvec, axis=0)(times)
    orient = np.array([pin.Quaternion(r0 @ pin.exp3(r)).coeffs() for r in rv])
    return np.hstack([position, orient, joints])
