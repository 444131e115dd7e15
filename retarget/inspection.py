"""What ``retarget inspect`` reports about a capture: format, timing, skeleton, units, feet, gaps."""

from __future__ import annotations

from typing import Any

import numpy as np

from retarget.calibration import find_tpose_frame
from retarget.motion import HumanMotion
from retarget.stepping import foot_motion


def describe(motion: HumanMotion) -> dict[str, Any]:
    """A JSON-ready description of a loaded clip (reader facts from ``motion.info`` plus measurements)."""
    info = dict(motion.info)
    feet = foot_motion(motion)
    invalid = ~motion.valid
    frames_missing = np.flatnonzero(invalid.any(axis=1))
    per_segment = {s: int(c) for s, c in zip(motion.segments, invalid.sum(axis=0), strict=True) if c}
    tpose = find_tpose_frame(motion)
    return {
        "file": motion.source,
        "format": info.get("format"),
        "fps": motion.fps,
        "frames": motion.n_frames,
        "duration_s": round(motion.duration, 4),
        "convention": info.get("convention"),
        "segments": list(motion.segments),
        "mapping": info.get("mapping"),
        "unit": info.get("unit"),
        "unit_guessed": info.get("unit_guessed"),
        "up_axis": info.get("up_axis"),
        "up_guessed": info.get("up_guessed"),
        "height_m": info.get("height_m"),
        "feet": {
            "max_horizontal_displacement_m": {k: round(v, 4) for k, v in feet.horizontal.items()},
            "max_rise_m": {k: round(v, 4) for k, v in feet.vertical.items()},
            "planted": not feet.stepping,
        },
        "stepping": feet.stepping,
        "tpose_frame": tpose,
        "frames_with_missing_data": int(len(frames_missing)),
        "missing_frames_per_segment": per_segment,
        "first_missing_frames": frames_missing[:10].tolist(),
        "reader": {k: v for k, v in info.items() if k not in ("mapping",)},
    }


def format_description(d: dict[str, Any]) -> str:
    """Human-readable text of :func:`describe`."""
    feet = d["feet"]
    disp = ", ".join(f"{k} {v * 100:.1f} cm" for k, v in feet["max_horizontal_displacement_m"].items())
    rise = ", ".join(f"{k} {v * 100:.1f} cm" for k, v in feet["max_rise_m"].items())
    lines = [
        f"file        {d['file']}",
        f"format      {d['format']}",
        f"timing      {d['fps']:.3f} fps, {d['frames']} frames, {d['duration_s']:.2f} s",
        f"skeleton    {d['convention'] or 'n/a'} ({len(d['segments'])} canonical segments)",
        f"unit        {d['unit']}{' (guessed)' if d['unit_guessed'] else ''}",
        f"up axis     {d['up_axis']}{' (guessed)' if d['up_guessed'] else ''}",
        f"height      {d['height_m']:.2f} m" if d.get("height_m") else "height      n/a",
        f"feet        {'planted' if feet['planted'] else 'STEPPING (feet move)'}; "
        f"max displacement {disp or 'n/a'}; max rise {rise or 'n/a'}",
        f"t-pose      frame {d['tpose_frame']}" if d["tpose_frame"] is not None else "t-pose      none",
        f"missing     {d['frames_with_missing_data']} frames with missing data"
        + (f" (first: {d['first_missing_frames']})" if d["frames_with_missing_data"] else ""),
    ]
    if d.get("mapping"):
        lines.append("mapping     " + ", ".join(f"{k} <- {v}" for k, v in d["mapping"].items()))
    return "\n".join(lines)
