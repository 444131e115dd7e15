"""Post-processing shared by every reader: a raw capture -> a normalised :class:`HumanMotion`.

A reader delivers a :class:`RawCapture`: canonical segments in the source's own axes and unit.
:func:`finish_motion` then, in this order,

1. turns the source's up axis into z (a proper rotation: Y-up ``(x, y, z)`` becomes Z-up
   ``(z, x, y)``), guessing Y or Z from the body when neither the user nor the format says;
2. scales to metres, guessing the unit (m, cm, mm, inch or CMU units of 0.056444 m) from the body
   height (the 90th percentile over frames of the head top above the lowest foot joint) when neither
   the user nor the format says;
3. puts the ground at z = 0: the median height of the lowest foot joint (foot or toes segment
   position) over the frames where that foot stands still. So z = 0 is the level of the joint
   centres of a planted foot (its ball or ankle), a few centimetres above the sole;
4. turns the motion about z so that the person faces +x at frame 0 (y = their left: from the right
   to the left hip, or shoulder where the hips are missing);
5. shifts it horizontally so that the pelvis is above the origin at frame 0;
6. checks chirality: in frame 0 the toes should be ahead (+x) of the ankles; ``info["chirality_ok"]``
   is False (with a note) when they are behind, the sign of mirrored or left/right-swapped data.

``info`` gets: ``format``; the reader's ``convention`` and ``mapping`` (canonical segment -> source
name); ``unit``, ``unit_scale`` (m per unit), ``unit_guessed``; ``up_axis``, ``up_guessed``;
``height_m`` (estimated stature: the larger of the leg-bone estimate (thigh + shank) / 0.491 and
the head-top extent, see :func:`estimate_stature`) and ``height_from``; ``head_top_m`` (90th
percentile of the head top above the lowest foot joint); ``n_frames``, ``fps``;
``invalid_frames`` (segment -> frames not valid); ``ground``, ``ground_offset_m``; ``heading``,
``heading_deg`` (the rotation about z that was removed); ``chirality_ok`` (``None`` without toes)
and ``toes_ahead_m``; ``notes`` (a list of remarks) where there is something to say.

Everything here is a pure function of arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.errors import InputError, OptionError
from retarget.motion import CANONICAL_SEGMENTS, HumanMotion

#: Metres per unit of each length unit a capture may use.
UNIT_SCALES: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.056444}

#: Height (m) of a typical adult; units are guessed by the closest height in log scale.
TYPICAL_HEIGHT_M = 1.7

#: Rotation taking Y-up source coordinates to the Z-up world: (x, y, z) -> (z, x, y).
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])

#: A foot point moving slower than this (m/s, over :data:`STILL_WINDOW_S`) is still.
STILL_SPEED = 0.15
#: Half-width (s) of the window over which foot motion is measured.
STILL_WINDOW_S = 0.1

_FEET = {"left": ("left_foot", "left_toes"), "right": ("right_foot", "right_toes")}


@dataclass
class RawCapture:
    """Canonical segment data as a source gives it: its own axes and length unit.

    Attributes:
        fps: frames per second.
        segments: canonical segment names, S of them, in CANONICAL_SEGMENTS order.
        positions: (N, S, 3) proximal-joint positions, source axes and unit.
        orientations: (N, S, 4) segment orientations in the source world, quaternions x, y, z, w.
        valid: (N, S) bool, True where the source measured the segment.
        head_top: (N, 3) top of the head where the source has it (BVH head End Site, Xsens
            pTopOfHead), else ``None``; only used to measure height.
        info: reader facts, merged into ``HumanMotion.info``.
    """

    fps: float
    segments: tuple[str, ...]
    positions: np.ndarray
    orientations: np.ndarray
    valid: np.ndarray
    head_top: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)


# --- units and axes -----------------------------------------------------------------------------

def parse_unit(unit: str | float) -> tuple[str, float]:
    """(name, metres per unit) for a unit name in :data:`UNIT_SCALES` or a positive number."""
    if isinstance(unit, str):
        key = unit.strip().lower()
        aliases = {"in": "inch", "inches": "inch", "meter": "m", "metre": "m", "cmu_units": "cmu"}
        key = aliases.get(key, key)
        if key in UNIT_SCALES:
            return key, UNIT_SCALES[key]
        try:
            unit = float(key)
        except ValueError:
            raise OptionError(f"unknown unit {unit!r}: use one of {', '.join(UNIT_SCALES)} or metres per unit") from None
    if isinstance(unit, bool) or not isinstance(unit, (int, float)):
        raise OptionError(f"unit must be a name or a number, got {unit!r}")
    scale = float(unit)
    if not math.isfinite(scale) or scale <= 0:
        raise OptionError(f"unit scale must be a positive number of metres per unit, got {unit!r}")
    return f"{scale:g} m", scale


def parse_up(up: str) -> str:
    """Validate an up-axis option: ``"y"`` or ``"z"``."""
    key = str(up).strip().lower()
    if key not in ("y", "z"):
        raise OptionError(f"up axis must be 'y' or 'z', got {up!r}")
    return key


def guess_unit(height_units: float) -> str:
    """The unit in which ``height_units`` is closest (in log scale) to a typical adult height."""
    if not math.isfinite(height_units) or height_units <= 0:
        return "m"
    return min(UNIT_SCALES, key=lambda u: abs(math.log(height_units * UNIT_SCALES[u] / TYPICAL_HEIGHT_M)))


def up_matrix(up: str) -> np.ndarray:
    """Rotation (3, 3) from a source with the given up axis to the Z-up world."""
    return Y_UP_TO_Z_UP.copy() if parse_up(up) == "y" else np.eye(3)


def guess_up_axis(top: np.ndarray, feet: np.ndarray) -> str:
    """``"y"`` or ``"z"``: the axis along which the body's top is highest above its feet.

    Args:
        top: (N, 3) head top (or head) positions, source axes.
        feet: (N, K, 3) foot point positions, source axes.
    """
    d = np.mean(top - feet.mean(axis=1), axis=0)
    return "y" if d[1] >= d[2] else "z"


# --- quaternions --------------------------------------------------------------------------------

def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions x, y, z, w (broadcasting, sign kept)."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def matrix_to_quat(matrix: np.ndarray) -> np.ndarray:
    """Quaternion x, y, z, w (w >= 0) of one proper rotation matrix (3, 3)."""
    return Rotation.from_matrix(matrix).as_quat(canonical=True)


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion x, y, z, w of a rotation by ``yaw`` rad about z."""
    return np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])


def normalize_quats(q: np.ndarray) -> np.ndarray:
    """Unit quaternions along the last axis."""
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return q / np.where(n > 0, n, 1.0)


# --- body measures ------------------------------------------------------------------------------

def foot_points(segments: tuple[str, ...], positions: np.ndarray) -> dict[str, np.ndarray]:
    """Per side (``"left"``, ``"right"``), the (N, K, 3) positions of its foot and toes segments."""
    out = {}
    for side, names in _FEET.items():
        idx = [segments.index(n) for n in names if n in segments]
        if idx:
            out[side] = positions[:, idx]
    return out


def body_top(raw_segments: tuple[str, ...], positions: np.ndarray, head_top: np.ndarray | None) -> np.ndarray:
    """(N, 3) the head top, else the head, neck or chest position (the highest body point we have)."""
    if head_top is not None:
        return head_top
    for name in ("head", "neck", "chest", "pelvis"):
        if name in raw_segments:
            return positions[:, raw_segments.index(name)]
    return positions[:, 0]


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
    w = int(min(max(1.0, round(window_s * fps)), n - 1))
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


def estimate_ground(segments: tuple[str, ...], positions: np.ndarray, valid: np.ndarray,
                    fps: float) -> tuple[float, str]:
    """Ground height (z, metres, Z-up world) and how it was found.

    The median over frames where a foot stands still (see :func:`stationary`) of that foot's
    lowest joint (foot or toes segment). Without still frames, the 5th percentile of the lowest foot
    joint over all frames; without feet, of the lowest segment.
    """
    feet = foot_points(segments, positions)
    still_lows: list[np.ndarray] = []
    all_lows: list[np.ndarray] = []
    for side, pts in feet.items():
        ok = np.all(valid[:, [segments.index(n) for n in _FEET[side] if n in segments]], axis=1)
        low = pts[..., 2].min(axis=1)
        still = stationary(pts, fps) & ok
        still_lows.append(low[still])
        all_lows.append(low[ok])
    still_all = np.concatenate(still_lows) if still_lows else np.empty(0)
    if still_all.size >= 3:
        return float(np.median(still_all)), f"median lowest foot joint over {still_all.size} still foot-frames"
    lows = np.concatenate(all_lows) if all_lows else np.empty(0)
    if lows.size:
        return float(np.percentile(lows, 5)), "5th percentile of the lowest foot joint (no still feet)"
    return float(np.percentile(positions[..., 2].min(axis=1), 5)), "5th percentile of the lowest segment (no valid feet)"


def heading_yaw(segments: tuple[str, ...], positions: np.ndarray, valid: np.ndarray) -> tuple[float, str]:
    """Yaw (rad about z) of the direction the person faces at frame 0, and the pair used.

    Left is taken from the right to the left hip (thigh), else shoulder (upper arm), else clavicle;
    forward = left x up. Uses the first frame where the pair is valid (frame 0 unless dropped out).
    """
    for a, b in (("left_thigh", "right_thigh"), ("left_upper_arm", "right_upper_arm"),
                 ("left_clavicle", "right_clavicle")):
        if a in segments and b in segments:
            ia, ib = segments.index(a), segments.index(b)
            both = np.flatnonzero(valid[:, ia] & valid[:, ib])
            k = int(both[0]) if both.size else 0
            left = positions[k, ia] - positions[k, ib]
            forward = np.cross(left, [0.0, 0.0, 1.0])
            if np.hypot(forward[0], forward[1]) > 1e-9:
                return float(math.atan2(forward[1], forward[0])), f"{a.split('_', 1)[1]}s at frame {k}"
    return 0.0, "none (no left/right pair): heading left as is"


def measure_height(segments: tuple[str, ...], positions: np.ndarray, top: np.ndarray) -> float:
    """Body height in the positions' unit (Z-up): 90th percentile over frames of the head top above
    the lowest foot joint (or lowest segment)."""
    feet = foot_points(segments, positions)
    if feet:
        low = np.min(np.concatenate(list(feet.values()), axis=1)[..., 2], axis=1)
    else:
        low = positions[..., 2].min(axis=1)
    return float(np.percentile(top[:, 2] - low, 90))


#: Thigh plus shank length as a fraction of stature (Winter, Biomechanics and Motor Control of
#: Human Movement: thigh 0.245 H, leg 0.246 H).
LEG_FRACTION_OF_STATURE = 0.491


def estimate_stature(segments: tuple[str, ...], positions: np.ndarray, valid: np.ndarray) -> float | None:
    """Stature (positions' unit) from the leg bones: (thigh + shank) / 0.491, with the median bone
    lengths over the valid frames averaged over both sides. ``None`` without a complete leg.

    Joint-centre skeletons put the head top (a BVH End Site stub) well below the vertex and the
    lowest joint above the sole, so the head-top-to-foot extent understates stature by 10-20 cm;
    the leg bones do not depend on such landmarks or on the pose.
    """
    legs = []
    for side in ("left", "right"):
        names = [f"{side}_thigh", f"{side}_shank", f"{side}_foot"]
        if not all(n in segments for n in names):
            continue
        i = [segments.index(n) for n in names]
        ok = valid[:, i].all(axis=1)
        if not ok.any():
            continue
        p = positions[ok][:, i]
        thigh = np.linalg.norm(p[:, 0] - p[:, 1], axis=-1)
        shank = np.linalg.norm(p[:, 1] - p[:, 2], axis=-1)
        legs.append(float(np.median(thigh) + np.median(shank)))
    if not legs:
        return None
    return float(np.mean(legs)) / LEG_FRACTION_OF_STATURE


#: Height of the vertex above a head joint at the head's centre (Kinect ``Head``).
HEAD_JOINT_TO_VERTEX_M = 0.10


def invalid_counts(segments: tuple[str, ...], valid: np.ndarray) -> dict[str, int]:
    """Per segment, the number of frames where it is not valid."""
    bad = (~valid).sum(axis=0)
    return {name: int(c) for name, c in zip(segments, bad, strict=True)}


# --- the pipeline -------------------------------------------------------------------------------

def finish_motion(
    raw: RawCapture, source: str, *, fmt: str,
    unit: str | float | None = None, up: str | None = None,
    known_unit: str | None = None, known_up: str | None = None,
) -> HumanMotion:
    """Normalise a raw capture into the project's world frame (see the module docstring).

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
    if list(segments) != order:
        perm = [segments.index(s) for s in order]
        raw = RawCapture(raw.fps, tuple(order), raw.positions[:, perm], raw.orientations[:, perm],
                         raw.valid[:, perm], raw.head_top, raw.info)
        segments = tuple(order)
    for name in ("pelvis", "chest"):
        if name not in segments:
            raise InputError(source, None, f"the capture has no {name} segment (required)")
    pos = np.asarray(raw.positions, dtype=float)
    quat = normalize_quats(np.asarray(raw.orientations, dtype=float))
    valid = np.asarray(raw.valid, dtype=bool)
    top = None if raw.head_top is None else np.asarray(raw.head_top, dtype=float)
    for arr, what in ((pos, "position"), (quat, "orientation")):
        bad = ~np.isfinite(arr).all(axis=-1)
        if bad.any():
            k, j = np.argwhere(bad)[0]
            raise InputError(source, f"frame {k}", f"non-finite {what} of segment {segments[j]}")
    if top is not None and not np.isfinite(top).all():
        top = None
    info: dict[str, Any] = {"format": fmt}
    info.update({k: list(v) if isinstance(v, list) else v for k, v in raw.info.items()})

    # 1. up axis -> z
    feet = foot_points(segments, pos)
    if up is not None:
        up_axis, up_guessed = parse_up(up), False
    elif known_up is not None:
        up_axis, up_guessed = parse_up(known_up), False
    else:
        foot_pts = np.concatenate(list(feet.values()), axis=1) if feet else pos
        up_axis, up_guessed = guess_up_axis(body_top(segments, pos, top), foot_pts), True
    rot = up_matrix(up_axis)
    pos = pos @ rot.T
    quat = quat_multiply(matrix_to_quat(rot), quat)
    if top is not None:
        top = top @ rot.T

    # 2. unit -> metres
    height_units = measure_height(segments, pos, body_top(segments, pos, top))
    if unit is not None:
        unit_name, scale = parse_unit(unit)
        unit_guessed = False
    elif known_unit is not None:
        unit_name, scale = parse_unit(known_unit)
        unit_guessed = False
    else:
        unit_name = guess_unit(height_units)
        scale = UNIT_SCALES[unit_name]
        unit_guessed = True
    pos = pos * scale
    if top is not None:
        top = top * scale

    # 3. ground
    ground, ground_how = estimate_ground(segments, pos, valid, raw.fps)
    pos[..., 2] -= ground
    if top is not None:
        top[:, 2] -= ground

    # 4. heading, 5. origin
    yaw, heading_how = heading_yaw(segments, pos, valid)
    c, s = math.cos(-yaw), math.sin(-yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pos = pos @ rz.T
    quat = quat_multiply(yaw_quat(-yaw), quat)
    if top is not None:
        top = top @ rz.T
    shift = pos[0, segments.index("pelvis")].copy()
    shift[2] = 0.0
    pos -= shift

    # 6. chirality
    chirality_ok, toe_ahead = _toes_ahead(segments, pos)

    extent_m = measure_height(segments, pos, body_top(segments, pos, top))
    record_normalisation(
        info, unit_name=unit_name, scale=scale, unit_guessed=unit_guessed, up_axis=up_axis, up_guessed=up_guessed,
        leg_stature=estimate_stature(segments, pos, valid), extent_m=extent_m, has_top=top is not None,
        n_frames=int(pos.shape[0]), fps=float(raw.fps), invalid_frames=invalid_counts(segments, valid),
        ground_how=ground_how, ground=ground, heading_how=heading_how, yaw=yaw, chirality_ok=chirality_ok,
        toe_ahead=toe_ahead)
    return HumanMotion(raw.fps, segments, pos, quat, valid, source, info)


def _toes_ahead(segments: tuple[str, ...], pos: np.ndarray) -> tuple[bool | None, float | None]:
    """(ok, mean forward distance of toes from ankles at frame 0); ``(None, None)`` without toes."""
    d = [pos[0, segments.index(f"{side}_toes"), 0] - pos[0, segments.index(f"{side}_foot"), 0]
         for side in ("left", "right") if f"{side}_toes" in segments and f"{side}_foot" in segments]
    if not d:
        return None, None
    mean = float(np.mean(d))
    return mean > 0, mean


def hold_invalid(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Replace invalid samples by the last valid one (the first valid one before any).

    Args:
        values: (N, J, D) samples; valid: (N, J) bool. A column with no valid sample is left as is.
    Returns:
        (N, J, D) copy with the invalid samples held.
    """
    n = values.shape[0]
    idx = np.where(valid, np.arange(n)[:, None], -1)
    last = np.maximum.accumulate(idx, axis=0)
    first = np.argmax(valid, axis=0)  # first valid frame per column (0 if none)
    last = np.where(last < 0, first[None, :], last)
    cols = np.arange(values.shape[1])[None, :]
    return values[last, cols]


def check_fps(fps: float) -> float:
    """Validate an fps option: a positive finite number."""
    try:
        rate = float(fps)
    except (TypeError, ValueError):
        raise OptionError(f"fps must be a number, got {fps!r}") from None
    if not math.isfinite(rate) or rate <= 0:
        raise OptionError(f"fps must be a positive number, got {fps!r}")
    return rate




def record_normalisation(info: dict, *, unit_name: str, scale: float, unit_guessed: bool, up_axis: str,
                         up_guessed: bool, leg_stature: float | None, extent_m: float, has_top: bool, n_frames: int,
                         fps: float, invalid_frames: dict, ground_how: str, ground: float, heading_how: str,
                         yaw: float, chirality_ok: bool | None, toe_ahead: float | None) -> None:
    """Write what the normalisation found into a clip's ``info`` (in place): unit, up axis, stature (the
    leg-bone estimate, or the head-top extent where that is larger or the legs are missing; a head joint
    without a head top misses the ~10 cm to the vertex), ground, heading, chirality.

    Args:
        leg_stature: m, from the leg bones, or None. extent_m: m, the body's height extent. yaw: rad.
    """
    extent_stature = extent_m + (0.0 if has_top else HEAD_JOINT_TO_VERTEX_M)
    if leg_stature is None or extent_stature > leg_stature:
        stature, stature_from = extent_stature, "head-top extent" + ("" if has_top else " + 0.10 m")
    else:
        stature, stature_from = leg_stature, "leg bones: (thigh + shank) / 0.491"
    info.update({
        "unit": unit_name, "unit_scale": scale, "unit_guessed": unit_guessed,
        "up_axis": up_axis, "up_guessed": up_guessed,
        "height_m": round(stature, 4),
        "height_from": stature_from,
        "head_top_m": round(extent_m, 4),
        "head_top_from": "head top" if has_top else "head joint (no head top in the source)",
        "n_frames": n_frames, "fps": fps,
        "invalid_frames": invalid_frames,
        "ground": ground_how, "ground_offset_m": round(ground, 6),
        "heading": heading_how, "heading_deg": round(math.degrees(yaw), 3),
        "chirality_ok": chirality_ok,
    })
    if toe_ahead is not None:
        info["toes_ahead_m"] = round(toe_ahead, 4)
    if chirality_ok is False:
        info.setdefault("notes", []).append(
            "toes are behind the ankles at frame 0: the data may be mirrored or have left and right swapped")
