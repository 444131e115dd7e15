"""The stepping figures of a trajectory: steps, base travel, stance slip, sole penetration, contact
agreement with the person and foot skate.

Definitions (world z up, ground z = 0; soles are the profile's sole frames and rectangles; per-frame
differences are forward differences between consecutive frames):

- a robot sole is *on the ground* at a frame when its lowest corner is within
  :data:`GROUND_TOLERANCE` of z = 0 and it moved less than :data:`SKATE_SPEED` horizontally since
  the previous frame;
- *steps per foot*: the runs of stance that begin after a swing, on the captured frames (the
  person's from their contact phases; the robot's from its stance flags, the sole fixed on the floor:
  a landing in the held end, below a foot the person still had in the air, is not counted);
- *stance slip*: per stance, the largest distance (3-D) of a sole corner from where it was at the
  stance's first frame (a turn on the spot counts); the figure is the largest over the stances;
- *penetration*: the lowest sole corner over the trajectory (negative: below the floor);
- *contact F1*: the robot's soles on the ground against the person's stance, over the clip's frames
  of both feet (2 x frames samples);
- *foot skate*: the share of frames (both feet) at which a sole is within :data:`GROUND_TOLERANCE`
  of the floor yet moves faster than :data:`SKATE_SPEED` per frame (the kinematic retargeters'
  measure);
- *base travel ratio*: the base's horizontal path over the person's pelvis path times the leg
  scale, both sampled every :data:`TRAVEL_SAMPLE_S` (so tracker noise does not add length).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["GROUND_TOLERANCE", "SKATE_SPEED", "TRAVEL_SAMPLE_S", "path_length", "stepping_figures", "steps"]

#: A sole corner this close to z = 0 (m) touches the floor.
GROUND_TOLERANCE = 0.002
#: Horizontal sole motion per frame above which a sole on the floor skates (m per frame).
SKATE_SPEED = 0.01
#: Sampling period of the travelled paths, s.
TRAVEL_SAMPLE_S = 0.25


def steps(contact: np.ndarray) -> int:
    """Stance runs that begin after a swing in a (N,) bool contact sequence."""
    c = np.asarray(contact, dtype=bool)
    return int(np.sum(c[1:] & ~c[:-1]))


def path_length(xy: np.ndarray, fps: float) -> float:
    """Horizontal path length (m) of positions (N, 2), sampled every :data:`TRAVEL_SAMPLE_S`
    (the last frame included)."""
    if len(xy) < 2:
        return 0.0
    stride = max(1, int(round(TRAVEL_SAMPLE_S * fps)))
    idx = np.unique(np.append(np.arange(0, len(xy), stride), len(xy) - 1))
    return float(np.sum(np.linalg.norm(np.diff(xy[idx], axis=0), axis=1)))


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) inclusive of each run of True in a (N,) bool array."""
    f = np.concatenate([[False], np.asarray(flags, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(f.astype(int)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _f1(predicted: np.ndarray, truth: np.ndarray) -> float:
    tp = float(np.sum(predicted & truth))
    fp, fn = float(np.sum(predicted & ~truth)), float(np.sum(~predicted & truth))
    return 1.0 if tp + fp + fn == 0 else 2 * tp / (2 * tp + fp + fn)


def stepping_figures(sole_corners: np.ndarray, planned: np.ndarray, human: np.ndarray, base_xy: np.ndarray,
                     person_travel: float, fps: float, clip: slice) -> dict[str, Any]:
    """The figures of the module docstring.

    Args:
        sole_corners: (N, 2, 4, 3) the corners of each sole's rectangle (left, right), world, m.
        planned: (N, 2) bool, the robot's stance (the soles held fixed: the trajectory's
            ``contacts``). human: (N, 2) bool, the person's stance (on the output timeline).
        base_xy: (N, 2) m. person_travel: the person's pelvis path length times the leg scale, m.
        fps: Hz. clip: the captured frames of the timeline (F1 and steps are counted on them).
    """
    centre = sole_corners.mean(axis=2)                     # (N, 2, 3)
    lowest_corner = sole_corners[..., 2].min(axis=2)       # (N, 2)
    moved = np.zeros(centre.shape[:2])
    moved[1:] = np.linalg.norm(np.diff(centre[:, :, :2], axis=0), axis=2)
    near = lowest_corner <= GROUND_TOLERANCE
    on_ground = near & (moved < SKATE_SPEED)
    slip = 0.0
    for side in (0, 1):
        for first, last in _runs(planned[:, side]):
            away = np.linalg.norm(sole_corners[first:last + 1, side] - sole_corners[first, side], axis=-1)
            slip = max(slip, float(away.max()))
    robot_travel = path_length(base_xy, fps)
    within = slice(max(clip.start - 1, 0), clip.stop)    # landings on the captured frames
    return {
        "steps_person": {"left": steps(human[clip, 0]), "right": steps(human[clip, 1])},
        "steps_robot": {"left": steps(planned[within, 0]), "right": steps(planned[within, 1])},
        "base_travel_m": robot_travel, "person_travel_scaled_m": person_travel,
        "base_travel_ratio": robot_travel / person_travel if person_travel > 1e-6 else None,
        "stance_slip_mm": 1e3 * slip,
        "sole_penetration_mm": 1e3 * float(min(0.0, float(lowest_corner.min()))),
        "contact_f1": _f1(on_ground[clip].ravel(), human[clip].ravel()),
        "foot_skate_percent": 100.0 * float(np.mean(near & (moved >= SKATE_SPEED))),
    }
