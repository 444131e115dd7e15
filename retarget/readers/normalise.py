"""The project's world frame for every capture: a raw capture's axes and unit -> z up, metres.

A reader delivers canonical segment poses in the source's own axes and length unit.
:func:`plan_normalisation` decides, from whole-clip statistics that a :class:`ClipStatistics`
gives, one :class:`Normalisation`; :meth:`Normalisation.apply` then takes any run of frames to
the world frame, and :func:`record_normalisation` writes what was decided into ``info``. The
decisions, in order:

1. the up axis becomes z (a proper rotation: Y-up ``(x, y, z)`` becomes Z-up ``(z, x, y)``):
   the user's, else the format's, else Y or Z, whichever the body's top is higher along above
   its feet, on average;
2. the unit becomes metres: the user's, else the format's, else the one (m, cm, mm, inch or CMU
   units of 0.056444 m) that gives the body height (:func:`retarget.readers.body.body_height`) the
   one closest to :data:`TYPICAL_HEIGHT_M`;
3. the ground goes to z = 0 (:class:`retarget.readers.body.GroundSamples`): the median height of
   the lowest foot joint over the frames where that foot stands still, so z = 0 is the level of
   the joint centres of a planted foot (its ball or ankle), not of the sole;
4. a turn about z makes the person face +x at frame 0 (y = their left: from the right to the
   left hip, or shoulder where the hips are missing);
5. a horizontal shift puts the pelvis above the origin at frame 0.

:func:`finish_motion` does all this for a capture in memory; :mod:`retarget.readers.bvh_stream`
does it for a BVH file of any length, gathering the statistics over a disk spool.

``info`` gets: ``format``; the reader's ``convention`` and ``mapping`` (canonical segment -> source
name); ``unit``, ``unit_scale`` (m per unit), ``unit_guessed``; ``up_axis``, ``up_guessed``;
``height_m`` (stature, m: the larger of the leg-bone estimate (thigh + shank) / 0.491 and the
head-top extent) and ``height_from``; ``head_top_m`` (90th percentile of the head top above the
lowest foot joint, m) and ``head_top_from``; ``n_frames``, ``fps``; ``invalid_frames`` (segment ->
frames not valid); ``ground``, ``ground_offset_m``; ``heading``, ``heading_deg`` (the turn about z
that was removed); ``chirality_ok`` (frame 0 has the toes ahead of the ankles; ``None`` without
toes; False, with a note, for mirrored or left/right-swapped data) and ``toes_ahead_m``; ``notes``
(a list of remarks) where there is something to say.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Protocol

import numpy as np

from retarget.errors import InputError
from retarget.motion import CANONICAL_SEGMENTS, HumanMotion
from retarget.readers.body import (
    HEAD_JOINT_TO_VERTEX_M,
    ClipMeasures,
    body_height,
    estimate_ground,
    heading_frames,
    heading_yaw,
    invalid_counts,
    top_offsets,
)
from retarget.readers.common import (
    UNIT_SCALES,
    RawCapture,
    matrix_to_quat,
    normalize_quats,
    parse_unit,
    parse_up,
    quat_multiply,
    yaw_quat,
)

#: Height (m) of a typical adult; units are guessed by the closest height in log scale.
TYPICAL_HEIGHT_M = 1.7

#: Rotation taking Y-up source coordinates to the Z-up world: (x, y, z) -> (z, x, y).
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def guess_unit(height_units: float) -> str:
    """The unit in which ``height_units`` is closest (in log scale) to a typical adult height."""
    if not math.isfinite(height_units) or height_units <= 0:
        return "m"
    return min(UNIT_SCALES, key=lambda u: abs(math.log(height_units * UNIT_SCALES[u] / TYPICAL_HEIGHT_M)))


def up_matrix(up: str) -> np.ndarray:
    """Rotation (3, 3) from a source with the given up axis to the Z-up world."""
    return Y_UP_TO_Z_UP.copy() if parse_up(up) == "y" else np.eye(3)


def heading_matrix(yaw: float) -> np.ndarray:
    """Rotation (3, 3) by ``-yaw`` rad about z (it turns a heading of ``yaw`` to +x)."""
    c, s = math.cos(-yaw), math.sin(-yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Normalisation:
    """How a capture goes from its source axes and unit to the world frame: a position ``p``
    becomes ``Rz(-yaw) (scale R_up p - ground e_z) - shift`` (m), an orientation ``q`` becomes
    ``qz(-yaw) q_up q``.

    Attributes:
        up_axis: ``"y"`` or ``"z"``, the source's up axis (``R_up`` = :func:`up_matrix`).
        up_guessed: True when guessed from the body.
        unit: the source's length unit (a name of ``UNIT_SCALES`` or ``"<scale> m"``).
        scale: metres per source unit.
        unit_guessed: True when guessed from the body height.
        ground: height (m) of the ground in the Z-up, metre frame.
        ground_how: how the ground was found.
        yaw: the heading (rad about z) removed.
        heading_how: which left/right pair gave it.
        shift: (3,) the horizontal offset (m, z = 0) removed after the turn.
    """

    up_axis: str
    up_guessed: bool
    unit: str
    scale: float
    unit_guessed: bool
    ground: float
    ground_how: str
    yaw: float
    heading_how: str
    shift: np.ndarray

    @cached_property
    def up_rotation(self) -> np.ndarray:
        return up_matrix(self.up_axis)

    @cached_property
    def heading_rotation(self) -> np.ndarray:
        return heading_matrix(self.yaw)

    @cached_property
    def _up_quat(self) -> np.ndarray:
        return matrix_to_quat(self.up_rotation)

    def apply(self, positions: np.ndarray, orientations: np.ndarray,
              head_top: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Frames in the world frame: positions (M, S, 3) and head top (M, 3) or None in source
        axes and unit, orientations (M, S, 4) unit quaternions x, y, z, w in the source world
        -> new arrays of the same shapes (the head top is not shifted: only its height is used)."""
        rot = self.up_rotation
        pos = positions @ rot.T
        quat = quat_multiply(self._up_quat, orientations)
        top = None if head_top is None else head_top @ rot.T
        pos = pos * self.scale
        if top is not None:
            top = top * self.scale
        pos[..., 2] -= self.ground
        if top is not None:
            top[:, 2] -= self.ground
        rz = self.heading_rotation
        pos = pos @ rz.T
        quat = quat_multiply(yaw_quat(-self.yaw), quat)
        if top is not None:
            top = top @ rz.T
        pos -= self.shift
        return pos, quat, top


class ClipStatistics(Protocol):
    """The whole-clip statistics of a raw capture that :func:`plan_normalisation` asks for, stage
    by stage (each stage's frame depends on the decisions before it).

    Attributes:
        segments: the canonical segments, S of them, in ``CANONICAL_SEGMENTS`` order.
    """

    segments: tuple[str, ...]

    def up_direction(self) -> np.ndarray:
        """(3,) the mean over frames of :func:`retarget.readers.body.top_offsets`, source axes."""
        ...

    def body_height(self, up_axis: str) -> float:
        """:func:`retarget.readers.body.body_height` in the source unit, with ``up_axis`` turned to z."""
        ...

    def ground(self, rotation: np.ndarray, scale: float) -> tuple[float, str]:
        """:meth:`retarget.readers.body.GroundSamples.level` of the positions turned by
        ``rotation`` (3, 3) and scaled to metres by ``scale``."""
        ...

    def leading_frames(self, rotation: np.ndarray, scale: float,
                       ground: float) -> tuple[np.ndarray, np.ndarray]:
        """Positions (M, S, 3) turned, scaled and lowered by ``ground`` (m), and valid (M, S), of
        frames 0 .. M - 1: two at least (where the clip has them), and up to the first frame where
        each left/right pair of :func:`retarget.readers.body.heading_yaw` is valid."""
        ...


def plan_normalisation(clip: ClipStatistics, *, unit: str | float | None = None, up: str | None = None,
                       known_unit: str | None = None, known_up: str | None = None) -> Normalisation:
    """The normalisation of a capture (the module docstring's steps 1 to 5).

    Args:
        clip: its statistics.
        unit, up: the user's overrides (``None``: take the known value, else guess).
        known_unit, known_up: what the format itself defines (``None``: unknown, guess).

    Raises:
        OptionError: a bad unit or up override.
    """
    if up is not None or known_up is not None:
        up_axis, up_guessed = parse_up(up if up is not None else known_up), False
    else:
        d = clip.up_direction()
        up_axis, up_guessed = ("y" if d[1] >= d[2] else "z"), True
    if unit is not None or known_unit is not None:
        (unit_name, scale), unit_guessed = parse_unit(unit if unit is not None else known_unit), False
    else:
        unit_name = guess_unit(clip.body_height(up_axis))
        scale, unit_guessed = UNIT_SCALES[unit_name], True
    rot = up_matrix(up_axis)
    ground, ground_how = clip.ground(rot, scale)
    lead, lead_valid = clip.leading_frames(rot, scale, ground)
    yaw, heading_how = heading_yaw(clip.segments, lead, lead_valid)
    # frame 0 of the first two frames turned (the arithmetic of turning the whole clip)
    shift = (lead[:2] @ heading_matrix(yaw).T)[0, clip.segments.index("pelvis")].copy()
    shift[2] = 0.0
    return Normalisation(up_axis, up_guessed, unit_name, scale, unit_guessed, ground, ground_how, yaw,
                         heading_how, shift)


def reader_info(fmt: str, info: dict[str, Any]) -> dict[str, Any]:
    """A clip's ``info`` before the normalisation: the format and (copies of) the reader's facts."""
    out: dict[str, Any] = {"format": fmt}
    out.update({k: list(v) if isinstance(v, list) else v for k, v in info.items()})
    return out


def require_trunk(segments: tuple[str, ...], source: str) -> None:
    """InputError unless the capture has the pelvis and chest segments."""
    for name in ("pelvis", "chest"):
        if name not in segments:
            raise InputError(source, None, f"the capture has no {name} segment (required)")


def record_normalisation(info: dict, norm: Normalisation, measures: ClipMeasures, *, n_frames: int,
                         fps: float, invalid_frames: dict[str, int]) -> None:
    """Write the normalisation and the measures of the normalised clip into ``info`` (in place).

    The stature is the leg-bone estimate, or the head-top extent where that is larger or the legs
    are missing (a head joint without a head top is taken :data:`HEAD_JOINT_TO_VERTEX_M` below the
    vertex).
    """
    extent_m = measures.head_top_m()
    leg_stature = measures.leg_stature()
    has_top = measures.has_top
    extent_stature = extent_m + (0.0 if has_top else HEAD_JOINT_TO_VERTEX_M)
    if leg_stature is None or extent_stature > leg_stature:
        stature, stature_from = extent_stature, "head-top extent" + ("" if has_top else " + 0.10 m")
    else:
        stature, stature_from = leg_stature, "leg bones: (thigh + shank) / 0.491"
    chirality_ok, toe_ahead = measures.chirality or (None, None)
    info.update({
        "unit": norm.unit, "unit_scale": norm.scale, "unit_guessed": norm.unit_guessed,
        "up_axis": norm.up_axis, "up_guessed": norm.up_guessed,
        "height_m": round(stature, 4),
        "height_from": stature_from,
        "head_top_m": round(extent_m, 4),
        "head_top_from": "head top" if has_top else "head joint (no head top in the source)",
        "n_frames": n_frames, "fps": fps,
        "invalid_frames": invalid_frames,
        "ground": norm.ground_how, "ground_offset_m": round(norm.ground, 6),
        "heading": norm.heading_how, "heading_deg": round(math.degrees(norm.yaw), 3),
        "chirality_ok": chirality_ok,
    })
    if toe_ahead is not None:
        info["toes_ahead_m"] = round(toe_ahead, 4)
    if chirality_ok is False:
        info.setdefault("notes", []).append(
            "toes are behind the ankles at frame 0: the data may be mirrored or have left and right swapped")


class ArrayClip:
    """:class:`ClipStatistics` of a capture in memory: positions (N, S, 3) and head top (N, 3) or
    None in source axes and unit, valid (N, S), at ``fps`` frames per second."""

    def __init__(self, segments: tuple[str, ...], positions: np.ndarray, head_top: np.ndarray | None,
                 valid: np.ndarray, fps: float):
        self.segments, self.positions, self.head_top = segments, positions, head_top
        self.valid, self.fps = valid, fps
        self._turned: tuple[np.ndarray, np.ndarray] | None = None       # (rotation, positions turned by it)
        self._metres: tuple[np.ndarray, float, np.ndarray] | None = None  # (rotation, scale, positions in m)

    def up_direction(self) -> np.ndarray:
        return np.mean(top_offsets(self.segments, self.positions, self.head_top), axis=0)

    def body_height(self, up_axis: str) -> float:
        rot = up_matrix(up_axis)
        top = None if self.head_top is None else self.head_top @ rot.T
        return body_height(self.segments, self._rotated(rot), top)

    def _rotated(self, rotation: np.ndarray) -> np.ndarray:
        if self._turned is None or not np.array_equal(self._turned[0], rotation):
            self._turned = (rotation, self.positions @ rotation.T)
        return self._turned[1]

    def _in_metres(self, rotation: np.ndarray, scale: float) -> np.ndarray:
        if self._metres is None or self._metres[1] != scale or not np.array_equal(self._metres[0], rotation):
            self._metres = (rotation, scale, self._rotated(rotation) * scale)
        return self._metres[2]

    def ground(self, rotation: np.ndarray, scale: float) -> tuple[float, str]:
        return estimate_ground(self.segments, self._in_metres(rotation, scale), self.valid, self.fps)

    def leading_frames(self, rotation: np.ndarray, scale: float,
                       ground: float) -> tuple[np.ndarray, np.ndarray]:
        m = max(heading_frames(self.segments, self.valid), 2)
        pos = self._in_metres(rotation, scale)[:m].copy()
        pos[..., 2] -= ground
        return pos, self.valid[:m]


def finish_motion(
    raw: RawCapture, source: str, *, fmt: str,
    unit: str | float | None = None, up: str | None = None,
    known_unit: str | None = None, known_up: str | None = None,
) -> HumanMotion:
    """A raw capture normalised into the world frame (see the module docstring), with its ``info``.

    Args:
        raw: the reader's output.
        source: the file, for messages and ``HumanMotion.source``.
        fmt: format name for ``info["format"]``.
        unit, up: the user's overrides (``None``: take the known value, else guess).
        known_unit, known_up: what the format itself defines (``None``: unknown, guess).

    Raises:
        InputError: missing trunk, non-finite values.
        OptionError: a bad unit or up override.
    """
    segments = tuple(raw.segments)
    order = [s for s in CANONICAL_SEGMENTS if s in segments]
    pos, quat, valid = raw.positions, raw.orientations, raw.valid
    if list(segments) != order:
        perm = [segments.index(s) for s in order]
        pos, quat, valid, segments = pos[:, perm], quat[:, perm], valid[:, perm], tuple(order)
    require_trunk(segments, source)
    pos = np.asarray(pos, dtype=float)
    quat = normalize_quats(np.asarray(quat, dtype=float))
    valid = np.asarray(valid, dtype=bool)
    top = None if raw.head_top is None else np.asarray(raw.head_top, dtype=float)
    for arr, what in ((pos, "position"), (quat, "orientation")):
        bad = ~np.isfinite(arr).all(axis=-1)
        if bad.any():
            k, j = np.argwhere(bad)[0]
            raise InputError(source, f"frame {k}", f"non-finite {what} of segment {segments[j]}")
    if top is not None and not np.isfinite(top).all():
        top = None
    info = reader_info(fmt, raw.info)
    norm = plan_normalisation(ArrayClip(segments, pos, top, valid, raw.fps), unit=unit, up=up,
                              known_unit=known_unit, known_up=known_up)
    pos, quat, top = norm.apply(pos, quat, top)
    measures = ClipMeasures(segments)
    measures.add(pos, top, valid)
    record_normalisation(info, norm, measures, n_frames=int(pos.shape[0]), fps=float(raw.fps),
                         invalid_frames=invalid_counts(segments, valid))
    return HumanMotion(raw.fps, segments, pos, quat, valid, source, info)
