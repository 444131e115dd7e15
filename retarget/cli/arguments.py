"""Argument types shared by every command line of the toolkit (argparse ``type=`` callables)."""

from __future__ import annotations

import argparse
import math


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def positive_float(text: str) -> float:
    """A number > 0."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """A number >= 0."""
    value = _number(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def add_input_options(p: argparse.ArgumentParser,
                      title: str = "input overrides (guessed when omitted)") -> None:
    """The reader overrides every command that reads a capture file takes, in a group ``title``."""
    g = p.add_argument_group(title)
    g.add_argument("--unit", help="length unit of the file: m, cm, mm, inch, cmu, or metres per unit")
    g.add_argument("--up", choices=("y", "z"), help="up axis of the file")
    g.add_argument("--mapping", metavar="FILE",
                   help="YAML/JSON {canonical_segment: joint_name} for unknown skeletons")
    g.add_argument("--convention", help="force a naming convention (cmu, bandai, mixamo, lafan1, xsens)")
    g.add_argument("--fps", type=positive_float, help="frame rate, for files without timing")
