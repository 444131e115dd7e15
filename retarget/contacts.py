"""Contact phases of the person's feet: when each foot is on the ground, and the gait they make.

Frames and units
----------------
World frame of :class:`~retarget.motion.HumanMotion`: z up, metres, seconds. Arrays are indexed
``[frame, side]`` with side 0 the left foot and 1 the right foot, and, where a foot has two points,
``[frame, side, point]`` with point 0 the heel (the ankle joint, ``*_foot``) and 1 the toes (the ball of
the foot, ``*_toes``).

Method (design sketch, stepping.md section 1)
---------------------------------------------
* Ground: a low percentile (:attr:`ContactThresholds.ground_percentile`) of the heights of every valid
  foot point over the clip, never above :attr:`ContactThresholds.max_ground` (the readers put the floor
  at z = 0, so a capture whose feet never come down has no ground to find).
* Rest height of each point: the same low percentile of its height above the ground. A skeleton's
  ankle joint sits a few centimetres above the sole (7.5 cm in the Bandai-Namco clips, 2 cm in CMU),
  and the two feet differ by a centimetre or two (CMU's toes), so a point's height is measured above
  its own rest height. Bounds: a point kind (both feet pooled) rests at most ``max_rest`` above the
  ground, and one foot at most ``rest_spread`` above its kind.
* A point is in contact while its height above rest is below the height threshold and its horizontal
  speed below the speed threshold, or while it is within ``skate_height`` of rest and slower than
  ``skate_speed`` (a skating foot), with hysteresis: it enters contact below the thresholds and
  leaves above ``hysteresis`` times them. Speeds are central differences over the valid frames of
  positions smoothed over ``smoothing_s`` (the Kinect input is noisy).
* A foot is in stance while either of its points is in contact. Frames where neither point is valid
  hold the last state (the first state, before the first valid frame). A foot never measured is taken
  to stand (``ContactPhases.measured`` says so).
* A swing in which the whole foot never clears the ground by ``min_clearance`` is a slide or a pivot
  on the ball of the foot (the kick's support foot, turns): it stays stance. Then swing gaps shorter
  than ``min_swing_s`` are closed and stance phases shorter than ``min_stance_s`` removed (at the
  clip's ends too).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retarget.motion import HumanMotion

__all__ = [
    "DOUBLE",
    "FLIGHT",
    "SIDES",
    "SINGLE_LEFT",
    "SINGLE_RIGHT",
    "ContactPhases",
    "ContactThresholds",
    "contact_phases",
    "detect_contacts",
    "foot_points",
    "gait_summary",
    "runs",
]

#: Foot order of the ``side`` axis.
SIDES: tuple[str, str] = ("left", "right")

#: Support states of :attr:`ContactPhases.support`.
FLIGHT, SINGLE_LEFT, SINGLE_RIGHT, DOUBLE = 0, 1, 2, 3


@dataclass(frozen=True)
class ContactThresholds:
    """Tuning of :func:`detect_contacts` (defaults tuned on the real clips of ../shared/data).

    Attributes:
        heel_height: m above the heel's rest height below which the heel may be in contact (0.04).
        toe_height: m above the toes' rest height below which the toes may be in contact (0.03).
        speed: horizontal speed, m/s, below which a point may be in contact (0.4).
        skate_height, skate_speed: a point within ``skate_height`` m of its rest height is in contact
            up to ``skate_speed`` m/s (0.01, 1.0): captured feet skate at touch-down (CMU heels slide
            at up to 0.9 m/s while on the floor); a swing passes that low only much faster (3 m/s).
        hysteresis: a point in contact leaves it only above this factor times the height or speed
            threshold (1.5).
        min_stance_s: stance phases shorter than this are removed, s (0.1).
        min_swing_s: swing gaps shorter than this are closed, s (0.1).
        smoothing_s: width of the moving average applied to positions before the speeds, s (0.1).
        ground_percentile: percentile of the foot points' heights taken as the ground and as each
            point kind's rest height (5).
        max_ground: highest ground accepted, m of world z (0.05): the readers put the floor at z = 0.
        max_rest: highest rest height of a point kind above the ground, m (0.12; ankle joints rest
            4-8 cm up). With ``max_ground`` it bounds where contact can be: feet that stay above
            about 0.05 + 0.12 + the height threshold (0.2 m) are never in stance.
        rest_spread: how far one foot's rest height may lie above its point kind's, m (0.03).
        min_clearance: a swing must lift the foot's lowest point this far above its rest height, m
            (0.015); a gap without it is the foot sliding or pivoting on the ground, kept as stance.
    """

    heel_height: float = 0.04
    toe_height: float = 0.03
    speed: float = 0.4
    skate_height: float = 0.01
    skate_speed: float = 1.0
    hysteresis: float = 1.5
    min_stance_s: float = 0.1
    min_swing_s: float = 0.1
    smoothing_s: float = 0.1
    ground_percentile: float = 5.0
    max_ground: float = 0.05
    max_rest: float = 0.12
    rest_spread: float = 0.03
    min_clearance: float = 0.015


@dataclass(frozen=True, eq=False)
class ContactPhases:
    """Per frame, which feet are on the ground.

    Attributes:
        fps: frames per second of the clip.
        stance: (N, 2) bool, column 0 the left foot, 1 the right foot: in contact with the ground.
        ground: detected ground height, m (world z).
        measured: (N, 2) bool, True where the foot had a valid point (None: every frame measured).
    """

    fps: float
    stance: np.ndarray
    ground: float
    measured: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return int(self.stance.shape[0])

    def intervals(self, side: int) -> list[tuple[int, int]]:
        """Stance phases of one foot (0 left, 1 right): (first, last) frame, inclusive."""
        return [(a, b) for a, b, on in runs(self.stance[:, side]) if on]

    @property
    def support(self) -> np.ndarray:
        """(N,) int8: 0 flight, 1 single support on the left foot, 2 on the right foot, 3 double."""
        s = self.stance.astype(np.int8)
        return (s[:, 0] * SINGLE_LEFT + s[:, 1] * SINGLE_RIGHT).astype(np.int8)


def runs(flags: np.ndarray) -> list[tuple[int, int, bool]]:
    """Maximal runs of equal values of a 1-D bool array: (first, last inclusive, value)."""
    flags = np.asarray(flags, dtype=bool)
    if flags.size == 0:
        return []
    edges = np.flatnonzero(flags[1:] != flags[:-1]) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges - 1, [flags.size - 1]])
    return [(int(a), int(b), bool(flags[a])) for a, b in zip(starts, ends, strict=True)]


def _moving_average(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average along axis 0 of (M, D) samples, edges padded with the end values."""
    if width <= 1 or len(x) < 2:
        return x
    half = width // 2
    padded = np.concatenate([np.repeat(x[:1], half, axis=0), x, np.repeat(x[-1:], half, axis=0)])
    csum = np.cumsum(np.concatenate([np.zeros((1, x.shape[1])), padded]), axis=0)
    return (csum[2 * half + 1:] - csum[:-2 * half - 1]) / (2 * half + 1)


def _horizontal_speed(xy: np.ndarray, ok: np.ndarray, fps: float, width: int) -> np.ndarray:
    """(N,) horizontal speed, m/s, of one point from its valid frames (0 elsewhere)."""
    speed = np.zeros(len(xy))
    idx = np.flatnonzero(ok)
    if len(idx) < 2:
        return speed
    smooth = _moving_average(xy[idx], width)
    vel = np.gradient(smooth, idx / fps, axis=0)
    speed[idx] = np.linalg.norm(vel, axis=1)
    return speed


def _hysteresis(height: np.ndarray, speed: np.ndarray, ok: np.ndarray, h_c: float,
                th: ContactThresholds) -> np.ndarray:
    """(N,) contact of one point with height threshold ``h_c``: it enters contact below (h_c, speed)
    or below (skate_height, skate_speed) and leaves above ``hysteresis`` times both pairs. Invalid
    frames hold the last state (the first valid state before the first valid frame)."""
    f = th.hysteresis
    enter = ((height < h_c) & (speed < th.speed)) | ((height < th.skate_height) & (speed < th.skate_speed))
    stay = (((height <= f * h_c) & (speed <= f * th.speed))
            | ((height <= f * th.skate_height) & (speed <= f * th.skate_speed)))
    contact = np.zeros(len(height), dtype=bool)
    good = np.flatnonzero(ok)
    if len(good) == 0:
        return contact
    state = bool(enter[good[0]])
    for k in range(good[0], len(height)):
        if ok[k]:
            state = bool(stay[k]) if state else bool(enter[k])
        contact[k] = state
    contact[:good[0]] = contact[good[0]]
    return contact


def _hold(values: np.ndarray, measured: np.ndarray, default: bool) -> np.ndarray:
    """Copy of ``values`` where unmeasured frames take the last measured value (the first one before
    any measurement; ``default`` if never measured)."""
    idx = np.flatnonzero(measured)
    if len(idx) == 0:
        return np.full(len(values), default)
    last = np.maximum.accumulate(np.where(measured, np.arange(len(values)), -1))
    last[last < 0] = idx[0]
    return values[last]


def _clean(stance: np.ndarray, lift: np.ndarray, th: ContactThresholds, fps: float) -> np.ndarray:
    """Stance of one foot after the duration rules.

    1. A swing in which the foot's lowest point (``lift``, (N,) m above rest, NaN where unmeasured)
       never rises above ``min_clearance`` is the foot sliding or pivoting on the ground: stance.
    2. Swing gaps shorter than ``min_swing_s`` are closed.
    3. Stance phases shorter than ``min_stance_s`` are removed.
    Runs at the clip's ends count too (a blip there is noise, not a step); in 2 and 3 a run that is the
    whole clip stays.
    """
    out = stance.copy()
    n = len(out)
    for a, b, on in runs(out):
        seen = lift[a:b + 1][np.isfinite(lift[a:b + 1])]
        if not on and len(seen) and seen.max() < th.min_clearance:
            out[a:b + 1] = True
    min_swing, min_stance = _frames(th.min_swing_s, fps), _frames(th.min_stance_s, fps)
    for a, b, on in runs(out):
        if not on and b - a + 1 < min_swing and (a, b) != (0, n - 1):
            out[a:b + 1] = True
    for a, b, on in runs(out):
        if on and b - a + 1 < min_stance and (a, b) != (0, n - 1):
            out[a:b + 1] = False
    return out


def _ground_and_rest(z: np.ndarray, ok: np.ndarray, th: ContactThresholds) -> tuple[float, np.ndarray]:
    """Ground height (m, world z) and the rest height above it of each point, (2, 2) [side, point], m.

    A point kind's rest height (both feet pooled) is at most ``max_rest``; one foot's may exceed its
    kind's by at most ``rest_spread`` (skeletons are not quite symmetric; a foot held up all clip long
    must not become the ground)."""
    rest = np.zeros((2, 2))
    if not ok.any():
        return 0.0, rest
    pct = th.ground_percentile
    ground = min(float(np.percentile(z[ok], pct)), th.max_ground)
    for j in range(2):
        if not ok[:, :, j].any():
            continue
        pooled = float(np.clip(np.percentile(z[:, :, j][ok[:, :, j]] - ground, pct), 0.0, th.max_rest))
        for side in range(2):
            mine = z[ok[:, side, j], side, j]
            rest[side, j] = pooled if not len(mine) else float(
                np.clip(np.percentile(mine - ground, pct), 0.0, pooled + th.rest_spread))
    return ground, rest


def detect_contacts(heel: np.ndarray, toe: np.ndarray, valid: np.ndarray, fps: float,
                    thresholds: ContactThresholds | None = None) -> ContactPhases:
    """Stance of each foot per frame from its heel and toe trajectories.

    Args:
        heel: (N, 2, 3) world positions of the ankle joints (left, right), m, z up.
        toe: (N, 2, 3) world positions of the balls of the feet (left, right), m.
        valid: (N, 2, 2) bool ``[frame, side, point]`` (point 0 heel, 1 toes): measured there.
            Toe rows are all False when the skeleton has no toes. Non-finite points count as invalid.
        fps: frames per second.
        thresholds: tuning; :class:`ContactThresholds` defaults when None.
    """
    th = thresholds or ContactThresholds()
    heel, toe = np.asarray(heel, dtype=float), np.asarray(toe, dtype=float)
    valid = np.asarray(valid, dtype=bool)
    n = heel.shape[0] if heel.ndim == 3 else -1
    if n < 1 or heel.shape != (n, 2, 3) or toe.shape != (n, 2, 3) or valid.shape != (n, 2, 2):
        raise ValueError(f"heel and toe must be (N>=1, 2, 3) and valid (N, 2, 2), got {heel.shape}, "
                         f"{toe.shape}, {valid.shape}")
    if not np.isfinite(fps) or fps <= 0:
        raise ValueError(f"fps must be a positive number, got {fps}")
    pts = np.stack([heel, toe], axis=2)  # (N, 2 sides, 2 points, 3)
    ok = valid & np.isfinite(pts).all(axis=-1)
    pts = np.where(ok[..., None], pts, 0.0)
    ground, rest = _ground_and_rest(pts[..., 2], ok, th)
    width = max(1, int(round(th.smoothing_s * fps)) | 1)
    limits = (th.heel_height, th.toe_height)
    stance = np.zeros((n, 2), dtype=bool)
    measured = ok.any(axis=2)
    for side in range(2):
        foot = np.zeros(n, dtype=bool)
        for j in range(2):
            good = ok[:, side, j]
            if not good.any():
                continue
            speed = _horizontal_speed(pts[:, side, j, :2], good, fps, width)
            height = pts[:, side, j, 2] - ground - rest[side, j]
            foot |= _hysteresis(height, speed, good, limits[j], th)
        heights = np.where(ok[:, side], pts[:, side, :, 2] - ground - rest[side], np.inf)
        lift = np.where(measured[:, side], heights.min(axis=1), np.nan)
        held = _hold(foot, measured[:, side], default=True)
        stance[:, side] = _clean(held, lift, th, fps)
    return ContactPhases(float(fps), stance, ground, measured)


def _frames(seconds: float, fps: float) -> int:
    """A duration in whole frames (at least 1)."""
    return max(1, int(round(seconds * fps)))


def foot_points(motion: HumanMotion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inputs of :func:`detect_contacts` from a motion: heel (N, 2, 3), toe (N, 2, 3), valid
    (N, 2, 2). A missing segment has its valid rows False (toes absent: the heel's positions stand in,
    so the arrays stay finite)."""
    n = motion.n_frames
    heel, toe = np.zeros((n, 2, 3)), np.zeros((n, 2, 3))
    valid = np.zeros((n, 2, 2), dtype=bool)
    for side, name in enumerate(SIDES):
        for j, seg in enumerate((f"{name}_foot", f"{name}_toes")):
            if motion.has(seg):
                (heel, toe)[j][:, side] = motion.position(seg)
                valid[:, side, j] = motion.valid[:, motion.index(seg)]
        if not motion.has(f"{name}_toes"):
            toe[:, side] = heel[:, side]
    return heel, toe, valid


def contact_phases(motion: HumanMotion, thresholds: ContactThresholds | None = None) -> ContactPhases:
    """Contact phases of a motion's feet (``left_foot``/``right_foot`` heels, ``*_toes`` balls)."""
    heel, toe, valid = foot_points(motion)
    return detect_contacts(heel, toe, valid, motion.fps, thresholds)


def _footprint(heel: np.ndarray, toe: np.ndarray | None, side: int, first: int, last: int) -> np.ndarray:
    """(2,) horizontal footprint of one stance phase: median over its frames of the heel-toe midpoint."""
    pts = heel[first:last + 1, side, :2]
    if toe is not None:
        pts = 0.5 * (pts + toe[first:last + 1, side, :2])
    return np.median(pts, axis=0)


def _stances(phases: ContactPhases, heel: np.ndarray, toe: np.ndarray | None) -> list[dict]:
    """Every stance phase of both feet in order of touch-down: side, first and last frame, footprint,
    whether it is a step (it begins after a swing, i.e. not at frame 0) and the frame its foot lifted
    off before it (None: the clip starts in that swing)."""
    out = []
    for side in range(2):
        last_end = None
        for first, last in phases.intervals(side):
            out.append({"side": side, "first": first, "last": last, "step": first > 0,
                        "lift_off": None if last_end is None else last_end + 1,
                        "at": _footprint(heel, toe, side, first, last)})
            last_end = last
    return sorted(out, key=lambda s: (s["first"], s["side"]))


def _step_pairs(stances: list[dict]) -> list[tuple[dict, dict]]:
    """(reference, step) for every step: the reference is the other foot's latest stance that began
    by the step's lift-off (by its touch-down where the clip starts in that swing). In a walk that is
    the stance foot the step swung past; in a two-footed jump, the other foot's take-off stance."""
    pairs = []
    for cur in stances:
        if not cur["step"]:
            continue
        by = cur["lift_off"] if cur["lift_off"] is not None else cur["first"] - 1
        ref = [p for p in stances if p["side"] != cur["side"] and p["first"] <= by]
        if ref:
            pairs.append((ref[-1], cur))
    return pairs


def _lateral_axis(heel: np.ndarray, toe: np.ndarray | None, frames: np.ndarray) -> np.ndarray:
    """(F, 2) unit horizontal axes to the person's left at the given frames: the normal of the mean
    heel-to-toe direction of both feet (world y where the toes are missing or point opposite ways)."""
    axis = np.tile([0.0, 1.0], (len(frames), 1))
    if toe is None:
        return axis
    fwd = (toe[frames, :, :2] - heel[frames, :, :2]).sum(axis=1)
    norm = np.linalg.norm(fwd, axis=1)
    ok = norm > 1e-3
    axis[ok] = np.stack([-fwd[ok, 1], fwd[ok, 0]], axis=1) / norm[ok, None]
    return axis


def _mean(values: list[float]) -> float | None:
    return round(float(np.mean(values)), 4) if len(values) else None


def gait_summary(phases: ContactPhases, heel: np.ndarray, toe: np.ndarray | None = None,
                 min_flight_s: float = 0.05) -> dict:
    """JSON-ready gait of a clip from its contact phases.

    Args:
        phases: from :func:`detect_contacts` / :func:`contact_phases`.
        heel, toe: (N, 2, 3) world positions, m (the arrays given to :func:`detect_contacts`); toe None
            (or the heel's positions) when the skeleton has no toes.
        min_flight_s: shorter flights are not counted (a gap of a frame or two between one foot's
            lift-off and the other's touch-down is within the detection's timing).

    Definitions: a step is a stance phase that begins after a swing (not the stance the clip starts
    in); its footprint is the median heel-toe midpoint over the stance. Step length (m): horizontal
    distance from the footprint of the other foot's stance that was current when the stepping foot
    lifted off (alternating feet); step duration (s): from that stance's touch-down to the step's (both
    must be steps); cadence: 60 / mean step duration, steps per minute. Step width (m): mean over the
    double-support frames where both feet are measured of the distance between the feet's heel-toe
    midpoints along the person's lateral axis (normal to the feet's mean heading). Flight: neither foot
    in stance. Fractions are of all frames. Null where a figure has nothing to average.
    """
    n, fps = phases.n_frames, phases.fps
    mid = heel if toe is None else 0.5 * (heel + toe)
    stances = _stances(phases, heel, toe)
    pairs = _step_pairs(stances)
    lengths = [float(np.linalg.norm(cur["at"] - ref["at"])) for ref, cur in pairs]
    durations = [(cur["first"] - ref["first"]) / fps for ref, cur in pairs if ref["step"]]
    measured = phases.measured if phases.measured is not None else np.ones((n, 2), dtype=bool)
    support = phases.support
    double = np.flatnonzero((support == DOUBLE) & measured.all(axis=1))
    widths = np.abs(np.einsum("ij,ij->i", mid[double, 0, :2] - mid[double, 1, :2],
                              _lateral_axis(heel, toe, double)))
    flights = [b - a + 1 for a, b, on in runs(support == FLIGHT) if on and b - a + 1 >= min_flight_s * fps]
    mean_duration = _mean(durations)
    return {
        "steps": {name: sum(p["step"] for p in stances if p["side"] == side)
                  for side, name in enumerate(SIDES)},
        "step_length_m": {"mean": _mean(lengths), "max": round(max(lengths), 4) if lengths else None},
        "step_width_m": _mean(widths),
        "step_duration_s": mean_duration,
        "cadence_steps_per_min": round(60.0 / mean_duration, 2) if mean_duration else None,
        "flight_phases": {"count": len(flights), "total_s": round(sum(flights) / fps, 4)},
        "double_support_fraction": round(float(np.mean(support == DOUBLE)), 4),
        "single_support_fraction": round(float(np.isin(support, (SINGLE_LEFT, SINGLE_RIGHT)).mean()), 4),
        "ground_m": round(phases.ground, 4),
        "feet_measured_fraction": {name: round(float(measured[:, side].mean()), 4)
                                   for side, name in enumerate(SIDES)},
    }
