"""Command line: ``retarget inspect``, ``retarget convert``, ``retarget robots``.

Argument parsing and printing only; the work is done by the library. Every error a user can cause
prints one line (``retarget: error: <file>: <where>: <what>``) and exits with code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from retarget.errors import RetargetError

EXIT_USAGE = 2


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _calibration(text: str) -> str | int:
    if text in ("auto", "first", "tpose"):
        return text
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"use auto, first, tpose or a frame index, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"frame index must be >= 0, got {text}")
    return value


def _add_input_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("input overrides (guessed when omitted)")
    g.add_argument("--unit", help="length unit of the file: m, cm, mm, inch, cmu, or metres per unit")
    g.add_argument("--up", choices=("y", "z"), help="up axis of the file")
    g.add_argument("--mapping", metavar="FILE", help="YAML/JSON {canonical_segment: joint_name} for unknown skeletons")
    g.add_argument("--convention", help="force a naming convention (cmu, bandai, mixamo, lafan1, xsens)")
    g.add_argument("--fps", type=_positive_float, help="frame rate, for files without timing")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="retarget",
        description="Human motion capture -> balanced, limit-safe humanoid joint trajectories.")
    parser.add_argument("--version", action="version", version="%(prog)s 0.1.0")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("inspect", help="describe a capture file", description="Describe a capture file: "
                       "format, fps, frames, skeleton convention and segment mapping, unit and up axis, "
                       "the person's height, whether the feet stay planted, missing data.")
    p.add_argument("file", help="BVH, MVNX, Kinect v2 CSV, or segment-pose CSV/NPZ")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    _add_input_options(p)

    p = sub.add_parser("convert", help="convert a capture file into a robot trajectory",
                       description="Retarget, smooth, limit and balance a capture file for a robot; "
                       "writes the trajectory (NPZ or CSV) and prints a summary.")
    p.add_argument("input", help="capture file")
    p.add_argument("--robot", default="talos", help="bundled robot: talos (default) or g1")
    p.add_argument("--urdf", help="any other robot: its URDF (with --profile)")
    p.add_argument("--profile", help="robot profile YAML (see data/robots/*.yaml)")
    p.add_argument("-o", "--output", help="output file (default: <input stem>_<robot>.npz here)")
    p.add_argument("--format", choices=("npz", "csv"), help="output format (default: from the suffix, else npz)")
    p.add_argument("--solver", choices=("qp", "pinv"), default="qp", help="IK solver (default qp)")
    p.add_argument("--no-stabilise", dest="stabilise", action="store_false",
                   help="kinematic result only (base placed so the lower sole rests on z = 0)")
    p.add_argument("--calibration", type=_calibration, default="auto",
                   help="calibration frame: auto (T-pose at the start, else first), first, tpose, or an index")
    p.add_argument("--smoothing", choices=("offline", "causal"), default="offline", help="Kalman mode")
    p.add_argument("--lead-in", type=_non_negative_float, default=1.0, help="seconds of blend from standing (1.0)")
    p.add_argument("--velocity-factor", type=_positive_float, default=0.8,
                   help="limiter speed as a fraction of the URDF velocity limit (0.8)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_input_options(p)

    sub.add_parser("robots", help="list the bundled robots", description="List the bundled robot profiles.")
    return parser


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    return {k: getattr(args, k) for k in ("unit", "up", "mapping", "convention", "fps") if getattr(args, k, None) is not None}


def cmd_inspect(args: argparse.Namespace) -> int:
    from retarget.inspection import describe, format_description
    from retarget.readers import load_motion

    motion = load_motion(args.file, **_overrides(args))
    report = describe(motion)
    if args.json:
        print(json.dumps(report, indent=2, default=str))
    else:
        print(format_description(report))
    return 0


def cmd_convert(args: argparse.Namespace) -> int:
    from retarget.pipeline import convert
    from retarget.readers import load_motion
    from retarget.report import format_summary

    if args.urdf and not args.profile:
        raise RetargetError("--urdf needs --profile (a robot profile YAML naming soles, chains and landmarks)")
    if args.velocity_factor > 1:
        raise RetargetError(f"--velocity-factor must be in (0, 1], got {args.velocity_factor}")
    motion = load_motion(args.input, **_overrides(args))
    robot_name = Path(args.profile).stem if args.profile else args.robot
    out = Path(args.output) if args.output else Path(f"{Path(args.input).stem}_{robot_name}.{args.format or 'npz'}")
    options = dict(solver=args.solver, stabilise=args.stabilise, calibration=args.calibration,
                   smoothing=args.smoothing, lead_in=args.lead_in, velocity_factor=args.velocity_factor)
    if args.quiet:
        traj = convert(motion, args.robot, urdf=args.urdf, profile=args.profile, **options)
    else:
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                      TimeElapsedColumn(), transient=True, console=_stderr_console()) as bar:
            task = bar.add_task(f"converting {Path(args.input).name}", total=None)

            def progress(stage: str, done: int, total: int) -> None:
                bar.update(task, description=f"{stage} {Path(args.input).name}", completed=done, total=total)

            traj = convert(motion, args.robot, progress=progress, urdf=args.urdf, profile=args.profile, **options)
    traj.save(out, format=args.format)
    summary = traj.metadata["summary"]
    if args.json:
        print(json.dumps({"output": str(out), **summary}, indent=2, default=str))
    else:
        print(format_summary(summary, traj, out))
    return 0


def _stderr_console():
    from rich.console import Console

    return Console(stderr=True)


def cmd_robots(args: argparse.Namespace) -> int:
    from ik.models import bundled_robots
    from ik.robot import load_robot

    for name in bundled_robots():
        robot = load_robot(name)
        print(f"{name}: {robot.n_joints} actuated joints, URDF {robot.profile.urdf.name}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    handlers = {"inspect": cmd_inspect, "convert": cmd_convert, "robots": cmd_robots}
    try:
        return handlers[args.command](args)
    except RetargetError as exc:
        print(f"retarget: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("retarget: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
