"""Text summary of a conversion (what ``retarget convert`` prints)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def format_summary(s: dict[str, Any], traj, out: Path | None = None) -> str:
    """The conversion summary as text: frames, time, foot drift, ZMP, limits, fidelity, warnings."""
    fid = s["fidelity"]
    lines = []
    if out is not None:
        lines.append(f"wrote       {out}")
    lines += [
        f"robot       {traj.robot} ({len(traj.joint_names)} joints), "
        f"solver {traj.metadata['options']['solver']}"
        + ("" if traj.metadata["options"]["stabilise"] else ", NOT stabilised (kinematic)"),
        f"frames      {s['frames']} ({s['duration_s']:.2f} s, {s['lead_in_frames']} lead-in) "
        f"in {s['compute_time_s']:.2f} s "
        f"({s['realtime_factor']:.1f}x real time)",
        f"soles       start height {s['sole_start_height_mm']:.3f} mm; "
        + (f"drift {s['sole_drift_mm']:.3f} mm, {s['sole_drift_deg']:.4f} deg"
           if not s.get("stepping_figures")
           else f"stepping: slip within a stance {s['stepping_figures']['stance_slip_mm']:.3f} mm"),
        f"ZMP         margin min {s['zmp_margin_min_mm']:.1f} mm, mean {s['zmp_margin_mean_mm']:.1f} mm"
        f" ({'inside' if s['zmp_inside_all_frames'] else 'OUTSIDE'} the support polygon"
        f"{' of the grounded soles' if s.get('stepping_figures') else ''} on every frame"
        f"{'' if s['zmp_inside_all_frames'] else ': not on every frame'}); distance from centre mean "
        f"{s['zmp_centre_distance_mean_mm']:.1f} mm, max {s['zmp_centre_distance_max_mm']:.1f} mm",
        f"limits      {s['position_limit_violations']} position and "
        f"{s['velocity_limit_violations']} velocity violations;"
        f" limiter active on {len(s['limiter_frames'])} joints; QP relaxed on {s['qp_relaxed_frames']} frames"
        + (f", ZMP margin not reached on {s['zmp_margin_shortfall_frames']} frames"
           if s.get("zmp_margin_shortfall_frames") else ""),
        f"fidelity    arm mean {fid['arm']['mean']:.1f} deg (p95 {fid['arm']['p95']:.1f}); overall mean "
        f"{fid['overall']['mean']:.1f} deg (p95 {fid['overall']['p95']:.1f})",
    ]
    if "torque_use_max" in s:
        lines.insert(-1, _contact_line(s))
    if s.get("stepping_figures"):
        lines.insert(-1, _stepping_line(s["stepping_figures"]))
    detail = [f"{k} {v['mean']:.1f}" for k, v in fid.items() if k not in ("arm", "overall") and v["frames"]]
    if detail:
        lines.append("            " + ", ".join(detail))
    for w in s.get("warnings", []):
        lines.append(f"warning     {w}")
    return "\n".join(lines)


def _contact_line(s: dict[str, Any]) -> str:
    """Torque use and each sole's centre-of-pressure margin (trajectory format 2)."""
    cop = ", ".join(f"{side} {'unloaded' if m is None else f'{m:.1f} mm'}"
                    for side, m in s["sole_cop_margin_min_mm"].items())
    over = s["torque_over_limit_frames"]
    split = s["contact_split_frames"]
    outside = split["without_margin"] + split["infeasible"]
    return (f"dynamics    torque max {s['torque_use_max']:.2f} x limit ({s['torque_use_max_joint']}), "
            f"{over} frames over; sole CoP margin min {cop}"
            + (f"; {outside} frames the soles cannot hold within the margin" if outside else ""))


def _stepping_line(f: dict[str, Any]) -> str:
    """Steps (person, robot), base travel, stance slip, penetration, contact agreement, skate."""
    ratio = "n/a" if f["base_travel_ratio"] is None else f"{f['base_travel_ratio']:.2f}"
    return (f"stepping    steps person L{f['steps_person']['left']}/R{f['steps_person']['right']}, robot "
            f"L{f['steps_robot']['left']}/R{f['steps_robot']['right']}; base travel {ratio} x the scaled "
            f"person's; stance slip {f['stance_slip_mm']:.3f} mm; penetration "
            f"{f['sole_penetration_mm']:.2f} mm; contact F1 {f['contact_f1']:.3f}; foot skate "
            f"{f['foot_skate_percent']:.1f}% of frames")
