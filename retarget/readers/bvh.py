"""BVH (Biovision hierarchy) files as :class:`~retarget.motion.HumanMotion`; the BVH toolkit in one namespace.

:func:`load_bvh` reads a file (:mod:`retarget.readers.bvh_parse`), poses its joints
(:mod:`retarget.readers.bvh_kinematics`), maps them to canonical segments
(:mod:`retarget.skeletons`) and normalises them (:mod:`retarget.readers.normalise`): z up,
metres, ground at z = 0, facing +x. A segment's position is its joint's origin, its orientation
the joint frame in the world. The unit (m, cm, mm, inch, CMU units) is guessed from the body
height and the up axis (Y or Z) from the body, both overridable. :mod:`retarget.readers.bvh_stream`
reads files of any length in bounded memory, to the same result.

The clip types (:mod:`retarget.readers.bvh_clip`), parsing, kinematics, building and re-encoding
clips (:mod:`retarget.readers.bvh_edit`) and writing them (:mod:`retarget.readers.bvh_write`) are
re-exported here.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from retarget.errors import InputError
from retarget.motion import CANONICAL_SEGMENTS, HumanMotion
from retarget.readers.bvh_clip import POSITION_CHANNELS, ROTATION_CHANNELS, BvhClip, BvhJoint, first_end_site
from retarget.readers.bvh_edit import (
    clip_from_poses,
    reencode,
    rename_joints,
    rotate_world,
    scale_clip,
    set_rotation_order,
)
from retarget.readers.bvh_kinematics import forward_kinematics, local_poses, matrix_quats
from retarget.readers.bvh_parse import motion_header, parse_bvh, parse_hierarchy, read_bvh
from retarget.readers.bvh_write import format_bvh, write_bvh
from retarget.readers.common import RawCapture, check_fps
from retarget.readers.normalise import finish_motion
from retarget.skeletons import SkeletonMatch, resolve_skeleton

__all__ = [
    "MAX_COORDINATE", "POSITION_CHANNELS", "ROTATION_CHANNELS", "BvhClip", "BvhJoint", "clip_from_poses",
    "format_bvh", "forward_kinematics", "load_bvh", "local_poses", "motion_from_clip", "motion_header",
    "parse_bvh", "parse_hierarchy", "read_bvh", "reencode", "rename_joints", "rotate_world", "scale_clip",
    "set_rotation_order", "snap_fps", "write_bvh",
]

#: Joint coordinates beyond this (file units: 100 km in cm) are rejected as corrupt.
MAX_COORDINATE = 1e7


def load_bvh(
    path: str | Path, *, unit: str | float | None = None, up: str | None = None,
    mapping: str | Path | Mapping[str, str] | None = None, convention: str | None = None,
    fps: float | None = None,
) -> HumanMotion:
    """Load a BVH file as a normalised :class:`HumanMotion` (z up, metres, ground z = 0, facing +x).

    Args:
        path: the file.
        unit: length unit override (``"m"``, ``"cm"``, ``"mm"``, ``"inch"``, ``"cmu"`` or metres
            per unit); guessed from the body height when ``None``.
        up: ``"y"`` or ``"z"``; guessed from the body when ``None``.
        mapping: a mapping file (or dict) ``{canonical_segment: joint_name}``; else the naming
            convention is recognised from the joint names.
        convention: force a naming convention (see :mod:`retarget.skeletons`).
        fps: override the frame rate given by ``Frame Time``.

    Raises:
        InputError: a malformed file, an unknown skeleton, corrupt joint coordinates (one line
            naming the file and the line or frame).
    """
    clip = read_bvh(path)
    return motion_from_clip(clip, str(path), unit=unit, up=up, mapping=mapping, convention=convention,
                            fps=fps)


def motion_from_clip(
    clip: BvhClip, source: str = "<memory>", *, unit: str | float | None = None, up: str | None = None,
    mapping: str | Path | Mapping[str, str] | None = None, convention: str | None = None,
    fps: float | None = None,
) -> HumanMotion:
    """A parsed clip as a normalised :class:`HumanMotion` (see :func:`load_bvh`)."""
    match = resolve_skeleton(clip.names, source, mapping=mapping, convention=convention)
    pos, rot = forward_kinematics(clip)
    segments, idx, end = segment_joints(clip, match)
    bad = first_corrupt_frame(pos, rot)
    if bad is not None:
        raise InputError(source, f"frame {bad}", "joint coordinates out of range (corrupt values?)")
    n = clip.n_frames
    quats = matrix_quats(rot[:, idx].reshape(-1, 3, 3)).reshape(n, len(idx), 4)
    head_top = None if end is None else pos[:, end]
    rate, info = clip_info(match, clip, fps)
    raw = RawCapture(rate, segments, pos[:, idx], quats, np.ones((n, len(idx)), dtype=bool), head_top, info)
    return finish_motion(raw, source, fmt="bvh", unit=unit, up=up)


def segment_joints(clip: BvhClip, match: SkeletonMatch) -> tuple[tuple[str, ...], list[int], int | None]:
    """The canonical segments a skeleton match found (in ``CANONICAL_SEGMENTS`` order), the index of
    each one's joint in ``clip.joints``, and the index of the head's End Site (the head top), or
    ``None``."""
    segments = tuple(s for s in CANONICAL_SEGMENTS if s in match.mapping)
    idx = [clip.index(match.mapping[s]) for s in segments]
    end = first_end_site(clip, clip.index(match.mapping["head"])) if "head" in match.mapping else None
    return segments, idx, end


def first_corrupt_frame(positions: np.ndarray, rotations: np.ndarray) -> int | None:
    """The first frame whose joint positions (N, J, 3) reach :data:`MAX_COORDINATE` or whose
    rotations (N, J, 3, 3) are not finite, or ``None``."""
    with np.errstate(invalid="ignore"):
        bad = ~(np.isfinite(rotations).all(axis=(1, 2, 3))
                & (np.abs(positions) < MAX_COORDINATE).all(axis=(1, 2)))
    return int(np.flatnonzero(bad)[0]) if bad.any() else None


def clip_info(match: SkeletonMatch, clip: BvhClip, fps: float | None) -> tuple[float, dict[str, Any]]:
    """The frame rate (``Frame Time`` snapped by :func:`snap_fps`, or the ``fps`` override) and the
    reader's facts for ``info``: convention, variant, mapping, convention score, joint count, frame time."""
    rate = snap_fps(clip.fps)
    info: dict[str, Any] = {
        "convention": match.convention, "variant": match.variant, "mapping": dict(match.mapping),
        "convention_score": round(match.score, 3),
        "joints": len(clip.names), "frame_time": clip.frame_time,
    }
    if fps is not None:
        rate = check_fps(fps)
        info["fps_overridden"] = True
    return rate, info


def snap_fps(fps: float, tolerance: float = 1e-4) -> float:
    """The integer rate a rounded ``Frame Time`` stands for (0.0333333 s -> 30 fps), else ``fps``:
    a rate within ``tolerance`` (relative) of an integer is taken to be that integer."""
    nearest = round(fps)
    return float(nearest) if nearest > 0 and abs(fps - nearest) <= tolerance * fps else float(fps)
