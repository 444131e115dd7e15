"""``retarget convert``: one capture file, streamed when it can be, or a folder of them in parallel."""

from __future__ import annotations

import argparse
import glob
import json
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from retarget.cli.summary import format_summary
from retarget.conversion import convert, convert_file, streamable
from retarget.errors import RetargetError
from retarget.readers import load_motion

__all__ = ["cmd_convert", "overrides", "stderr_console"]


def overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The reader overrides given on the command line."""
    return {k: getattr(args, k) for k in ("unit", "up", "mapping", "convention", "fps")
            if getattr(args, k, None) is not None}


def _batch_inputs(spec: str) -> list[Path] | None:
    """The capture files a folder or glob names; None for a single file."""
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
                gamma=args.gamma, k_xi=args.k_xi, variable_height=args.variable_height,
                output_fps=args.output_fps, stepping=args.stepping)


def cmd_convert(args: argparse.Namespace) -> int:
    """``retarget convert``: one file (in memory, or streamed for BVH -> NPZ) or a batch."""
    if args.urdf and not args.profile:
        raise RetargetError("--urdf needs --profile "
                            "(a robot profile YAML naming soles, chains and landmarks)")
    if args.velocity_factor > 1:
        raise RetargetError(f"--velocity-factor must be in (0, 1], got {args.velocity_factor}")
    if args.jobs < 1:
        raise RetargetError(f"--jobs must be >= 1, got {args.jobs}")
    batch = _batch_inputs(args.input)
    if batch is not None:
        return _convert_batch(args, batch)
    robot_name = Path(args.profile).stem if args.profile else args.robot
    out = (Path(args.output) if args.output
           else Path(f"{Path(args.input).stem}_{robot_name}.{args.format or 'npz'}"))
    options = _convert_options(args)
    if _streams(args, out, options):
        return _convert_streamed(args, out, options)
    motion = load_motion(args.input, **overrides(args))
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
    name = Path(args.input).name
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), transient=True, console=stderr_console()) as bar:
        task = bar.add_task(f"converting {name}", total=None)

        def progress(stage: str, done: int, total: int) -> None:
            bar.update(task, description=f"{stage} {name}", completed=done, total=total)

        yield progress


def _streams(args: argparse.Namespace, out: Path, options: dict[str, Any]) -> bool:
    """Whether ``convert`` streams the file through the pipeline (bounded memory: a BVH file to an
    NPZ with offline smoothing and no resampling; the result is the same as the in-memory one)."""
    npz = (args.format or ("csv" if out.suffix.lower() == ".csv" else "npz")) == "npz"
    return npz and Path(args.input).is_file() and streamable(args.input, options)


def _convert_streamed(args: argparse.Namespace, out: Path, options: dict[str, Any]) -> int:
    """``convert`` of one file, streamed (:func:`retarget.conversion.convert_file`)."""
    with _conversion_progress(args) as progress:
        summary = convert_file(args.input, out, args.robot, urdf=args.urdf, profile=args.profile,
                               overrides=overrides(args), progress=progress, **options)
    if args.json:
        print(json.dumps({"output": str(out), **summary}, indent=2, default=str))
    else:
        with np.load(out, allow_pickle=False) as z:
            header = SimpleNamespace(robot=str(z["robot"]), joint_names=[str(n) for n in z["joint_names"]],
                                     metadata=json.loads(str(z["metadata"])))
        print(format_summary(summary, header, out))
    return 0


def _convert_one(job: tuple) -> dict[str, Any]:
    """Batch worker: convert one clip; failures come back as a row with the reason."""
    path, out, robot, urdf, profile, fmt, overrides, options = job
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
    if not files:
        raise RetargetError(f"{args.input}: no capture files ({', '.join(CAPTURE_SUFFIXES)}) found")
    out_dir = Path(args.output or "converted")
    out_dir.mkdir(parents=True, exist_ok=True)
    robot_name = Path(args.profile).stem if args.profile else args.robot
    suffix = args.format or "npz"
    jobs = [(str(f), str(out_dir / f"{f.stem}_{robot_name}.{suffix}"), args.robot, args.urdf, args.profile,
             args.format, overrides(args), _convert_options(args)) for f in files]
    rows: list[dict[str, Any]] = []
    if args.quiet:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            rows = list(pool.map(_convert_one, jobs))
    else:
        with Progress(console=stderr_console(), transient=True) as bar, \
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


def stderr_console() -> Console:
    """A rich console on standard error (progress bars stay off the printed results)."""
    return Console(stderr=True)
