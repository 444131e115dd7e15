"""What the mapping must know of the whole clip before its first frame, from one pass over a source.

- the calibration frame the options name (:func:`reference_frame`);
- how far each foot moves (stepping or not: :class:`retarget.stepping.FootMotion`);
- the person's leg length (hip to ankle, median over frames, m), which scales the pelvis path;
- whether frame 0 is a converter's T-pose followed by a jump into the capture (then dropped);
- the feet's heel and toe points and the pelvis path of every frame (:class:`FootTracks`: 21 numbers
  a frame), from which the contact phases and footsteps of a stepping clip are found.

The pass reads the source chunk by chunk and keeps a few numbers per segment and spooled per-frame
columns for the medians, so its memory does not grow with the clip; its results equal the
whole-clip formulas (:func:`retarget.stepping.foot_motion` and friends) exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retarget.calibration import find_tpose_frame, resolve_reference
from retarget.contacts import foot_points
from retarget.conversion.sources import MotionSource
from retarget.errors import InputError
from retarget.files import SpooledArray, spooled_median
from retarget.stepping import HORIZONTAL_THRESHOLD, VERTICAL_THRESHOLD, FootMotion

__all__ = ["ClipStatistics", "FootTracks", "clip_statistics", "reference_frame"]

#: Leg length (m) assumed for clips without legs (upper-body trackers): an adult's.
DEFAULT_LEG_LENGTH = 0.85

_LEG = ("thigh", "shank", "foot")


@dataclass(frozen=True)
class FootTracks:
    """The person's foot points and pelvis over the clip (world, m; the clip's frames after any
    dropped leading frame).

    Attributes:
        heel, toe: (N, 2, 3) the ankle joints and balls of the feet (left, right).
        valid: (N, 2, 2) bool [frame, side, heel/toe]. pelvis: (N, 3) (zeros without a pelvis).
    """

    heel: np.ndarray
    toe: np.ndarray
    valid: np.ndarray
    pelvis: np.ndarray

    def dropping(self, k: int) -> FootTracks:
        """The tracks without the first ``k`` frames."""
        return FootTracks(self.heel[k:], self.toe[k:], self.valid[k:], self.pelvis[k:])


@dataclass(frozen=True)
class ClipStatistics:
    """Whole-clip figures of a source.

    Attributes:
        feet: per foot, the largest horizontal displacement from its first valid position and the
            vertical range (m), and whether the clip steps.
        leg_length: the person's leg length, m (:data:`DEFAULT_LEG_LENGTH` without legs).
        dropped_frames: frames to drop at the start (0 or 1: a T-pose frame added by a converter).
        tracks: the foot points and pelvis of the clip's frames (after the dropped ones).
    """

    feet: FootMotion
    leg_length: float
    dropped_frames: int
    tracks: FootTracks | None = None


def reference_frame(source: MotionSource, calibration: str | int) -> int:
    """The calibration frame of the options: ``"auto"`` (a T-pose among the first two frames, else
    frame 0), ``"first"``, ``"tpose"`` (among the first five) or a frame index.

    Raises:
        InputError: no T-pose frame for ``"tpose"``, or an index outside the clip.
    """
    head = source.frames(0, 5)
    if calibration == "auto":
        k = find_tpose_frame(head, max_frames=2)
        return 0 if k is None else k
    if calibration in ("first", "tpose"):
        return resolve_reference(head, calibration)
    try:
        k = int(calibration)
    except (TypeError, ValueError):
        return resolve_reference(head, calibration)      # its error names the bad value
    if not 0 <= k < source.n_frames:
        raise InputError(source.source, None,
                         f"calibration frame {k} outside the clip (0..{source.n_frames - 1})")
    return k


class _FeetPass:
    """Per foot segment: first valid position, largest horizontal displacement, height range."""

    def __init__(self, segments: tuple[str, ...]):
        self.feet = {side: [s for s in (f"{side}_foot", f"{side}_toes") if s in segments]
                     for side in ("left", "right")}
        self.first: dict[str, np.ndarray] = {}
        self.horizontal: dict[str, float] = {}
        self.zmax: dict[str, float] = {}
        self.zmin: dict[str, float] = {}

    def add(self, part) -> None:
        for segs in self.feet.values():
            for seg in segs:
                i = part.index(seg)
                p = part.positions[part.valid[:, i], i]
                if not len(p):
                    continue
                first = self.first.setdefault(seg, p[0])
                h = float(np.max(np.linalg.norm(p[:, :2] - first[:2], axis=1)))
                self.horizontal[seg] = max(self.horizontal.get(seg, h), h)
                self.zmax[seg] = max(self.zmax.get(seg, -np.inf), float(np.max(p[:, 2])))
                self.zmin[seg] = min(self.zmin.get(seg, np.inf), float(np.min(p[:, 2])))

    def result(self) -> FootMotion:
        horizontal, vertical = {}, {}
        for side, segs in self.feet.items():
            seen = [s for s in segs if s in self.first]
            if seen:
                horizontal[side] = max(self.horizontal[s] for s in seen)
                vertical[side] = max(self.zmax[s] - self.zmin[s] for s in seen)
        stepping = any(d > HORIZONTAL_THRESHOLD for d in horizontal.values()) or any(
            d > VERTICAL_THRESHOLD for d in vertical.values())
        return FootMotion(horizontal, vertical, stepping)


def clip_statistics(source: MotionSource, ref: int, calibration: str | int) -> ClipStatistics:
    """The :class:`ClipStatistics` of a source, in one pass over its chunks.

    Args:
        ref: the calibration frame (:func:`reference_frame`); calibration: the option that chose it
            (frame 0 is only tested as a converter's T-pose when it was chosen automatically).
    """
    feet = _FeetPass(source.segments)
    legs = {side: SpooledArray() for side in ("left", "right")
            if all(f"{side}_{x}" in source.segments for x in _LEG)}
    steps = SpooledArray()
    tracks: list[tuple[np.ndarray, ...]] = []
    test_drop, jump, previous = False, 0.0, None
    try:
        for a, part in source.chunks():
            if a == 0:
                test_drop = (calibration == "auto" and ref == 0 and source.n_frames >= 3
                             and find_tpose_frame(part, max_frames=1) == 0)
                if test_drop:
                    jump = np.max(np.linalg.norm(part.positions[1] - part.positions[0], axis=-1))
            feet.add(part)
            pelvis = part.position("pelvis") if part.has("pelvis") else np.zeros((part.n_frames, 3))
            tracks.append((*foot_points(part), pelvis))
            for side, column in legs.items():
                p = [part.position(f"{side}_{x}") for x in _LEG]
                column.append(np.linalg.norm(p[1] - p[0], axis=1) + np.linalg.norm(p[2] - p[1], axis=1))
            if test_drop:
                # the largest joint displacement of every frame step from frame 1 -> 2 on
                pos = part.positions if previous is None else np.concatenate([previous[None], part.positions])
                lo = 1 if a == 0 else 0
                if pos.shape[0] - lo >= 2:
                    steps.append(np.max(np.linalg.norm(pos[lo + 1:] - pos[lo:-1], axis=-1), axis=-1))
            previous = part.positions[-1]
        leg = float(np.mean([spooled_median([c]) for c in legs.values()])) if legs else DEFAULT_LEG_LENGTH
        drop = 1 if test_drop and jump > 10 * max(spooled_median([steps]), 1e-4) else 0
    finally:
        for column in [*legs.values(), steps]:
            column.close()
    whole = FootTracks(*(np.concatenate([t[i] for t in tracks]) for i in range(4))) if tracks else None
    return ClipStatistics(feet.result(), leg, drop, None if whole is None else whole.dropping(drop))
