"""The commands of ``retarget`` other than convert, and the later stages' commands, run lazily.

The later stages (export, preview, report, dmp, learn, simulate) import their heavy dependencies
(meshcat, matplotlib, MuJoCo) only when their command runs.
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
from importlib import import_module

import retarget.exporters.cli
import retarget.physics.cli
import retarget.viz.cli
from ik.models import bundled_robots
from ik.robot import load_robot
from retarget.cli.convert import overrides
from retarget.errors import RetargetError
from retarget.inspection import describe, format_description
from retarget.readers import load_motion
from retarget.samples import sample_path
from retarget.stream.session import StreamingRetargeter
from retarget.stream.udp import parse_address, replay, serve

__all__ = ["cmd_bench", "cmd_inspect", "cmd_replay", "cmd_robots", "cmd_stream", "later_stage"]


def _robot(args: argparse.Namespace):
    """The robot ``--robot`` names, or the one ``--profile`` (and ``--urdf``) give."""
    if args.urdf and not args.profile:
        raise RetargetError("--urdf needs --profile (a robot profile YAML naming soles, chains and "
                            "landmarks)")
    return load_robot(args.robot, urdf=args.urdf, profile=args.profile)


def cmd_inspect(args: argparse.Namespace) -> int:
    """``retarget inspect``: describe a capture file."""
    motion = load_motion(args.file, **overrides(args))
    report = describe(motion)
    if args.json:
        print(json.dumps(report, indent=2, default=str))
    else:
        print(format_description(report))
    return 0


def cmd_robots(args: argparse.Namespace) -> int:
    """``retarget robots``: the bundled robot profiles."""
    for name in bundled_robots():
        robot = load_robot(name)
        print(f"{name}: {robot.n_joints} actuated joints, URDF {robot.profile.urdf.name}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """``retarget bench``: every stage timed against the kinematic floor."""
    clip = args.clip or str(sample_path("reach.bvh"))
    if args.repeat < 1:
        raise RetargetError(f"--repeat must be >= 1, got {args.repeat}")
    for short in args.short:                          # a bad clip fails now, not after the stages
        load_motion(short)
    bench = import_module("retarget.bench.stages")   # the benchmark's modules only when it runs
    result = bench.run_benchmark(clip, _robot(args), repeat=args.repeat, scaling=args.scaling,
                                 stream=args.stream, short=args.short, usage=args.usage)
    print(json.dumps(result.as_dict(), indent=2) if args.json else bench.format_table(result))
    return 0


def cmd_stream(args: argparse.Namespace) -> int:
    """``retarget stream``: a live tracker stream in, robot commands out (UDP)."""
    parse_address(args.listen)
    parse_address(args.send)
    session = StreamingRetargeter(_robot(args), fps=args.fps, lead_in=args.lead_in, solver=args.solver)
    # everything built so far (model, session, imports) out of the collector's passes: a collection
    # during a frame then looks at that frame's objects only
    gc.collect()
    gc.freeze()
    # said once the socket is bound, so a tracker started on this line loses no frame
    report = serve(session, args.listen, args.send, max_frames=args.max_frames,
                   idle_timeout=args.idle_timeout,
                   ready=lambda: print(f"listening on {args.listen}, sending to {args.send}", file=sys.stderr,
                                       flush=True))
    summary = report.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{summary['frames']} frames; {summary['malformed']} malformed, "
              f"{summary['out_of_order']} out of order, "
              f"{summary['gap_frames']} predicted for gaps; latency p50 {summary['latency_p50_ms']:.2f} ms, "
              f"p99 {summary['latency_p99_ms']:.2f} ms")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    """``retarget replay``: send a capture file as a live tracker would."""
    sent = replay(args.file, args.to, rate=args.rate, **overrides(args))
    print(f"sent {sent} frames to {args.to}", file=sys.stderr)
    return 0


def later_stage(command: str):
    """The runner of a later stage's command (``preview``, ``report``, ``dmp``, ``learn``,
    ``simulate``, ``export``)."""
    if command in retarget.viz.cli.COMMANDS:
        return retarget.viz.cli.COMMANDS[command][3]
    if command == "dmp":
        return _learn_command("dmp")
    if command == "learn":
        return lambda args: _learn_command(f"learn {args.learn_command}")(args)
    if command == "simulate":
        return retarget.physics.cli.run
    if command == "export":
        return retarget.exporters.cli.run
    raise KeyError(command)


def _learn_command(words: str):
    """The runner of a learning command: the learning stage is imported only when one runs (its start-up
    time, docs/speed.md, is no other command's)."""
    return import_module("retarget.learn.cli").COMMANDS[words][1]
