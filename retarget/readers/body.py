"""Body measures of a capture, from its canonical segments' positions.

``positions`` are (N, S, 3) arrays: the proximal joint of each of S canonical segments (named by a
``segments`` tuple, in that order) over N frames; ``head_top`` is (N, 3) or ``None``. Heights are
z coordinates, so the positions must be turned Z up first (their unit is kept unless said).

Whole-clip measures are gathered chunk by chunk into :class:`~retarget.readers.samples.Samples`:
:class:`GroundSamples` (the ground height) and :class:`ClipMeasures` (stature and chirality). A
clip in memory is one chunk; a long file is many, with spooled samples; both give the same figures.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from retarget.readers.samples import ArraySamples, Samples

#: A foot point moving slower than this (m/s, over :data:`STILL_WINDOW_S`) is still.
STILL_SPEED = 0.15
#: Half-width (s) of the window over which foot motion is measured.
STILL_WINDOW_S = 0.1
#: Thigh plus shank length as a fraction of stature (Winter, Biomechanics and Motor Control of
#: Human Movement: thigh 0.245 H, leg 0.246 H).
LEG_FRACTION_OF_STATURE = 0.491
#: Height (m) of the vertex above a head joint at the head's centre (Kinect ``Head``).
HEAD_JOINT_TO_VERTEX_M = 0.10
#: The segments whose proximal joints are a side's foot points.
FEET = {"left": ("left_foot", "left_toes"), "right": ("right_foot", "right_toes")}
_LEG = ("thigh", "shank", "foot")


def foot_points(segments: tuple[str, ...], positions: np.ndarray) -> dict[str, np.ndarray]:
    """Per side (``"left"``, ``"right"``), the (N, K, 3) positions of its foot and toes segments."""
    out = {}
    for side, names in FEET.items():
        idx = [segments.index(n) for n in names if n in segments]
        if idx:
            out[side] = positions[:, idx]
    return out


def body_top(segments: tuple[str, ...], positions: np.ndarray, head_top: np.ndarray | None) -> np.ndarray:
    """(N, 3) the head top, else the head, neck or chest position (the highest body point we have)."""
    if head_top is not None:
        return head_top
    for name in ("head", "neck", "chest", "pelvis"):
        if name in segments:
            return positions[:, segments.index(name)]
    return positions[:, 0]


def top_offsets(segments: tuple[str, ...], positions: np.ndarray, head_top: np.ndarray | None) -> np.ndarray:
    """(N, 3) the body top minus the mean foot point (the mean segment without feet), any axes:
    its mean over a clip points up."""
    feet = foot_points(segments, positions)
    points = np.concatenate(list(feet.values()), axis=1) if feet else positions
    return body_top(segments, positions, head_top) - points.mean(axis=1)


def frame_heights(segments: tuple[str, ...], positions: np.ndarray,
                  head_top: np.ndarray | None) -> np.ndarray:
    """(N,) the body top's height above the lowest foot joint (the lowest segment without feet)."""
    feet = foot_points(segments, positions)
    if feet:
        low = np.min(np.concatenate(list(feet.values()), axis=1)[..., 2], axis=1)
    else:
        low = positions[..., 2].min(axis=1)
    return body_top(segments, positions, head_top)[:, 2] - low


def body_height(segments: tuple[str, ...], positions: np.ndarray, head_top: np.ndarray | None) -> float:
    """Body height in the positions' unit: the 90th percentile over frames of :func:`frame_heights`."""
    return float(np.percentile(frame_heights(segments, positions, head_top), 90))


def still_window(fps: float, n_frames: int, window_s: float = STILL_WINDOW_S) -> int:
    """Frames on each side of a frame that :func:`stationary` compares it with (at least 1, at
    most ``n_frames - 1``)."""
    return int(min(max(1.0, round(window_s * fps)), max(n_frames - 1, 1)))


def stationary(points: np.ndarray, fps: float, speed: float = STILL_SPEED,
               window_s: float = STILL_WINDOW_S) -> np.ndarray:
    """(N,) True where every point of ``points`` (N, K, 3), metres, stays still around a frame.

    Frame k is still when, for each point, no frame within +-``window_s`` is farther from frame
    k's position than ``speed * window_s`` (1.5 cm by default). Comparing every frame of the window
    (not only its ends) rejects joints that jitter or toggle between two positions.
    """
    n = points.shape[0]
    if n < 2:
        return np.ones(n, dtype=bool)
    w = still_window(fps, n, window_s)
    limit = speed * w / fps
    worst = np.zeros(points.shape[:2])

    def dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = a - b
        return np.sqrt(np.add.reduce(d * d, axis=-1))        # np.linalg.norm's arithmetic

    for o in range(1, w + 1):
        # frame k against k + o and k - o, clamped to the clip (slices, no gathers)
        np.maximum(worst[:n - o], dist(points[o:], points[:n - o]), out=worst[:n - o])
        np.maximum(worst[n - o:], dist(points[n - 1:], points[n - o:]), out=worst[n - o:])
        np.maximum(worst[o:], dist(points[:n - o], points[o:]), out=worst[o:])
        np.maximum(worst[:o], dist(points[:1], points[:o]), out=worst[:o])
    return np.all(worst < limit, axis=1)


class GroundSamples:
    """The lowest foot joint (foot or toes segment) per frame, gathered chunk by chunk, and the
    ground height it gives (:meth:`level`).

    Args:
        segments: the canonical segments.
        fps: frames per second (for the still-foot test, :func:`stationary`).
        new: makes an empty :class:`~retarget.readers.samples.Samples`.
    """

    def __init__(self, segments: tuple[str, ...], fps: float, new: Callable[[], Samples] = ArraySamples):
        self.fps = fps
        sides = {side: [segments.index(n) for n in names if n in segments] for side, names in FEET.items()}
        self.sides = {side: idx for side, idx in sides.items() if idx}
        self.still, self.lows, self.segment_lows = new(), new(), new()

    def add(self, positions: np.ndarray, valid: np.ndarray, inner: slice = slice(None)) -> None:
        """Add a chunk: positions (M, S, 3), Z up, metres; valid (M, S). ``inner`` picks the chunk's
        own frames; the rows around them (:func:`still_window` on each side, where the clip has
        them) only serve the still-foot test."""
        for idx in self.sides.values():
            pts = positions[:, idx]
            ok = np.all(valid[inner][:, idx], axis=1)
            low = pts[inner, :, 2].min(axis=1)
            still = stationary(pts, self.fps)[inner] & ok
            self.still.append(low[still])
            self.lows.append(low[ok])
        if self.lows.n == 0:                    # (needed only while no valid foot frame is seen)
            self.segment_lows.append(positions[inner, :, 2].min(axis=1))

    def level(self) -> tuple[float, str]:
        """Ground height (z, m) and how it was found: the median over frames where a foot stands
        still of that foot's lowest joint; without 3 such frames, the 5th percentile of the lowest
        valid foot joint; without feet, of the lowest segment."""
        if self.still.n >= 3:
            return self.still.median(), f"median lowest foot joint over {self.still.n} still foot-frames"
        if self.lows.n:
            return self.lows.percentile(5), "5th percentile of the lowest foot joint (no still feet)"
        return self.segment_lows.percentile(5), "5th percentile of the lowest segment (no valid feet)"

    def close(self) -> None:
        for samples in (self.still, self.lows, self.segment_lows):
            samples.close()


def estimate_ground(segments: tuple[str, ...], positions: np.ndarray, valid: np.ndarray,
                    fps: float) -> tuple[float, str]:
    """:meth:`GroundSamples.level` of a whole clip: positions (N, S, 3), Z up, metres; valid (N, S)."""
    ground = GroundSamples(segments, fps)
    ground.add(positions, valid)
    return ground.level()


#: The left/right segment pairs that give the heading, in order of preference.
HEADING_PAIRS = (("left_thigh", "right_thigh"), ("left_upper_arm", "right_upper_arm"),
                 ("left_clavicle", "right_clavicle"))


def heading_yaw(segments: tuple[str, ...], positions: np.ndarray, valid: np.ndarray) -> tuple[float, str]:
    """Yaw (rad about z) of the direction the person faces at frame 0, and the pair used.

    Left is taken from the right to the left hip (thigh), else shoulder (upper arm), else clavicle;
    forward = left x up. Uses the first frame where the pair is valid (frame 0 unless dropped out).
    """
    for a, b in HEADING_PAIRS:
        if a in segments and b in segments:
            ia, ib = segments.index(a), segments.index(b)
            both = np.flatnonzero(valid[:, ia] & valid[:, ib])
            k = int(both[0]) if both.size else 0
            left = positions[k, ia] - positions[k, ib]
            forward = np.cross(left, [0.0, 0.0, 1.0])
            if np.hypot(forward[0], forward[1]) > 1e-9:
                return float(math.atan2(forward[1], forward[0])), f"{a.split('_', 1)[1]}s at frame {k}"
    return 0.0, "none (no left/right pair): heading left as is"


def heading_frames(segments: tuple[str, ...], valid: np.ndarray) -> int:
    """The number of leading frames :func:`heading_yaw` may look at: up to the first frame where each
    pair it has is valid (valid (N, S))."""
    last = 0
    for a, b in HEADING_PAIRS:
        if a in segments and b in segments:
            both = np.flatnonzero(valid[:, segments.index(a)] & valid[:, segments.index(b)])
            last = max(last, int(both[0]) if both.size else 0)
    return last + 1


def toes_ahead(segments: tuple[str, ...], positions: np.ndarray) -> tuple[bool | None, float | None]:
    """(toes ahead of the ankles, their mean lead along +x in m) at frame 0 of positions facing +x;
    ``(None, None)`` without toes."""
    d = [positions[0, segments.index(f"{side}_toes"), 0] - positions[0, segments.index(f"{side}_foot"), 0]
         for side in ("left", "right") if f"{side}_toes" in segments and f"{side}_foot" in segments]
    if not d:
        return None, None
    mean = float(np.mean(d))
    return mean > 0, mean


class ClipMeasures:
    """Measures of a normalised clip (z up, metres, facing +x), gathered chunk by chunk from frame 0:
    the head-top extent (:func:`frame_heights`), the leg bones (thigh and shank lengths over the
    frames where the leg is valid) and the chirality (:func:`toes_ahead` at frame 0).

    Args:
        segments: the canonical segments.
        new: makes an empty :class:`~retarget.readers.samples.Samples`.

    Attributes:
        has_top: whether the chunks came with a head top.
        chirality: :func:`toes_ahead` of the first chunk.
    """

    def __init__(self, segments: tuple[str, ...], new: Callable[[], Samples] = ArraySamples):
        self.segments = segments
        self.heights = new()
        self.legs = {side: (new(), new()) for side in ("left", "right")
                     if all(f"{side}_{part}" in segments for part in _LEG)}
        self.has_top = False
        self.chirality: tuple[bool | None, float | None] | None = None

    def add(self, positions: np.ndarray, head_top: np.ndarray | None, valid: np.ndarray) -> None:
        """Add the next chunk: positions (M, S, 3), head top (M, 3) or None, valid (M, S)."""
        segments = self.segments
        if self.chirality is None:
            self.chirality = toes_ahead(segments, positions)
        self.has_top = head_top is not None
        self.heights.append(frame_heights(segments, positions, head_top))
        for side, (thigh, shank) in self.legs.items():
            i = [segments.index(f"{side}_{part}") for part in _LEG]
            p = positions[valid[:, i].all(axis=1)][:, i]
            thigh.append(np.linalg.norm(p[:, 0] - p[:, 1], axis=-1))
            shank.append(np.linalg.norm(p[:, 1] - p[:, 2], axis=-1))

    def head_top_m(self) -> float:
        """The 90th percentile of the body top's height above the lowest foot joint (m)."""
        return self.heights.percentile(90)

    def leg_stature(self) -> float | None:
        """Stature (m) from the leg bones: (thigh + shank) / :data:`LEG_FRACTION_OF_STATURE`, with
        the median bone lengths averaged over both sides; ``None`` without a complete valid leg."""
        legs = [float(thigh.median() + shank.median()) for thigh, shank in self.legs.values() if thigh.n]
        if not legs:
            return None
        return float(np.mean(legs)) / LEG_FRACTION_OF_STATURE

    def close(self) -> None:
        self.heights.close()
        for thigh, shank in self.legs.values():
            thigh.close()
            shank.close()


def invalid_counts(segments: tuple[str, ...], valid: np.ndarray) -> dict[str, int]:
    """Per segment, the number of frames where it is not valid."""
    bad = (~valid).sum(axis=0)
    return {name: int(c) for name, c in zip(segments, bad, strict=True)}
