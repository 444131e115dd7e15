"""The generic segment-pose format: what a live body tracker streams, as CSV or NPZ.

Both forms hold the same thing: for each frame and canonical segment, the segment's position and
orientation in a world frame, and whether the tracker measured it.

World frame and units: **z up, metres**. Position = the segment's proximal joint (the upper arm's
position is the shoulder). Orientation = the segment frame in the world as a unit quaternion
**x, y, z, w (scalar last)**; any frame rigidly attached to the segment will do (calibration
turns it into an anatomical frame). On reading, the motion is normalised like every other format:
the ground goes to z = 0, the person faces +x at frame 0 and the pelvis is above the origin then,
so the tracker's world needs only z up and metres.

Segment names are the canonical ones (``retarget.motion.CANONICAL_SEGMENTS``): pelvis, chest,
neck, head, left_clavicle, left_upper_arm, left_forearm, left_hand, right_clavicle,
right_upper_arm, right_forearm, right_hand, left_thigh, left_shank, left_foot, left_toes,
right_thigh, right_shank, right_foot, right_toes. Any subset that includes pelvis and chest.

CSV (long format, UTF-8, comma separated, LF or CRLF)
-----------------------------------------------------
The first line is exactly the header::

    frame,time,segment,px,py,pz,qx,qy,qz,qw,valid

then one row per frame and segment, in any order::

    0,0.0,pelvis,0.0,0.0,0.95,0.0,0.0,0.0,1.0,1
    0,0.0,chest,0.02,0.0,1.25,0.0,0.0,0.0,1.0,1

* ``frame``: integer >= 0. The clip has frames 0 .. max(frame); a (frame, segment) pair may appear
  at most once; a missing pair is an invalid sample.
* ``time``: seconds, the same on every row of a frame, increasing with the frame. The frame rate
  is 1 / (median time step). ``time`` may be left empty on every row; then the reader needs
  ``fps``.
* ``segment``: a canonical segment name.
* ``px, py, pz``: position, metres. ``qx, qy, qz, qw``: orientation (normalised on reading).
* ``valid``: ``1`` (measured) or ``0`` (not measured; ``true`` / ``false`` are accepted too).
  Where ``valid`` is 0 the pose fields may be empty or ``nan``; the reader then holds the last
  valid pose (the first one, before any). Finite poses on invalid rows are kept as given (a
  tracker's held or predicted value).
* Blank lines and lines starting with ``#`` are ignored.

NPZ (``numpy.savez``, no pickled objects)
----------------------------------------
* ``fps``: scalar float, frames per second;
* ``segments``: (S,) strings, canonical names;
* ``positions``: (N, S, 3) float, metres;
* ``orientations``: (N, S, 4) float, quaternions x, y, z, w;
* ``valid``: (N, S) bool.
Non-finite poses are allowed only where ``valid`` is False (they are held, as in the CSV).

:func:`save_motion_csv` and :func:`save_motion_npz` write a :class:`HumanMotion` in these forms
(atomically); :func:`load_segments_csv` and :func:`load_segments_npz` read them.
"""

from __future__ import annotations

import io
import math
import zipfile
import zlib
from pathlib import Path

import numpy as np

from retarget.errors import InputError
from retarget.files import atomic_write_bytes, atomic_write_text
from retarget.motion import CANONICAL_SEGMENTS, HumanMotion
from retarget.readers.common import RawCapture, check_fps
from retarget.readers.normalise import finish_motion

CSV_HEADER = "frame,time,segment,px,py,pz,qx,qy,qz,qw,valid"
_COLUMNS = CSV_HEADER.split(",")
_VALID = {"1": True, "0": False, "true": True, "false": False}
NPZ_KEYS = ("fps", "segments", "positions", "orientations", "valid")


# --- writing ------------------------------------------------------------------------------------

def format_motion_csv(motion: HumanMotion) -> str:
    """CSV text of a motion (see the module docstring); floats are written exactly (``repr``)."""
    lines = [CSV_HEADER]
    times = motion.times
    for k in range(motion.n_frames):
        t = repr(float(times[k]))
        for s, name in enumerate(motion.segments):
            p = motion.positions[k, s]
            q = motion.orientations[k, s]
            lines.append(",".join([
                str(k), t, name, *(repr(float(v)) for v in p), *(repr(float(v)) for v in q),
                "1" if motion.valid[k, s] else "0",
            ]))
    return "\n".join(lines) + "\n"


def save_motion_csv(path: str | Path, motion: HumanMotion) -> Path:
    """Write a motion as generic segment CSV, atomically. Returns the path."""
    return atomic_write_text(Path(path), format_motion_csv(motion))


def save_motion_npz(path: str | Path, motion: HumanMotion) -> Path:
    """Write a motion as generic segment NPZ (compressed), atomically. Returns the path."""
    buf = io.BytesIO()
    np.savez_compressed(
        buf, fps=np.float64(motion.fps), segments=np.array(motion.segments, dtype=str),
        positions=np.asarray(motion.positions, dtype=np.float64),
        orientations=np.asarray(motion.orientations, dtype=np.float64),
        valid=np.asarray(motion.valid, dtype=bool),
    )
    return atomic_write_bytes(Path(path), buf.getvalue())


# --- reading ------------------------------------------------------------------------------------

def is_segments_csv(first_line: str) -> bool:
    """True if a CSV's first line is the generic segment header."""
    return first_line.strip().lstrip("\ufeff").replace(" ", "") == CSV_HEADER


def parse_segments_csv(text: str, path: str | Path | None = None) -> dict:
    """Parse generic segment CSV text.

    Returns:
        dict with ``segments`` (S,), ``positions`` (N, S, 3), ``orientations`` (N, S, 4) (NaN where
        a row is missing or left empty), ``valid`` (N, S) bool and ``times`` (N,) seconds (NaN where
        unknown).

    Raises:
        InputError: wrong header, field counts or names, malformed or non-finite numbers where
            valid, duplicate rows, inconsistent times (the message names the line).
    """
    lines = text.splitlines()
    numbered = [(i, line) for i, line in enumerate(lines, start=1)
                if line.strip() and not line.lstrip().startswith("#")]
    if not numbered or not is_segments_csv(numbered[0][1]):
        where = f"line {numbered[0][0]}" if numbered else None
        raise InputError(path, where, f"expected the header {CSV_HEADER!r}")
    rows = numbered[1:]
    if not rows:
        raise InputError(path, None, "no data rows (zero frames)")
    frames = np.empty(len(rows), dtype=np.int64)
    seg_index = np.empty(len(rows), dtype=np.int64)
    times = np.full(len(rows), np.nan)
    values = np.full((len(rows), 7), np.nan)
    valid = np.empty(len(rows), dtype=bool)
    names = {name: i for i, name in enumerate(CANONICAL_SEGMENTS)}
    for r, (number, line) in enumerate(rows):
        fields = [f.strip() for f in line.split(",")]
        if len(fields) != len(_COLUMNS):
            raise InputError(path, f"line {number}",
                             f"{len(fields)} fields, expected {len(_COLUMNS)} ({CSV_HEADER})")
        frame, time, segment, *pose, flag = fields
        if not frame.isdigit() or len(frame) > 9:
            raise InputError(path, f"line {number}", f"frame {frame[:20]!r} is not a non-negative integer")
        frames[r] = int(frame)
        if segment not in names:
            raise InputError(path, f"line {number}", f"unknown segment {segment[:30]!r}")
        seg_index[r] = names[segment]
        if flag.lower() not in _VALID:
            raise InputError(path, f"line {number}", f"valid must be 1 or 0, got {flag[:20]!r}")
        valid[r] = _VALID[flag.lower()]
        if time:
            times[r] = _number(time, path, number, "time")
            if not math.isfinite(times[r]):
                raise InputError(path, f"line {number}", "non-finite time")
        for c, text_value in enumerate(pose):
            if text_value:
                values[r, c] = _number(text_value, path, number, _COLUMNS[3 + c])
        if valid[r]:
            if not np.isfinite(values[r]).all():
                raise InputError(path, f"line {number}", "a valid row needs finite px..qw")
            if np.linalg.norm(values[r, 3:]) < 1e-9:
                raise InputError(path, f"line {number}", "zero quaternion")
    return _frame_grid(rows, frames, seg_index, times, values, valid, path)


def _frame_grid(rows: list[tuple[int, str]], frames: np.ndarray, seg_index: np.ndarray, times: np.ndarray,
                values: np.ndarray, valid: np.ndarray, path: str | Path | None) -> dict:
    """The rows (R of them: their frame, segment index in ``CANONICAL_SEGMENTS``, time (s, NaN where
    empty), px..qw (R, 7) and valid flag) placed in a frame x segment grid: the dict
    :func:`parse_segments_csv` returns. InputError for a repeated (frame, segment) pair or a frame
    with two times (``rows``: the (line number, text) pairs, for the message)."""
    present = sorted(set(seg_index.tolist()))
    col = {g: i for i, g in enumerate(present)}
    n = int(frames.max()) + 1
    s = len(present)
    seen = np.zeros((n, s), dtype=bool)
    positions = np.full((n, s, 3), np.nan)
    orientations = np.full((n, s, 4), np.nan)
    valid_out = np.zeros((n, s), dtype=bool)
    frame_time = np.full(n, np.nan)
    for r, (number, _) in enumerate(rows):
        k, j = int(frames[r]), col[int(seg_index[r])]
        if seen[k, j]:
            raise InputError(path, f"line {number}",
                             f"second row for frame {k}, segment {CANONICAL_SEGMENTS[seg_index[r]]}")
        seen[k, j] = True
        positions[k, j] = values[r, :3]
        orientations[k, j] = values[r, 3:]
        valid_out[k, j] = valid[r]
        t = times[r]
        if not math.isnan(t):
            if not math.isnan(frame_time[k]) and abs(frame_time[k] - t) > 1e-9 * max(1.0, abs(t)):
                raise InputError(path, f"line {number}",
                                 f"frame {k} has two times ({frame_time[k]!r} and {t!r})")
            frame_time[k] = t
    return {"segments": tuple(CANONICAL_SEGMENTS[g] for g in present), "positions": positions,
            "orientations": orientations, "valid": valid_out, "times": frame_time}


def _number(text: str, path, line: int, what: str) -> float:
    """``float(text)``; InputError naming the line and the field ``what`` if it is not a number."""
    try:
        return float(text)
    except ValueError:
        raise InputError(path, f"line {line}", f"{what}: {text[:30]!r} is not a number") from None


def rate_from_times(times: np.ndarray, path, fps: float | None) -> tuple[float, dict]:
    """Frame rate from per-frame times (NaN unknown), or the ``fps`` override; and timing facts."""
    if fps is not None:
        return check_fps(fps), {"fps_overridden": True}
    known = np.flatnonzero(~np.isnan(times))
    if known.size < 2:
        if times.size == 1:
            return 30.0, {"notes": ["one frame: fps set to 30"]}
        raise InputError(path, None, "no time column values: pass fps")
    t = times[known]
    step = np.diff(t) / np.diff(known)
    if (step <= 0).any():
        k = int(known[1:][step <= 0][0])
        raise InputError(path, f"frame {k}", "time does not increase")
    med = float(np.median(step))
    irregular = int(np.sum(np.abs(step - med) > 0.25 * med))
    timing = {"median_interval_ms": round(1000 * med, 3), "irregular_intervals": irregular}
    return 1.0 / med, {"timing": timing}


def _fill(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Replace non-finite samples by the last valid one (the first valid one before any)."""
    ok = np.isfinite(values).all(axis=-1)
    source = valid & ok
    n = values.shape[0]
    idx = np.where(source, np.arange(n)[:, None], -1)
    last = np.maximum.accumulate(idx, axis=0)
    first = np.argmax(source, axis=0)
    last = np.where(last < 0, first[None, :], last)
    filled = values[last, np.arange(values.shape[1])[None, :]]
    return np.where(ok[..., None], values, filled)


def _motion(data: dict, path: str, fmt: str, unit, up) -> HumanMotion:
    """Parsed segment data (``segments``, ``positions``, ``orientations``, ``valid`` and ``rate``:
    (fps, facts)) as a normalised HumanMotion: unusable samples held, segments without any
    usable sample dropped."""
    segments = tuple(data["segments"])
    valid = np.asarray(data["valid"], dtype=bool)
    positions = np.asarray(data["positions"], dtype=float)
    orientations = np.asarray(data["orientations"], dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        zero_q = np.linalg.norm(orientations, axis=-1) < 1e-9
    bad_q = zero_q & valid
    if bad_q.any():
        k, j = np.argwhere(bad_q)[0]
        raise InputError(path, f"frame {k}", f"zero quaternion for valid segment {segments[j]}")
    orientations = np.where(zero_q[..., None], np.nan, orientations)  # unusable: held like a gap
    finite = np.isfinite(positions).all(-1) & np.isfinite(orientations).all(-1)
    # a segment with no usable sample at all cannot be held: drop it
    keep = [j for j in range(len(segments)) if (finite[:, j] & valid[:, j]).any() or finite[:, j].all()]
    dropped = [segments[j] for j in range(len(segments)) if j not in keep]
    for name in ("pelvis", "chest"):
        if name not in segments or name in dropped:
            raise InputError(path, None, f"no usable {name} samples (the segment is required)")
    segments = tuple(segments[j] for j in keep)
    valid = valid[:, keep]
    usable = valid | finite[:, keep]
    pos = _fill(positions[:, keep], usable)
    quat = _fill(orientations[:, keep], usable)
    rate, facts = data["rate"]
    info = {"convention": "canonical", "mapping": {s: s for s in segments}, **facts}
    if dropped:
        info["dropped_segments"] = dropped
    raw = RawCapture(rate, segments, pos, quat, valid, None, info)
    return finish_motion(raw, path, fmt=fmt, unit=unit, up=up, known_unit="m", known_up="z")


def load_segments_csv(
    path: str | Path, *, fps: float | None = None, unit: str | float | None = None, up: str | None = None,
) -> HumanMotion:
    """Read a generic segment CSV as a normalised :class:`HumanMotion`.

    Args:
        path: the file.
        fps: frame rate, needed when the time column is empty (overrides it otherwise).
        unit, up: overrides (the format is metres, z up).
    """
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"cannot read as text: {exc}") from None
    data = parse_segments_csv(text, path)
    data["rate"] = rate_from_times(data["times"], path, fps)
    return _motion(data, str(path), "segments_csv", unit, up)


def load_segments_npz(
    path: str | Path, *, fps: float | None = None, unit: str | float | None = None, up: str | None = None,
) -> HumanMotion:
    """Read a generic segment NPZ as a normalised :class:`HumanMotion` (arguments as for CSV)."""
    src = str(path)
    try:
        with np.load(src, allow_pickle=False) as npz:
            missing = [k for k in NPZ_KEYS if k not in npz.files]
            if missing:
                raise InputError(src, None,
                                 f"missing arrays {', '.join(missing)} (need {', '.join(NPZ_KEYS)})")
            arrays = {k: npz[k] for k in NPZ_KEYS}
    except InputError:
        raise
    except (OSError, ValueError, EOFError, KeyError, TypeError, zipfile.BadZipFile, zlib.error) as exc:
        first_line = str(exc).splitlines()[0] if str(exc) else ""
        raise InputError(src, None, f"not a readable NPZ file ({type(exc).__name__}: {first_line})") from None
    seg = arrays["segments"]
    if seg.ndim != 1 or seg.dtype.kind not in "US":
        raise InputError(src, None, f"segments must be a 1-D array of strings, got {seg.dtype} {seg.shape}")
    segments = tuple(str(s) for s in seg)
    unknown = [s for s in segments if s not in CANONICAL_SEGMENTS]
    if unknown:
        raise InputError(src, None, f"unknown segment names {unknown[:5]}")
    if len(set(segments)) != len(segments):
        raise InputError(src, None, "a segment appears twice")
    order = sorted(range(len(segments)), key=lambda j: CANONICAL_SEGMENTS.index(segments[j]))
    pos, quat, valid = arrays["positions"], arrays["orientations"], arrays["valid"]
    n = pos.shape[0] if pos.ndim == 3 else -1
    s = len(segments)
    if pos.shape != (n, s, 3) or quat.shape != (n, s, 4) or valid.shape != (n, s) or n < 1:
        raise InputError(src, None, f"array shapes {pos.shape}, {quat.shape}, {valid.shape} do not match "
                                    f"(N, {s}, 3), (N, {s}, 4), (N, {s}) with N >= 1")
    for name, arr in (("positions", pos), ("orientations", quat), ("valid", valid)):
        if arr.dtype.kind not in "fiub":
            raise InputError(src, None, f"{name} must be numeric, got {arr.dtype}")
    valid = valid.astype(bool)
    bad = valid & ~(np.isfinite(pos).all(-1) & np.isfinite(quat).all(-1))
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise InputError(src, f"frame {k}", f"non-finite pose of valid segment {segments[j]}")
    fps_value = arrays["fps"]
    if fps is None:
        if fps_value.size != 1 or fps_value.dtype.kind not in "fiu":
            raise InputError(src, None, "fps must be a number")
        fps_num = float(fps_value.reshape(-1)[0])
        if not math.isfinite(fps_num) or fps_num <= 0:
            raise InputError(src, None, f"fps must be positive, got {fps_num}")
        rate: tuple[float, dict] = (fps_num, {})
    else:
        rate = (check_fps(fps), {"fps_overridden": True})
    data = {"segments": tuple(segments[j] for j in order), "positions": pos[:, order].astype(float),
            "orientations": quat[:, order].astype(float), "valid": valid[:, order], "rate": rate}
    return _motion(data, src, "segments_npz", unit, up)
