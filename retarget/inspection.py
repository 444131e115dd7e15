"""What ``retarget inspect`` reports about a capture: format, timing, skeleton, units, feet, gait, gaps."""

from __future__ import annotations

from typing import Any

import numpy as np

from retarget.calibration import find_tpose_frame
from retarget.contacts import SIDES, detect_contacts, foot_points, gait_summary
from retarget.motion import HumanMotion
from retarget.stepping import foot_motion


def describe_gait(motion: HumanMotion) -> dict[str, Any]:
    """The clip's gait (:func:`retarget.contacts.gait_summary`) plus ``stance_intervals_s``: per foot,
    [time of the first, time of the last frame] of each stance phase, s from the clip's start."""
    heel, toe, valid = foot_points(motion)
    phases = detect_contacts(heel, toe, valid, motion.fps)
    gait = gait_summary(phases, heel, toe)
    gait["stance_intervals_s"] = {
        name: [[round(a / motion.fps, 4), round(b / motion.fps, 4)] for a, b in phases.intervals(side)]
        for side, name in enumerate(SIDES)}
    return gait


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
        "gait": describe_gait(motion),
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
    if d.get("gait"):
        lines.extend(format_gait(d["gait"]))
    if d.get("mapping"):
        lines.append("mapping     " + ", ".join(f"{k} <- {v}" for k, v in d["mapping"].items()))
    return "\n".join(lines)


def format_gait(g: dict[str, Any]) -> list[str]:
    """Two lines of text for the ``gait`` section of :func:`describe`."""
    steps = f"gait        steps left {g['steps']['left']}, right {g['steps']['right']}"
    if g["step_length_m"]["mean"] is not None:
        steps += f"; length {g['step_length_m']['mean']:.2f} m (max {g['step_length_m']['max']:.2f})"
    if g["step_duration_s"] is not None:
        steps += f", {g['step_duration_s']:.2f} s each ({g['cadence_steps_per_min']:.0f} steps/min)"
    if g["step_width_m"] is not None:
        steps += f"; width {g['step_width_m']:.2f} m"
    flight = g["flight_phases"]
    double, single = g["double_support_fraction"], g["single_support_fraction"]
    support = (f"support     double {double:.0%}, single {single:.0%}, "
               f"flight {flight['count']} phases ({flight['total_s']:.2f} s)")
    unmeasured = [k for k, v in g["feet_measured_fraction"].items() if v == 0]
    if unmeasured:
        support += f"; feet not measured ({', '.join(unmeasured)}): taken as standing"
    return [steps, support]
