"""The summary of a learnt trajectory: the shared trajectory figures plus the reaching figures.

The shared figures (frames, duration, soles, ZMP, limits) come from
:func:`retarget.conversion.summary.summarise`, so a learnt trajectory reads like a converted one;
the figures that describe a conversion run (compute time, lead-in, limiter, QP relaxation, fidelity
to a person) are left out: a learnt trajectory has none. Added: the rollout rate, the effector, the
goal and the final effector pose (world frame, m; quaternions x, y, z, w) and the reaching errors
(:func:`retarget.learn.cost.position_error` in mm, :func:`retarget.learn.cost.orientation_error` in rad).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pinocchio as pin

from retarget.conversion.summary import summarise
from retarget.learn.cost import orientation_error, position_error
from retarget.trajectory import Trajectory

if TYPE_CHECKING:
    from retarget.learn.task import ReachingTask

#: Keys of the conversion summary that describe the conversion run, not the trajectory.
CONVERSION_ONLY = ("lead_in_frames", "compute_time_s", "realtime_factor", "limiter_frames",
                   "qp_relaxed_frames", "fidelity")


def learnt_summary(task: ReachingTask, traj: Trajectory) -> dict[str, Any]:
    """Figures of a trajectory learnt by ``task`` (see the module docstring)."""
    shared = {k: v for k, v in summarise(task.robot, traj).items() if k not in CONVERSION_ONLY}
    data = task.model.createData()
    pin.framesForwardKinematics(task.model, data, traj.configurations()[-1])
    final = data.oMf[task.frame_id]
    quat = pin.Quaternion(final.rotation).coeffs()
    return {
        **shared, "fps": traj.fps, "effector": task.effector,
        "goal_position": task.goal_position.tolist(), "goal_orientation": task.goal_orientation.tolist(),
        "final_position": final.translation.tolist(), "final_orientation": quat.tolist(),
        "position_error_mm": 1e3 * float(position_error(final.translation, task.goal_position)),
        "orientation_error_rad": float(orientation_error(quat, task.goal_orientation)),
    }
