"""Do the person's feet stay planted? Foot displacement and stepping detection from positions.

A foot's displacement is the largest distance, over the clip, of its ankle and toe joints from where
they were at the first frame (horizontal) and the largest rise above their lowest height (vertical).
Stepping, jumping or single support shows as a displacement beyond the thresholds below; a person
standing and gesturing sways a few centimetres at most.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retarget.motion import HumanMotion

HORIZONTAL_THRESHOLD = 0.10  # m
VERTICAL_THRESHOLD = 0.08  # m


@dataclass(frozen=True)
class FootMotion:
    """Per foot (``left``/``right``): max horizontal displacement and max rise, m; and the verdict."""

    horizontal: dict[str, float]
    vertical: dict[str, float]
    stepping: bool

    @property
    def max_displacement(self) -> float:
        values = list(self.horizontal.values()) + list(self.vertical.values())
        return max(values) if values else 0.0


def foot_motion(motion: HumanMotion) -> FootMotion:
    """Measure how far each foot moves over the clip (valid frames only)."""
    horizontal, vertical = {}, {}
    for side in ("left", "right"):
        h, v = [], []
        for seg in (f"{side}_foot", f"{side}_toes"):
            if not motion.has(seg):
                continue
            i = motion.index(seg)
            ok = motion.valid[:, i]
            if not ok.any():
                continue
            p = motion.positions[ok, i]
            h.append(float(np.max(np.linalg.norm(p[:, :2] - p[0, :2], axis=1))))
            v.append(float(np.max(p[:, 2]) - np.min(p[:, 2])))
        if h:
            horizontal[side] = max(h)
            vertical[side] = max(v)
    stepping = any(d > HORIZONTAL_THRESHOLD for d in horizontal.values()) or any(
        d > VERTICAL_THRESHOLD for d in vertical.values())
    return FootMotion(horizontal, vertical, stepping)
