"""HumanMotion: the one representation of captured human motion that every reader returns.

Frames and units
----------------
* World frame: z up, ground plane at z = 0 (estimated from the feet), x forward of the person's
  initial heading (the direction they face at frame 0), y to their left. Metres.
* A segment's position is its proximal joint (the upper arm's position is the shoulder joint).
* Orientations are unit quaternions x, y, z, w of the segment's frame in the world. The segment
  frame is whatever the source gave (BVH joint frame, Xsens segment frame, a frame built from
  positions); :mod:`retarget.calibration` turns them into anatomical frames, so nothing downstream
  depends on a source's frame conventions.
* ``valid[k, s]`` is False where the source had no usable data for segment ``s`` at frame ``k``
  (tracker dropouts, untracked Kinect joints). Positions and orientations there are still finite
  (held from the last valid frame) so array code never sees NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from retarget.errors import InputError

#: Canonical segment names, in a fixed order. Readers fill what their source has.
CANONICAL_SEGMENTS: tuple[str, ...] = (
    "pelvis",
    "chest",
    "neck",
    "head",
    "left_clavicle",
    "left_upper_arm",
    "left_forearm",
    "left_hand",
    "right_clavicle",
    "right_upper_arm",
    "right_forearm",
    "right_hand",
    "left_thigh",
    "left_shank",
    "left_foot",
    "left_toes",
    "right_thigh",
    "right_shank",
    "right_foot",
    "right_toes",
)

#: Anatomical parent of each canonical segment (``None`` for the root).
SEGMENT_PARENT: dict[str, str | None] = {
    "pelvis": None,
    "chest": "pelvis",
    "neck": "chest",
    "head": "neck",
    "left_clavicle": "chest",
    "left_upper_arm": "left_clavicle",
    "left_forearm": "left_upper_arm",
    "left_hand": "left_forearm",
    "right_clavicle": "chest",
    "right_upper_arm": "right_clavicle",
    "right_forearm": "right_upper_arm",
    "right_hand": "right_forearm",
    "left_thigh": "pelvis",
    "left_shank": "left_thigh",
    "left_foot": "left_shank",
    "left_toes": "left_foot",
    "right_thigh": "pelvis",
    "right_shank": "right_thigh",
    "right_foot": "right_shank",
    "right_toes": "right_foot",
}

#: The segment whose proximal joint is the distal end of each segment (where one exists).
SEGMENT_CHILD: dict[str, str] = {
    "pelvis": "chest",
    "chest": "neck",
    "neck": "head",
    "left_clavicle": "left_upper_arm",
    "left_upper_arm": "left_forearm",
    "left_forearm": "left_hand",
    "right_clavicle": "right_upper_arm",
    "right_upper_arm": "right_forearm",
    "right_forearm": "right_hand",
    "left_thigh": "left_shank",
    "left_shank": "left_foot",
    "left_foot": "left_toes",
    "right_thigh": "right_shank",
    "right_shank": "right_foot",
    "right_foot": "right_toes",
}

#: Segments a clip must have for anything to work (the trunk).
REQUIRED_SEGMENTS: tuple[str, ...] = ("pelvis", "chest")


@dataclass
class HumanMotion:
    """Captured human motion in the project's world frame.

    Attributes:
        fps: frames per second (constant sampling; t_k = k / fps).
        segments: canonical segment names present, length S (a subset of CANONICAL_SEGMENTS,
            in that order).
        positions: (N, S, 3) proximal-joint positions in metres, world frame.
        orientations: (N, S, 4) segment orientations, quaternions x, y, z, w, world frame.
        valid: (N, S) bool, True where the source measured the segment at that frame.
        source: where it came from (a path, or a description).
        info: reader facts for ``retarget inspect`` (format, convention, unit, up axis, mapping...).
    """

    fps: float
    segments: tuple[str, ...]
    positions: np.ndarray
    orientations: np.ndarray
    valid: np.ndarray
    source: str = "<memory>"
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.segments = tuple(self.segments)
        self.positions = np.asarray(self.positions, dtype=float)
        self.orientations = np.asarray(self.orientations, dtype=float)
        self.valid = np.asarray(self.valid, dtype=bool)
        n = self.positions.shape[0] if self.positions.ndim == 3 else -1
        s = len(self.segments)
        if self.positions.shape != (n, s, 3) or n < 1:
            raise InputError(self.source, None,
                             f"positions must be (N>=1, {s}, 3), got {self.positions.shape}")
        if self.orientations.shape != (n, s, 4):
            raise InputError(self.source, None,
                             f"orientations must be ({n}, {s}, 4), got {self.orientations.shape}")
        if self.valid.shape != (n, s):
            raise InputError(self.source, None, f"valid must be ({n}, {s}), got {self.valid.shape}")
        if not np.isfinite(self.fps) or self.fps <= 0:
            raise InputError(self.source, None, f"fps must be a positive number, got {self.fps}")
        unknown = [name for name in self.segments if name not in SEGMENT_PARENT]
        if unknown:
            raise InputError(self.source, None, f"unknown segment names {unknown}")
        for arr, what in ((self.positions, "position"), (self.orientations, "orientation")):
            bad = ~np.isfinite(arr).all(axis=-1)
            if bad.any():
                k, j = np.argwhere(bad)[0]
                raise InputError(self.source, f"frame {k}",
                                 f"non-finite {what} of segment {self.segments[j]}")

    # --- shape helpers -------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.n_frames - 1) / self.fps

    @property
    def times(self) -> np.ndarray:
        """(N,) sample times in seconds."""
        return np.arange(self.n_frames) / self.fps

    def has(self, segment: str) -> bool:
        return segment in self.segments

    def index(self, segment: str) -> int:
        try:
            return self.segments.index(segment)
        except ValueError:
            raise KeyError(f"segment {segment!r} not in this motion ({', '.join(self.segments)})") from None

    def position(self, segment: str) -> np.ndarray:
        """(N, 3) world positions of a segment's proximal joint."""
        return self.positions[:, self.index(segment)]

    def rotation(self, segment: str) -> Rotation:
        """The segment's world orientations as a scipy Rotation of length N."""
        return Rotation.from_quat(self.orientations[:, self.index(segment)])

    def slice(self, start: int, stop: int | None = None) -> HumanMotion:
        """Frames [start, stop) as a new HumanMotion."""
        sl = slice(start, stop)
        return HumanMotion(
            self.fps, self.segments, self.positions[sl].copy(), self.orientations[sl].copy(),
            self.valid[sl].copy(), self.source, dict(self.info),
        )


def resample(motion: HumanMotion, fps: float) -> HumanMotion:
    """The motion sampled at another constant rate (positions linearly, orientations by slerp).

    A resampled frame is valid where both source frames around it are. The clip keeps its duration
    (the last output frame is at or before the last source frame).
    """
    if not np.isfinite(fps) or fps <= 0:
        raise InputError(motion.source, None, f"resampling rate must be positive, got {fps}")
    if abs(fps - motion.fps) < 1e-9 * fps or motion.n_frames < 2:
        return motion
    t_in = motion.times
    t_out = np.arange(int(np.floor(motion.duration * fps + 1e-9)) + 1) / fps
    idx = np.clip(np.searchsorted(t_in, t_out, side="right") - 1, 0, motion.n_frames - 2)
    w = ((t_out - t_in[idx]) / (t_in[idx + 1] - t_in[idx]))[:, None, None]
    positions = (1.0 - w) * motion.positions[idx] + w * motion.positions[idx + 1]
    orientations = np.empty((len(t_out), len(motion.segments), 4))
    for s in range(len(motion.segments)):
        orientations[:, s] = Slerp(t_in, Rotation.from_quat(motion.orientations[:, s]))(t_out).as_quat()
    exact = w[:, 0, 0] < 1e-12
    valid = motion.valid[idx] & (motion.valid[idx + 1] | exact[:, None])
    info = dict(motion.info, resampled_from_fps=motion.fps)
    return HumanMotion(float(fps), motion.segments, positions, orientations, valid, motion.source, info)
