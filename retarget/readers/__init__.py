"""Capture readers: every supported file -> a normalised :class:`~retarget.motion.HumanMotion`.

:func:`load_motion` picks the reader from the file's content (and, where the content is ambiguous,
its extension):

* BVH (``.bvh``, or text starting with ``HIERARCHY``): :mod:`retarget.readers.bvh`;
* Xsens MVNX (``.mvnx``, or XML with an ``<mvnx`` root): :mod:`retarget.readers.mvnx`;
* generic segment NPZ (``.npz``, or a zip archive): :mod:`retarget.readers.segments`;
* generic segment CSV (first line ``frame,time,segment,px,...``): :mod:`retarget.readers.segments`;
* Kinect v2 joint CSV (rows of 1 + 25 x 4 numbers, trailing comma): :mod:`retarget.readers.kinect`.

Every reader ends in :func:`retarget.readers.normalise.finish_motion`: z up, metres, ground at
z = 0, facing +x at frame 0, pelvis above the origin at frame 0, and ``info`` filled in.
:func:`retarget.readers.bvh_stream.open_bvh` reads a BVH file of any length in chunks, to the
same result.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from retarget.errors import InputError, OptionError
from retarget.motion import HumanMotion
from retarget.readers.bvh import BvhClip, BvhJoint, clip_from_poses, load_bvh, read_bvh, reencode, write_bvh
from retarget.readers.kinect import load_kinect, looks_like_kinect
from retarget.readers.mvnx import load_mvnx
from retarget.readers.segments import (
    is_segments_csv,
    load_segments_csv,
    load_segments_npz,
    save_motion_csv,
    save_motion_npz,
)

__all__ = [
    "OVERRIDES", "BvhClip", "BvhJoint", "clip_from_poses", "detect_format", "load_bvh", "load_kinect",
    "load_motion", "load_mvnx", "load_segments_csv", "load_segments_npz", "read_bvh", "reencode",
    "save_motion_csv", "save_motion_npz", "write_bvh",
]

#: Override names :func:`load_motion` accepts, and the formats each one applies to.
OVERRIDES: dict[str, tuple[str, ...]] = {
    "unit": ("bvh", "mvnx", "kinect_csv", "segments_csv", "segments_npz"),
    "up": ("bvh", "mvnx", "kinect_csv", "segments_csv", "segments_npz"),
    "mapping": ("bvh", "mvnx"),
    "convention": ("bvh", "mvnx"),
    "fps": ("bvh", "mvnx", "kinect_csv", "segments_csv", "segments_npz"),
    "level": ("kinect_csv",),
}

_LOADERS = {
    "bvh": load_bvh, "mvnx": load_mvnx, "kinect_csv": load_kinect,
    "segments_csv": load_segments_csv, "segments_npz": load_segments_npz,
}


def detect_format(path: str | Path) -> str:
    """The format of a capture file: ``bvh``, ``mvnx``, ``kinect_csv``, ``segments_csv`` or
    ``segments_npz``, judged by content first and extension second.

    Raises:
        InputError: unreadable or of no known format.
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            head = fh.read(4096)
    except OSError as exc:
        raise InputError(path, None, f"cannot read: {exc.strerror or exc}") from None
    if not head.strip():
        raise InputError(path, None, "empty file")
    if head.startswith(b"PK"):
        return "segments_npz"
    text = head.decode("utf-8", errors="replace").lstrip("\ufeff")
    stripped = text.lstrip()
    if stripped.startswith("HIERARCHY"):
        return "bvh"
    if stripped.startswith("<") and "<mvnx" in text:
        return "mvnx"
    first = next((line for line in text.splitlines() if line.strip()), "")
    if is_segments_csv(first):
        return "segments_csv"
    if looks_like_kinect(first):
        return "kinect_csv"
    ext = path.suffix.lower()
    by_ext = {".bvh": "bvh", ".mvnx": "mvnx", ".npz": "segments_npz"}
    if ext in by_ext:
        return by_ext[ext]
    if ext in (".csv", ".txt"):
        raise InputError(path, "line 1", "unknown CSV: neither the generic segment header "
                                         "'frame,time,segment,...' nor Kinect v2 rows (1 + 25 x 4 numbers)")
    raise InputError(path, None,
                     "unknown capture format (expected BVH, MVNX, Kinect v2 CSV, segment CSV or NPZ)")


def load_motion(path: str | Path, **overrides: Any) -> HumanMotion:
    """Load any supported capture file as a normalised :class:`HumanMotion`.

    Args:
        path: the capture file.
        **overrides: ``unit`` ("m", "cm", "mm", "inch", "cmu" or metres per unit), ``up`` ("y" or
            "z"), ``mapping`` (a YAML/JSON mapping file ``{canonical_segment: joint_name}``),
            ``convention`` (force a naming convention), ``fps`` (frame rate, for CSVs without
            timing or to override), ``level`` (Kinect: correct the camera tilt, default True).
            ``None`` values are ignored; an override that does not apply to the file's format is
            noted in ``info["ignored_overrides"]``.

    Raises:
        InputError: a malformed or unsupported file (one line naming the file and line or frame).
        OptionError: an unknown override or an impossible value.
    """
    unknown = sorted(set(overrides) - set(OVERRIDES))
    if unknown:
        raise OptionError(f"unknown load option(s) {', '.join(unknown)} (known: {', '.join(OVERRIDES)})")
    fmt = detect_format(path)
    given = {k: v for k, v in overrides.items() if v is not None}
    used = {k: v for k, v in given.items() if fmt in OVERRIDES[k]}
    ignored = sorted(set(given) - set(used))
    motion = _LOADERS[fmt](path, **used)
    if ignored:
        motion.info["ignored_overrides"] = ignored
    return motion
