"""Where a conversion writes its trajectory: into memory or, chunk by chunk, into an NPZ file.

A sink takes the per-frame arrays of :data:`retarget.trajectory.FRAME_ARRAYS` chunk by chunk
(``append(name, rows)``), then ``finish(support_polygon, metadata, footsteps)``; ``close()`` abandons it.
:class:`retarget.trajectory.TrajectoryWriter` is the file sink; :class:`MemorySink` the other.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from retarget.trajectory import BOOL_ARRAYS, FRAME_ARRAYS, Trajectory, frame_shapes

__all__ = ["MemorySink", "TrajectorySink"]


class TrajectorySink(Protocol):
    """The per-frame arrays of a trajectory, chunk by chunk, in frame order."""

    def append(self, name: str, rows: np.ndarray) -> None: ...

    def finish(self, support_polygon: np.ndarray, metadata: dict[str, Any],
               footsteps: np.ndarray | None = None) -> Any: ...

    def close(self) -> None: ...


class MemorySink:
    """A :class:`TrajectorySink` filling preallocated arrays; :meth:`finish` returns the
    :class:`retarget.trajectory.Trajectory`.

    Args:
        fps, robot, joint_names: as the trajectory's. n_frames: the frames to come.
    """

    def __init__(self, fps: float, robot: str, joint_names: list[str], n_frames: int):
        self.fps, self.robot, self.joint_names = fps, robot, list(joint_names)
        self.arrays = {name: np.empty((n_frames, *shape), dtype=bool if name in BOOL_ARRAYS else float)
                       for name, shape in frame_shapes(len(self.joint_names)).items()}
        self.filled = dict.fromkeys(FRAME_ARRAYS, 0)

    def append(self, name: str, rows: np.ndarray) -> None:
        k = self.filled[name]
        self.arrays[name][k:k + len(rows)] = rows
        self.filled[name] = k + len(rows)

    def finish(self, support_polygon: np.ndarray, metadata: dict[str, Any],
               footsteps: np.ndarray | None = None) -> Trajectory:
        """The trajectory (the optional per-frame arrays none were appended to are None)."""
        arrays = {name: a if self.filled[name] or name in FRAME_ARRAYS[:6] else None
                  for name, a in self.arrays.items()}
        return Trajectory(fps=self.fps, robot=self.robot, joint_names=self.joint_names,
                          support_polygon=support_polygon, metadata=metadata, footsteps=footsteps, **arrays)

    def close(self) -> None:
        """Nothing to release."""
