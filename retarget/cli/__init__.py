"""Command line: ``retarget inspect``, ``retarget convert``, ``retarget robots``.

Argument parsing and printing only; the work is done by the library. Every error a user can cause
prints one line (``retarget: error: <file>: <where>: <what>``) and exits with code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from retarget.cli.arguments import non_negative_float as _non_negative_float
from retarget.cli.arguments import positive_float as _positive_float
from retarget.errors import RetargetError

EXIT_USAGE = 2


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
    p.add_argument("input", help="capture file, or a folder or glob pattern of them (batch: -o is a folder)")
    p.add_argument("--robot", default="talos", help="bundled robot: talos (default) or g1")
    p.add_argument("--urdf", help="any other robot: its URDF (with --profile)")
    p.add_argument("--profile", help="robot profile YAML (see data/robots/*.yaml)")
    p.add_argument("-o", "--output", help="output file (default: <input stem>_<robot>.npz here); batch: output folder")
    p.add_argument("--jobs", type=int, default=1, help="batch: parallel processes (default 1)")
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
    p.add_argument("--output-fps", type=_positive_float, default=None,
                   help="trajectory rate, Hz (default: the capture's; the capture is resampled first)")
    p.add_argument("--gamma", type=_non_negative_float, default=0.5, help="ZMP P-control gain, 1/s (0.5)")
    p.add_argument("--k-xi", type=_non_negative_float, default=4.0, help="capture-point feedback gain, 1/s (4.0)")
    p.add_argument("--variable-height", action="store_true",
                   help="LIPM with w2 = (z_com'' + g) / (z_com - z_zmp) instead of g / z_c")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_input_options(p)

    sub.add_parser("robots", help="list the bundled robots", description="List the bundled robot profiles.")

    import retarget.exporters.cli
    import retarget.viz.cli

    p = sub.add_parser("export", help=retarget.exporters.cli.HELP, description=retarget.exporters.cli.DESCRIPTION)
    retarget.exporters.cli.add_arguments(p)
    for name, (help_text, description, add, _run) in retarget.viz.cli.COMMANDS.items():
        add(sub.add_parser(name, help=help_text, description=description))
    import retarget.learn.cli

    add_dmp, _ = retarget.learn.cli.COMMANDS["dmp"]
    add_dmp(sub.add_parser("dmp", help="encode a trajectory's joints as DMPs (JSON)",
                           description="Encode the selected joints of a trajectory as Dynamical Movement "
                           "Primitives and write their parameters as JSON."))
    p = sub.add_parser("learn", help="refine a demonstration by reinforcement learning (PI^BB)",
                       description="Seed learning with a balanced demonstration: DMPs refined by PI^BB with "
                       "covariance adaptation, with the paper's cost function.")
    learn_sub = p.add_subparsers(dest="learn_command", metavar="TASK")
    learn_sub.required = True
    for words, help_text in (("learn reach", "learn a balanced reach to a new goal"),
                             ("learn sweep", "grid-search a cost weight, in parallel processes")):
        add, _ = retarget.learn.cli.COMMANDS[words]
        add(learn_sub.add_parser(words.split()[1], help=help_text, description=help_text))
    import retarget.physics.cli

    p = sub.add_parser("simulate", help="play a trajectory on a simulated robot (MuJoCo) and judge it",
                       description="Play a trajectory in MuJoCo at 1 kHz (free base, sole contact boxes, PD + "
                       "inverse-dynamics feed-forward) and report whether the robot stands: fall, foot slip, "
                       "centre-of-pressure margin, tracking error, torque use. Exit 0: stood; 1: fell or slipped.")
    retarget.physics.cli.add_arguments(p)

    p = sub.add_parser("bench", help="time every stage against the kinematic floor",
                       description="Benchmark the conversion stage by stage on one clip, in one run: frames per "
                       "second per stage and whole, the kinematic floor (FK + Jacobians) and the ratio to it, "
                       "scaling with clip length, peak memory.")
    p.add_argument("--robot", default="talos", help="talos (default) or g1")
    p.add_argument("--clip", default=None, help="capture file (default: the bundled sample)")
    p.add_argument("--repeat", type=int, default=3, help="runs per stage; the best is kept (3)")
    p.add_argument("--no-scaling", dest="scaling", action="store_false", help="skip the 10x-length run")
    p.add_argument("--no-stream", dest="stream", action="store_false", help="skip the UDP stream latency run")
    p.add_argument("--json", action="store_true", help="machine-readable output")

    p = sub.add_parser("stream", help="retarget a live body-tracker stream (UDP JSON)",
                       description="Receive tracker frames (one JSON datagram each, see stream/protocol.py) and "
                       "send balanced robot commands, one per frame: causal filter, limiter, stabiliser and IK.")
    p.add_argument("--listen", required=True, help="udp://HOST:PORT to receive tracker frames on")
    p.add_argument("--send", required=True, help="udp://HOST:PORT to send commands to")
    p.add_argument("--robot", default="talos", help="talos (default) or g1")
    p.add_argument("--fps", type=_positive_float, default=30.0, help="tracker frame rate (30)")
    p.add_argument("--solver", choices=("qp", "pinv"), default="qp")
    p.add_argument("--lead-in", type=_non_negative_float, default=1.0, help="seconds of blend from standing")
    p.add_argument("--max-frames", type=int, default=None, help="stop after this many commands")
    p.add_argument("--idle-timeout", type=_positive_float, default=5.0, help="stop after this long without data (s)")
    p.add_argument("--json", action="store_true", help="print the final report as JSON")

    p = sub.add_parser("replay", help="send a capture file as a live tracker would",
                       description="Stream any readable capture file as tracker frames (UDP JSON).")
    p.add_argument("file", help="capture file")
    p.add_argument("--to", required=True, help="udp://HOST:PORT")
    p.add_argument("--rate", type=_non_negative_float, default=1.0, help="playback speed (1 = real time, 0 = flat out)")
    _add_input_options(p)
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


def _batch_inputs(spec: str) -> list[Path] | None:
    """The capture files a folder or glob names; None for a single file."""
    import glob

    path = Path(spec)
    if path.is_dir():
        files = sorted(p for p in path.rglob("*") if p.suffix.lower() in CAPTURE_SUFFIXES)
        return files
    if any(ch in spec for ch in "*?["):
        return sorted(Path(p) for p in glob.glob(spec, recursive=True) if Path(p).is_file())
    return None


CAPTURE_SUFFIXES = (".bvh", ".mvnx", ".csv", ".npz")


def _convert_options(args: argparse.Namespace) -> dict[str, Any]:
    return dict(solver=args.solver, stabilise=args.stabilise, calibration=args.calibration,
                smoothing=args.smoothing, lead_in=args.lead_in, velocity_factor=args.velocity_factor,
                gamma=args.gamma, k_xi=args.k_xi, variable_height=args.variable_height, output_fps=args.output_fps)


def cmd_convert(args: argparse.Namespace) -> int:
    from retarget.conversion import convert
    from retarget.readers import load_motion
    from retarget.report import format_summary

    if args.urdf and not args.profile:
        raise RetargetError("--urdf needs --profile (a robot profile YAML naming soles, chains and landmarks)")
    if args.velocity_factor > 1:
        raise RetargetError(f"--velocity-factor must be in (0, 1], got {args.velocity_factor}")
    if args.jobs < 1:
        raise RetargetError(f"--jobs must be >= 1, got {args.jobs}")
    batch = _batch_inputs(args.input)
    if batch is not None:
        return _convert_batch(args, batch)
    robot_name = Path(args.profile).stem if args.profile else args.robot
    out = Path(args.output) if args.output else Path(f"{Path(args.input).stem}_{robot_name}.{args.format or 'npz'}")
    options = _convert_options(args)
    if _streams(args, out, options):
        return _convert_streamed(args, out, options)
    motion = load_motion(args.input, **_overrides(args))
    with _conversion_progress(args) as progress:
        traj = convert(motion, args.robot, progress=progress, urdf=args.urdf, profile=args.profile, **options)
    traj.save(out, format=args.format)
    summary = traj.metadata["summary"]
    if args.json:
        print(json.dumps({"output": str(out), **summary}, indent=2, default=str))
    else:
        print(format_summary(summary, traj, out))
    return 0


@contextmanager
def _conversion_progress(args: argparse.Namespace):
    """A progress callback (stage, done, total) drawing a bar on stderr, or None with ``--quiet``."""
    if args.quiet:
        yield None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    name = Path(args.input).name
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), transient=True, console=_stderr_console()) as bar:
        task = bar.add_task(f"converting {name}", total=None)

        def progress(stage: str, done: int, total: int) -> None:
            bar.update(task, description=f"{stage} {name}", completed=done, total=total)

        yield progress


def _streams(args: argparse.Namespace, out: Path, options: dict[str, Any]) -> bool:
    """Whether ``convert`` streams the file through the pipeline (bounded memory: a BVH file to an
    NPZ with offline smoothing and no resampling; the result is the same as the in-memory one)."""
    from retarget.conversion import streamable

    npz = (args.format or ("csv" if out.suffix.lower() == ".csv" else "npz")) == "npz"
    return npz and Path(args.input).is_file() and streamable(args.input, options)


def _convert_streamed(args: argparse.Namespace, out: Path, options: dict[str, Any]) -> int:
    """``convert`` of one file, streamed (:func:`retarget.conversion.convert_file`)."""
    from types import SimpleNamespace

    from retarget.conversion import convert_file
    from retarget.report import format_summary

    with _conversion_progress(args) as progress:
        summary = convert_file(args.input, out, args.robot, urdf=args.urdf, profile=args.profile,
                               overrides=_overrides(args), progress=progress, **options)
    if args.json:
        print(json.dumps({"output": str(out), **summary}, indent=2, default=str))
    else:
        import numpy as np

        with np.load(out, allow_pickle=False) as z:
            header = SimpleNamespace(robot=str(z["robot"]), joint_names=[str(n) for n in z["joint_names"]],
                                     metadata=json.loads(str(z["metadata"])))
        print(format_summary(summary, header, out))
    return 0


def _convert_one(job: tuple) -> dict[str, Any]:
    """Batch worker: convert one clip; failures come back as a row with the reason."""
    path, out, robot, urdf, profile, fmt, overrides, options = job
    from retarget.conversion import convert
    from retarget.readers import load_motion

    try:
        traj = convert(load_motion(path, **overrides), robot, urdf=urdf, profile=profile, **options)
        traj.save(out, format=fmt)
    except RetargetError as exc:
        return {"clip": str(path), "status": "failed", "reason": str(exc)}
    except Exception as exc:  # a batch keeps going; the row says what broke
        return {"clip": str(path), "status": "failed", "reason": f"{type(exc).__name__}: {exc}"}
    s = traj.metadata["summary"]
    return {"clip": str(path), "status": "ok", "output": str(out), "frames": s["frames"],
            "zmp_margin_min_mm": s["zmp_margin_min_mm"], "sole_drift_mm": s["sole_drift_mm"],
            "arm_fidelity_deg": s["fidelity"]["arm"]["mean"], "warnings": s["warnings"]}


def _convert_batch(args: argparse.Namespace, files: list[Path]) -> int:
    from concurrent.futures import ProcessPoolExecutor

    if not files:
        raise RetargetError(f"{args.input}: no capture files ({', '.join(CAPTURE_SUFFIXES)}) found")
    out_dir = Path(args.output or "converted")
    out_dir.mkdir(parents=True, exist_ok=True)
    robot_name = Path(args.profile).stem if args.profile else args.robot
    suffix = args.format or "npz"
    jobs = [(str(f), str(out_dir / f"{f.stem}_{robot_name}.{suffix}"), args.robot, args.urdf, args.profile,
             args.format, _overrides(args), _convert_options(args)) for f in files]
    rows: list[dict[str, Any]] = []
    if args.quiet:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            rows = list(pool.map(_convert_one, jobs))
    else:
        from rich.progress import Progress

        with Progress(console=_stderr_console(), transient=True) as bar, \
                ProcessPoolExecutor(max_workers=args.jobs) as pool:
            task = bar.add_task(f"converting {len(jobs)} clips", total=len(jobs))
            for row in pool.map(_convert_one, jobs):
                rows.append(row)
                bar.advance(task)
    failed = [r for r in rows if r["status"] != "ok"]
    if args.json:
        print(json.dumps({"clips": rows, "failed": len(failed)}, indent=2, default=str))
    else:
        print("| clip | frames | status | ZMP margin min mm | drift mm | arm fidelity deg |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            if r["status"] == "ok":
                print(f"| {Path(r['clip']).name} | {r['frames']} | ok | {r['zmp_margin_min_mm']:.1f} | "
                      f"{r['sole_drift_mm']:.3f} | {r['arm_fidelity_deg']:.1f} |")
            else:
                print(f"| {Path(r['clip']).name} | - | FAILED: {r['reason']} | - | - | - |")
        print(f"{len(rows) - len(failed)} converted, {len(failed)} failed; outputs in {out_dir}")
    return 1 if failed else 0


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


def cmd_bench(args: argparse.Namespace) -> int:
    from retarget.bench.stages import format_table, run_benchmark

    clip = args.clip or str(Path(__file__).resolve().parent.parent / "data" / "samples" / "reach.bvh")
    if args.repeat < 1:
        raise RetargetError(f"--repeat must be >= 1, got {args.repeat}")
    result = run_benchmark(clip, args.robot, repeat=args.repeat, scaling=args.scaling, stream=args.stream)
    print(json.dumps(result.as_dict(), indent=2) if args.json else format_table(result))
    return 0


def cmd_stream(args: argparse.Namespace) -> int:
    from retarget.stream.session import StreamingRetargeter
    from retarget.stream.udp import parse_address, serve

    parse_address(args.listen)
    parse_address(args.send)
    session = StreamingRetargeter(args.robot, fps=args.fps, lead_in=args.lead_in, solver=args.solver)
    print(f"listening on {args.listen}, sending to {args.send}", file=sys.stderr)
    report = serve(session, args.listen, args.send, max_frames=args.max_frames, idle_timeout=args.idle_timeout)
    summary = report.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{summary['frames']} frames; {summary['malformed']} malformed, {summary['out_of_order']} out of order, "
              f"{summary['gap_frames']} predicted for gaps; latency p50 {summary['latency_p50_ms']:.2f} ms, "
              f"p99 {summary['latency_p99_ms']:.2f} ms")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from retarget.stream.udp import replay

    sent = replay(args.file, args.to, rate=args.rate, **_overrides(args))
    print(f"sent {sent} frames to {args.to}", file=sys.stderr)
    return 0


def _viz(name: str):
    def run(args: argparse.Namespace) -> int:
        import retarget.viz.cli

        return retarget.viz.cli.COMMANDS[name][3](args)

    return run


def _learn(words: str):
    def run(args: argparse.Namespace) -> int:
        import retarget.learn.cli

        return retarget.learn.cli.COMMANDS[words][1](args)

    return run


def _simulate(args: argparse.Namespace) -> int:
    import retarget.physics.cli

    return retarget.physics.cli.run(args)


def _export(args: argparse.Namespace) -> int:
    import retarget.exporters.cli

    return retarget.exporters.cli.run(args)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    handlers = {"inspect": cmd_inspect, "convert": cmd_convert, "robots": cmd_robots, "bench": cmd_bench,
                "stream": cmd_stream, "replay": cmd_replay, "export": _export, "preview": _viz("preview"),
                "report": _viz("report"), "simulate": _simulate, "dmp": _learn("dmp"),
                "learn": lambda a: _learn(f"learn {a.learn_command}")(a)}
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
