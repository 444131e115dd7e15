"""``retarget export TRAJ --format F [-o OUT] [--robot NAME | --urdf URDF [--profile P]]``.

Argument parsing and printing only; :func:`retarget.exporters.registry.export_file` does the work. The lead's
``retarget/cli.py`` adds the subcommand with :func:`add_arguments` and calls :func:`run`; ``python -m
exporters.cli`` runs it on its own. Every error a user can cause (missing or malformed trajectory,
unknown format or robot, joints that do not match the robot) prints one line
``retarget: error: <file>: <where>: <what>`` on stderr and returns exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from retarget.errors import RetargetError
from retarget.exporters.registry import export_file, formats, get_format

EXIT_USAGE = 2
HELP = "export a trajectory for a learning or playback stack"
DESCRIPTION = ("Write a trajectory (NPZ or CSV from `retarget convert`) in another project's format. "
               "The robot model (for link poses and the joint order) is the trajectory's robot unless "
               "--robot, --urdf or --profile is given.")


def _format_help() -> str:
    lines = "; ".join(f"{f.name}: {f.summary}" for f in formats().values())
    return f"output format, one of: {', '.join(formats())} ({lines})"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``export`` arguments to ``parser`` (a subparser of ``retarget``)."""
    parser.add_argument("trajectory", help="trajectory file (NPZ or CSV written by `retarget convert`)")
    parser.add_argument("-f", "--format", required=True, metavar="FORMAT", help=_format_help())
    parser.add_argument("-o", "--output", help="output file (default: <TRAJ stem>_<format><suffix> here)")
    parser.add_argument("--robot", help="bundled robot profile (default: the trajectory's robot field)")
    parser.add_argument("--urdf", help="a URDF to build the model from (floating base); no profile needed")
    parser.add_argument("--profile", help="a robot profile YAML (its URDF, or --urdf's)")
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def default_output(trajectory: str | Path, format_name: str, suffix: str) -> Path:
    """``<trajectory stem>_<format><suffix>`` in the working directory."""
    return Path(f"{Path(trajectory).stem}_{format_name}{suffix}")


def run(args: argparse.Namespace) -> int:
    """Export as ``args`` says; print a summary. Returns 0, or 2 after a one-line error on stderr."""
    try:
        fmt = get_format(args.format)
        out = Path(args.output) if args.output else default_output(args.trajectory, fmt.name, fmt.suffix)
        result = export_file(args.trajectory, out, fmt.name, robot=args.robot, urdf=args.urdf,
                             profile=args.profile)
    except RetargetError as exc:
        message = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"retarget: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    if not getattr(args, "quiet", False):
        duration = (result.frames - 1) / result.fps if result.frames > 1 else 0.0
        print(f"wrote       {result.path}")
        print(f"format      {result.format}")
        print(f"robot       {result.robot} ({result.joints} joints)")
        print(f"frames      {result.frames} at {result.fps:g} fps ({duration:.2f} s)")
        for line in result.notes:
            print(line)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """A stand-alone parser (``python -m retarget.exporters.cli``)."""
    parser = argparse.ArgumentParser(prog="retarget export", description=DESCRIPTION)
    add_arguments(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
