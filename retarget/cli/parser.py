"""The ``retarget`` argument parser: one function per command adds its arguments.

Only argument parsing; :mod:`retarget.cli` runs the commands. The later stages' commands (export,
preview, report, dmp, learn, simulate) add their own arguments (their ``cli`` modules).
"""

from __future__ import annotations

import argparse

import retarget.exporters.cli
import retarget.physics.cli
import retarget.viz.cli
from retarget.cli.arguments import add_input_options, non_negative_float, positive_float
from retarget.cli.learn_arguments import add_dmp_arguments, add_reach_arguments, add_sweep_arguments
from retarget.cli.profile import add_profile
from retarget.version import __version__

__all__ = ["build_parser"]


def add_robot_files(p: argparse.ArgumentParser) -> None:
    """``--urdf``/``--profile``: a robot that is not bundled (replacing ``--robot``)."""
    p.add_argument("--urdf", help="any other robot: its URDF (with --profile; default: the profile's)")
    p.add_argument("--profile", help="robot profile YAML (docs/profile_format.md; `retarget profile init` "
                   "drafts one)")


def calibration_frame(text: str) -> str | int:
    """``--calibration``: auto, first, tpose or a frame index >= 0."""
    if text in ("auto", "first", "tpose"):
        return text
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"use auto, first, tpose or a frame index, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"frame index must be >= 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The parser of every ``retarget`` command."""
    parser = argparse.ArgumentParser(
        prog="retarget",
        description="Human motion capture -> balanced, limit-safe humanoid joint trajectories.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    add_inspect(sub)
    add_convert(sub)
    sub.add_parser("robots", help="list the bundled robots", description="List the bundled robot profiles.")
    add_profile(sub)
    add_later_stages(sub)
    add_bench(sub)
    add_stream(sub)
    add_replay(sub)
    return parser


def add_inspect(sub) -> None:
    p = sub.add_parser("inspect", help="describe a capture file", description="Describe a capture file: "
                       "format, fps, frames, skeleton convention and segment mapping, unit and up axis, "
                       "the person's height, whether the feet stay planted, missing data.")
    p.add_argument("file", help="BVH, MVNX, Kinect v2 CSV, or segment-pose CSV/NPZ")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    add_input_options(p)


def add_convert(sub) -> None:
    p = sub.add_parser("convert", help="convert a capture file into a robot trajectory",
                       description="Retarget, smooth, limit and balance a capture file for a robot; "
                       "writes the trajectory (NPZ or CSV) and prints a summary.")
    p.add_argument("input", help="capture file, or a folder or glob pattern of them (batch: -o is a folder)")
    p.add_argument("--robot", default="talos", help="bundled robot: talos (default) or g1")
    add_robot_files(p)
    p.add_argument("-o", "--output",
                   help="output file (default: <input stem>_<robot>.npz here); batch: output folder")
    p.add_argument("--jobs", type=int, default=None,
                   help="batch: parallel processes on this machine (default 1)")
    p.add_argument("--ray", nargs="?", const="auto", default=None, metavar="auto|ADDRESS",
                   help="batch: one Ray task per clip on a Ray cluster: auto (the cluster RAY_ADDRESS names, "
                        "else one started by `ray start` here, else a new local one), or the cluster's "
                        "address (needs the [ray] extra)")
    p.add_argument("--force", action="store_true",
                   help="batch: convert every clip again (default: skip the clips the output folder's "
                        "manifest.jsonl lists as converted from the same file with the same options)")
    p.add_argument("--format", choices=("npz", "csv"),
                   help="output format (default: from the suffix, else npz)")
    p.add_argument("--solver", choices=("qp", "pinv"), default="qp", help="IK solver (default qp)")
    p.add_argument("--no-stabilise", dest="stabilise", action="store_false",
                   help="kinematic result only: on a clip where the person steps the robot steps too "
                        "(stance soles fixed and flat, legs imitated), else the base placed so the lower "
                        "sole rests on z = 0")
    p.add_argument("--stepping", choices=("auto", "off"), default="auto",
                   help="auto (default): with --no-stabilise the robot takes the person's steps; off: "
                        "a stepping clip holds the legs at the standing posture (the balanced conversion "
                        "always does, for now)")
    p.add_argument("--calibration", type=calibration_frame, default="auto",
                   help="calibration frame: auto (T-pose at the start, else first), first, tpose, "
                        "or an index")
    p.add_argument("--smoothing", choices=("offline", "causal"), default="offline", help="Kalman mode")
    p.add_argument("--lead-in", type=non_negative_float, default=1.0,
                   help="seconds of blend from standing (1.0)")
    p.add_argument("--velocity-factor", type=positive_float, default=0.8,
                   help="limiter speed as a fraction of the URDF velocity limit (0.8)")
    p.add_argument("--output-fps", type=positive_float, default=None,
                   help="trajectory rate, Hz (default: the capture's; the capture is resampled first)")
    p.add_argument("--gamma", type=non_negative_float, default=0.5, help="ZMP P-control gain, 1/s (0.5)")
    p.add_argument("--k-xi", type=non_negative_float, default=4.0,
                   help="capture-point feedback gain, 1/s (4.0)")
    p.add_argument("--variable-height", action="store_true",
                   help="LIPM with w2 = (z_com'' + g) / (z_com - z_zmp) instead of g / z_c")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    add_input_options(p)


def add_later_stages(sub) -> None:
    """export, preview, report, dmp, learn, simulate: their arguments come from their packages."""
    p = sub.add_parser("export", help=retarget.exporters.cli.HELP,
                       description=retarget.exporters.cli.DESCRIPTION)
    retarget.exporters.cli.add_arguments(p)
    for name, (help_text, description, add, _run) in retarget.viz.cli.COMMANDS.items():
        add(sub.add_parser(name, help=help_text, description=description))
    add_dmp_arguments(sub.add_parser("dmp", help="encode a trajectory's joints as DMPs (JSON)",
                           description="Encode the selected joints of a trajectory as Dynamical Movement "
                           "Primitives and write their parameters as JSON."))
    p = sub.add_parser("learn", help="refine a demonstration by reinforcement learning (PI^BB)",
                       description="Seed learning with a balanced demonstration: DMPs refined by PI^BB with "
                       "covariance adaptation, with the paper's cost function.")
    learn_sub = p.add_subparsers(dest="learn_command", metavar="TASK")
    learn_sub.required = True
    for words, help_text in (("learn reach", "learn a balanced reach to a new goal"),
                             ("learn sweep", "grid-search a cost weight, in parallel processes")):
        add = add_reach_arguments if words == "learn reach" else add_sweep_arguments
        add(learn_sub.add_parser(words.split()[1], help=help_text, description=help_text))
    p = sub.add_parser("simulate", help="play a trajectory on a simulated robot (MuJoCo) and judge it",
                       description="Play a trajectory in MuJoCo at 1 kHz (free base, sole contact boxes, "
                       "PD + inverse-dynamics feed-forward) and report whether the robot stands: fall, "
                       "foot slip, centre-of-pressure margin, tracking error, torque use. Exit 0: stood; "
                       "1: fell or slipped.")
    retarget.physics.cli.add_arguments(p)


def add_bench(sub) -> None:
    p = sub.add_parser("bench", help="time every stage against the kinematic floor",
                       description="Benchmark the conversion stage by stage on one clip, in one run: "
                       "frames per second per stage and whole, the kinematic floor (FK + Jacobians) and "
                       "the ratio to it, scaling with clip length, peak memory.")
    p.add_argument("--robot", default="talos", help="talos (default) or g1")
    add_robot_files(p)
    p.add_argument("--clip", default=None, help="capture file (default: the bundled sample)")
    p.add_argument("--repeat", type=int, default=3, help="runs per stage; the best is kept (3)")
    p.add_argument("--no-scaling", dest="scaling", action="store_false", help="skip the 10x-length run")
    p.add_argument("--short", action="append", default=[], metavar="CLIP",
                   help="a short clip for the usage figures too (library call, whole process, live round "
                   "trip); repeatable")
    p.add_argument("--no-usage", dest="usage", action="store_false",
                   help="skip the usage figures (library call, whole process, live round trip)")
    p.add_argument("--no-stream", dest="stream", action="store_false",
                   help="skip the live round trips (a sender process to a retarget stream process)")
    p.add_argument("--json", action="store_true", help="machine-readable output")


def add_stream(sub) -> None:
    p = sub.add_parser("stream", help="retarget a live body-tracker stream (UDP JSON)",
                       description="Receive tracker frames (one JSON datagram each, see "
                       "retarget/stream/protocol.py) and send balanced robot commands, one per frame: "
                       "causal filter, limiter, stabiliser and IK.")
    p.add_argument("--listen", required=True, help="udp://HOST:PORT to receive tracker frames on")
    p.add_argument("--send", required=True, help="udp://HOST:PORT to send commands to")
    p.add_argument("--robot", default="talos", help="talos (default) or g1")
    add_robot_files(p)
    p.add_argument("--fps", type=positive_float, default=30.0, help="tracker frame rate (30)")
    p.add_argument("--solver", choices=("qp", "pinv"), default="qp")
    p.add_argument("--lead-in", type=non_negative_float, default=1.0, help="seconds of blend from standing")
    p.add_argument("--max-frames", type=int, default=None, help="stop after this many commands")
    p.add_argument("--idle-timeout", type=positive_float, default=5.0,
                   help="stop after this long without data (s)")
    p.add_argument("--json", action="store_true", help="print the final report as JSON")


def add_replay(sub) -> None:
    p = sub.add_parser("replay", help="send a capture file as a live tracker would",
                       description="Stream any readable capture file as tracker frames (UDP JSON).")
    p.add_argument("file", help="capture file")
    p.add_argument("--to", required=True, help="udp://HOST:PORT")
    p.add_argument("--rate", type=non_negative_float, default=1.0,
                   help="playback speed (1 = real time, 0 = flat out)")
    add_input_options(p)
