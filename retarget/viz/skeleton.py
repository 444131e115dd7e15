"""The person's skeleton placed beside the robot, frame by frame on the trajectory's clock.

Frames
------
Captured positions (:class:`retarget.motion.HumanMotion`: world frame, z up, ground z = 0, x the
person's initial heading, metres) are scaled by ``robot leg length / human leg length`` (the ratio
the retargeter itself uses) and translated so that the person's mid-ankle point at the first captured
frame lands on the ground at ``(0, -offset, 0)``: beside the robot, to its right, facing the same way.
The ground stays at z = 0 (scaling keeps it).

Time
----
Trajectory frame ``k`` shows capture frame ``k - lead_in + dropped`` (``metadata["lead_in_frames"]``
and ``metadata["summary"]["dropped_leading_frames"]``), held at the first captured posture during
the lead-in and at the last one past the end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retarget.errors import InputError
from retarget.motion import SEGMENT_PARENT, HumanMotion

#: An adult's hip-to-ankle length (m), for clips without legs.
DEFAULT_LEG_LENGTH = 0.85


@dataclass(frozen=True)
class PlacedSkeleton:
    """Skeleton positions on the trajectory's frames.

    Attributes:
        segments: (S,) canonical segment names.
        positions: (N, S, 3) world positions beside the robot, m (N trajectory frames).
        valid: (N, S) whether the source measured the segment at that frame.
        bones: (parent index, child index) pairs into ``segments``.
        scale: the human-to-robot scale factor applied.
        offset: (3,) world point where the person's feet stand.
    """

    segments: tuple[str, ...]
    positions: np.ndarray
    valid: np.ndarray
    bones: list[tuple[int, int]]
    scale: float
    offset: np.ndarray


def check_source(trajectory, motion, path=None) -> None:
    """Raise :class:`InputError` unless ``motion`` is the capture ``trajectory`` was converted from.

    The trajectory has ``lead_in + (capture frames - dropped) + lead_out`` frames at the capture's
    rate (the lead-out holds the last captured posture).
    """
    lead = int(trajectory.metadata.get("lead_in_frames", 0))
    tail = int(trajectory.metadata.get("lead_out_frames", 0))
    dropped = int(trajectory.metadata.get("summary", {}).get("dropped_leading_frames", 0))
    expected = trajectory.n_frames - lead - tail + dropped
    where = path if path is not None else motion.source
    if abs(motion.fps - trajectory.fps) > 1e-6 * trajectory.fps:
        raise InputError(where, None,
                         f"capture runs at {motion.fps:g} fps, the trajectory at {trajectory.fps:g} fps: "
                         "not the capture it was converted from")
    if motion.n_frames != expected:
        raise InputError(where, None,
                         f"capture has {motion.n_frames} frames, the trajectory expects {expected} "
                         f"({trajectory.n_frames} frames less a {lead}-frame lead-in and a {tail}-frame "
                         "lead-out): not its source")


def frame_map(trajectory, motion: HumanMotion) -> np.ndarray:
    """(N,) capture frame index shown at each trajectory frame (see the module docstring)."""
    lead = int(trajectory.metadata.get("lead_in_frames", 0))
    dropped = int(trajectory.metadata.get("summary", {}).get("dropped_leading_frames", 0))
    t = (np.arange(trajectory.n_frames) - lead) / trajectory.fps  # s since the capture starts
    idx = np.rint(t * motion.fps).astype(int) + dropped
    return np.clip(idx, dropped if dropped < motion.n_frames else 0, motion.n_frames - 1)


def leg_length(motion: HumanMotion) -> float:
    """Median hip-knee-ankle length of the person (m), mean of both legs; a default without legs."""
    lengths = []
    for side in ("left", "right"):
        names = (f"{side}_thigh", f"{side}_shank", f"{side}_foot")
        if all(motion.has(n) for n in names):
            hip, knee, ankle = (motion.position(n) for n in names)
            per_frame = np.linalg.norm(knee - hip, axis=1) + np.linalg.norm(ankle - knee, axis=1)
            lengths.append(float(np.median(per_frame)))
    return float(np.mean(lengths)) if lengths else DEFAULT_LEG_LENGTH


def bones_of(segments: tuple[str, ...]) -> list[tuple[int, int]]:
    """(parent, child) index pairs for every segment whose anatomical parent is present."""
    index = {s: i for i, s in enumerate(segments)}
    out = []
    for s in segments:
        parent = SEGMENT_PARENT.get(s)
        while parent is not None and parent not in index:
            parent = SEGMENT_PARENT.get(parent)
        if parent is not None:
            out.append((index[parent], index[s]))
    return out


def place_skeleton(trajectory, motion: HumanMotion, robot_leg_length: float, offset: float) -> PlacedSkeleton:
    """Scale the person to the robot and stand them ``offset`` metres to the robot's right (-y).

    Args:
        trajectory: the :class:`retarget.trajectory.Trajectory` whose clock to follow.
        motion: the capture it was converted from.
        robot_leg_length: the robot's hip-to-ankle length (m), :meth:`ik.robot.Robot.leg_length`.
        offset: sideways distance between the robot and the person (m).
    """
    idx = frame_map(trajectory, motion)
    scale = robot_leg_length / leg_length(motion)
    first = int(idx[0])
    ankles = [motion.positions[first, motion.index(f"{s}_foot")] for s in ("left", "right")
              if motion.has(f"{s}_foot")]
    anchor = np.mean(ankles, axis=0) if ankles else motion.positions[first, motion.index("pelvis")]
    anchor = np.array([anchor[0], anchor[1], 0.0])
    target = np.array([0.0, -offset, 0.0])
    positions = target + scale * (motion.positions[idx] - anchor)
    return PlacedSkeleton(segments=tuple(motion.segments), positions=positions, valid=motion.valid[idx],
                          bones=bones_of(tuple(motion.segments)), scale=float(scale), offset=target)
