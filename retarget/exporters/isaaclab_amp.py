"""``isaaclab-amp``: the motion NPZ of Isaac Lab's AMP humanoid tasks (``MotionLoader``).

N frames, J joints in the robot's joint order (:mod:`retarget.exporters.model`), B bodies = every link of
the model (:mod:`retarget.exporters.bodies`), world frame, z up. The file is a compressed NPZ without
pickled objects (``numpy.load(path)`` reads it with the default ``allow_pickle=False``).

======================== ========== ======= ============================================================
key                      shape      units   meaning
======================== ========== ======= ============================================================
fps                      ()         1/s     frames per second (float64); t_k = k / fps
dof_names                (J,)       --      joint names (unicode strings)
body_names               (B,)       --      link names (unicode strings), root link first
dof_positions            (N, J)     rad     joint angles
dof_velocities           (N, J)     rad/s   joint velocities (the trajectory's ``joint_velocities``)
body_positions           (N, B, 3)  m       link frame origins, world
body_rotations           (N, B, 4)  --      link orientations, unit quaternions **w, x, y, z** (world
                                            from link), signs continuous over time, first frame w >= 0
body_linear_velocities   (N, B, 3)  m/s     link origin velocities, world axes
body_angular_velocities  (N, B, 3)  rad/s   link angular velocities, world axes
======================== ========== ======= ============================================================

Velocities: Pinocchio frame velocities in ``LOCAL_WORLD_ALIGNED`` at the generalised velocity from
central finite differences on the configuration manifold (one-sided at the ends); see
:mod:`retarget.exporters.bodies`. All arrays are float64 (the loader converts them to float32 tensors).
Foot contacts: the AMP motion file has no key for them, so the trajectory's ``contacts`` are not exported.
"""

from __future__ import annotations

import io

import numpy as np

from retarget.exporters.bodies import body_frame_ids, body_states
from retarget.exporters.model import ExportModel, configurations, joint_order
from retarget.exporters.quaternions import continuous, xyzw_from_matrix, xyzw_to_wxyz
from retarget.exporters.registry import Format
from retarget.trajectory import Trajectory

KEYS = ("fps", "dof_names", "body_names", "dof_positions", "dof_velocities", "body_positions",
        "body_rotations", "body_linear_velocities", "body_angular_velocities")


def arrays(traj: Trajectory, model: ExportModel) -> dict[str, np.ndarray]:
    """The NPZ content, :data:`KEYS` in order (see the module docstring)."""
    order = joint_order(model, traj)
    states = body_states(model.model, configurations(model, traj), fps=traj.fps)
    rotations = continuous(xyzw_to_wxyz(xyzw_from_matrix(states.rotations)), axis=0)
    return {
        "fps": np.float64(traj.fps),
        "dof_names": np.array(model.joint_names, dtype=str),
        "body_names": np.array(states.names, dtype=str),
        "dof_positions": np.ascontiguousarray(traj.joint_positions[:, order], dtype=np.float64),
        "dof_velocities": np.ascontiguousarray(traj.joint_velocities[:, order], dtype=np.float64),
        "body_positions": states.positions,
        "body_rotations": rotations,
        "body_linear_velocities": states.linear_velocities,
        "body_angular_velocities": states.angular_velocities,
    }


def encode(traj: Trajectory, model: ExportModel) -> bytes:
    """The NPZ file's bytes."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays(traj, model))
    return buf.getvalue()


def _notes(traj: Trajectory, model: ExportModel) -> list[str]:
    return [f"bodies      {len(body_frame_ids(model.model))} links, world frame; rotations w,x,y,z; "
            "velocities: Pinocchio LOCAL_WORLD_ALIGNED at finite-difference v"]


FORMAT = Format(name="isaaclab-amp", suffix=".npz", uses_model=True, encode=encode, notes=_notes,
                summary="Isaac Lab AMP motion NPZ: dofs, every link's pose (quaternion w,x,y,z) and velocity")
