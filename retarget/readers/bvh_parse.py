"""BVH (Biovision hierarchy) text -> :class:`~retarget.readers.bvh_clip.BvhClip`.

:func:`parse_bvh` parses a whole file's text, :func:`read_bvh` a file; :func:`parse_hierarchy`,
:func:`motion_header`, :func:`fast_values` and :func:`checked_values` are the pieces a reader that
streams the file uses.

What is accepted:

* any channel order and count per joint (3- or 6-channel joints, or any subset), channel names
  in any case;
* End Sites, kept as extra leaf joints (``end_site=True``, named ``<parent>_End``);
* joint names of several words (every token up to the ``{`` on the joint's line);
* tabs or spaces, CRLF/LF/CR line ends, mixed, and a UTF-8 BOM.

Errors are :class:`~retarget.errors.InputError` naming the file and the line: a malformed
hierarchy, a bad or non-finite number, a frame with the wrong number of values, a frame count that
does not match the frame lines, zero frames, no channels, a truncated file.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from retarget.errors import InputError
from retarget.readers.bvh_clip import POSITION_CHANNELS, ROTATION_CHANNELS, BvhClip, BvhJoint
from retarget.readers.textfile import read_text

_CHANNEL_NAMES = {name.lower(): name for name in (*POSITION_CHANNELS, *ROTATION_CHANNELS)}
_TOKEN = re.compile(r"[{}]|[^\s{}]+")


class _Tokens:
    """Hierarchy tokens with their line numbers."""

    def __init__(self, lines: Sequence[str], path: str | None):
        self.items: list[tuple[str, int]] = []
        self.path = path
        self.pos = 0
        for number, line in enumerate(lines, start=1):
            for tok in _TOKEN.findall(line):
                self.items.append((tok, number))
                if tok == "MOTION":
                    return

    def peek(self) -> tuple[str, int]:
        if self.pos >= len(self.items):
            last = self.items[-1][1] if self.items else 1
            raise InputError(self.path, f"line {last}", "file ends inside the HIERARCHY section (truncated?)")
        return self.items[self.pos]

    def next(self) -> tuple[str, int]:
        tok = self.peek()
        self.pos += 1
        return tok

    def expect(self, value: str) -> int:
        tok, line = self.next()
        if tok != value:
            raise InputError(self.path, f"line {line}", f"expected {value!r}, found {tok!r}")
        return line

    def number(self, what: str) -> float:
        tok, line = self.next()
        try:
            value = float(tok)
        except ValueError:
            raise InputError(self.path, f"line {line}", f"{what}: {tok!r} is not a number") from None
        if not math.isfinite(value):
            raise InputError(self.path, f"line {line}", f"{what}: non-finite value {tok!r}")
        return value


def parse_bvh(text: str, path: str | Path | None = None) -> BvhClip:
    """Parse BVH text.

    Args:
        text: the whole file.
        path: the file, for error messages.

    Raises:
        InputError: malformed hierarchy, bad numbers, wrong value counts, non-finite values,
            no frames, truncated file -- the message names the line (or frame).
    """
    src = None if path is None else str(path)
    lines = text.splitlines()
    joints, motion_line = parse_hierarchy(lines, src)
    n_channels = sum(len(j.channels) for j in joints)
    frame_time, motion = _parse_motion(lines, motion_line, n_channels, src)
    return BvhClip(joints, frame_time, motion)


def read_bvh(path: str | Path) -> BvhClip:
    """Read and parse a BVH file (see :func:`parse_bvh`)."""
    return parse_bvh(read_text(path), path)


def is_motion_line(line: str) -> bool:
    """True if a line holds the ``MOTION`` token (the end of the HIERARCHY section)."""
    return "MOTION" in _TOKEN.findall(line)


def parse_hierarchy(lines: Sequence[str], src: str | None = None) -> tuple[tuple[BvhJoint, ...], int]:
    """The HIERARCHY section of a BVH file's lines: the joints and the (1-based) line of ``MOTION``.

    Only the lines up to the one with the ``MOTION`` token are looked at (a reader that streams
    the file may pass just those). Raises :class:`InputError` as :func:`parse_bvh` does.
    """
    toks = _Tokens(lines, src)
    first, line = toks.next()
    if first != "HIERARCHY":
        raise InputError(src, f"line {line}", f"not a BVH file: expected 'HIERARCHY', found {first!r}")
    hierarchy = _Hierarchy(toks, src)
    while True:
        tok, line = toks.next()
        if tok == "MOTION" and not hierarchy.stack and hierarchy.names:
            return hierarchy.joints(), line
        hierarchy.read(tok, line)


class _Hierarchy:
    """The joints of a HIERARCHY section, built token by token (End Sites as ``<parent>_End``)."""

    def __init__(self, toks: _Tokens, src: str | None):
        self.toks, self.src = toks, src
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[tuple[float, float, float] | None] = []
        self.channels: list[tuple[str, ...]] = []
        self.ends: list[bool] = []
        self.stack: list[int] = []              # the open joints, innermost last
        self.seen: set[str] = set()             # ROOT and JOINT names

    def joints(self) -> tuple[BvhJoint, ...]:
        return tuple(
            BvhJoint(n, p, o, c, e)  # type: ignore[arg-type]
            for n, p, o, c, e in zip(self.names, self.parents, self.offsets, self.channels, self.ends,
                                     strict=True)
        )

    def read(self, tok: str, line: int) -> None:
        """Take one statement of the section, starting with ``tok`` on line ``line``."""
        inside = bool(self.stack)
        if tok in ("ROOT", "JOINT"):
            self._open(tok, line)
        elif tok == "End" and inside:
            self._end_site()
        elif tok == "OFFSET" and inside:
            j = self.stack[-1]
            if self.offsets[j] is not None:
                raise InputError(self.src, f"line {line}", f"second OFFSET for joint {self.names[j]!r}")
            self.offsets[j] = self._offset()
        elif tok == "CHANNELS" and inside:
            j = self.stack[-1]
            if self.channels[j]:
                raise InputError(self.src, f"line {line}", f"second CHANNELS for joint {self.names[j]!r}")
            self.channels[j] = self._channel_list()
        elif tok == "}" and inside:
            j = self.stack.pop()
            if self.offsets[j] is None:
                raise InputError(self.src, f"line {line}", f"joint {self.names[j]!r} has no OFFSET")
        else:
            where = f"inside joint {self.names[self.stack[-1]]!r}" if inside else "in the HIERARCHY"
            raise InputError(self.src, f"line {line}", f"unexpected {tok!r} {where}")

    def _add(self, name: str, offset: tuple[float, float, float] | None, end_site: bool) -> None:
        self.names.append(name)
        self.parents.append(self.stack[-1] if self.stack else -1)
        self.offsets.append(offset)
        self.channels.append(())
        self.ends.append(end_site)

    def _open(self, tok: str, line: int) -> None:
        """``ROOT <name> {`` or ``JOINT <name> {``: the name is every token left on the line."""
        if (tok == "ROOT") != (not self.stack):
            where = "inside a joint" if self.stack else "outside any ROOT"
            raise InputError(self.src, f"line {line}", f"{tok} {where}")
        parts = []
        while True:
            name_tok, name_line = self.toks.peek()
            if name_tok == "{" or name_line != line:
                break
            parts.append(name_tok)
            self.toks.pos += 1
        if not parts:
            raise InputError(self.src, f"line {line}", "joint without a name")
        name = " ".join(parts)
        if name in self.seen:
            raise InputError(self.src, f"line {line}", f"duplicate joint name {name!r}")
        self.seen.add(name)
        self.toks.expect("{")
        self._add(name, None, False)
        self.stack.append(len(self.names) - 1)

    def _end_site(self) -> None:
        """``End Site { OFFSET x y z }``."""
        self.toks.expect("Site")
        self.toks.expect("{")
        self.toks.expect("OFFSET")
        offset = self._offset()
        self.toks.expect("}")
        self._add(f"{self.names[self.stack[-1]]}_End", offset, True)

    def _offset(self) -> tuple[float, float, float]:
        toks = self.toks
        return toks.number("OFFSET"), toks.number("OFFSET"), toks.number("OFFSET")

    def _channel_list(self) -> tuple[str, ...]:
        """``<count> <name> ...`` after ``CHANNELS``: the names, spelt as :data:`POSITION_CHANNELS` and
        :data:`ROTATION_CHANNELS` spell them (matched ignoring case)."""
        count_tok, cline = self.toks.next()
        if not count_tok.isdigit() or not 0 <= int(count_tok) <= 64:
            raise InputError(self.src, f"line {cline}",
                             f"CHANNELS count {count_tok!r} is not a small integer")
        chans = []
        for _ in range(int(count_tok)):
            ch, chline = self.toks.next()
            canonical = _CHANNEL_NAMES.get(ch.lower())
            if canonical is None:
                raise InputError(self.src, f"line {chline}",
                                 f"unknown channel {ch!r} (CHANNELS {count_tok} declared)")
            chans.append(canonical)
        return tuple(chans)


_FRAMES = re.compile(r"^\s*Frames\s*:\s*(\S+)\s*$", re.IGNORECASE)
_FRAME_TIME = re.compile(r"^\s*Frame\s+Time\s*:\s*(\S+)\s*$", re.IGNORECASE)


def _parse_motion(lines: Sequence[str], motion_line: int, n_channels: int,
                  src: str | None) -> tuple[float, np.ndarray]:
    """The MOTION section after line ``motion_line`` (1-based): the frame time (s) and the channel
    values (N, C)."""
    body = [(i + 1, line) for i, line in enumerate(lines[motion_line:], start=motion_line) if line.strip()]
    if len(body) < 2:
        raise InputError(src, f"line {len(lines)}",
                         "file ends before 'Frames:' and 'Frame Time:' (truncated?)")
    (fl, ftext), (tl, ttext) = body[0], body[1]
    n_frames, frame_time = motion_header(fl, ftext, tl, ttext, motion_line, n_channels, src)
    data = body[2:]
    if len(data) < n_frames:
        last = data[-1][0] if data else tl
        raise InputError(src, f"line {last}",
                         f"truncated: 'Frames: {n_frames}' but only {len(data)} frame lines")
    if len(data) > n_frames:
        raise InputError(src, f"line {data[n_frames][0]}",
                         f"'Frames: {n_frames}' but the file has {len(data)} frame lines")
    values = fast_values(data, n_frames, n_channels)
    if values is None:
        values = checked_values(data, n_frames, n_channels, src)
    finite = np.isfinite(values).all(axis=1)
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        raise InputError(src, f"line {data[k][0]}", f"frame {k} has a non-finite value")
    return frame_time, values


def motion_header(fl: int, ftext: str, tl: int, ttext: str, motion_line: int, n_channels: int,
                  src: str | None) -> tuple[int, float]:
    """(frame count, frame time s) from the ``Frames:`` line ``ftext`` (line ``fl``) and the
    ``Frame Time:`` line ``ttext`` (line ``tl``); InputError as :func:`parse_bvh` raises it."""
    m = _FRAMES.match(ftext)
    if m is None or not m.group(1).isdigit():
        raise InputError(src, f"line {fl}", f"expected 'Frames: <count>', found {ftext.strip()[:40]!r}")
    n_frames = int(m.group(1))
    m = _FRAME_TIME.match(ttext)
    frame_time = None
    if m is not None:
        try:
            frame_time = float(m.group(1))
        except ValueError:
            frame_time = None
    if frame_time is None:
        raise InputError(src, f"line {tl}", f"expected 'Frame Time: <seconds>', found {ttext.strip()[:40]!r}")
    if not math.isfinite(frame_time) or frame_time <= 0:
        raise InputError(src, f"line {tl}",
                         f"frame time must be a positive number of seconds, got {m.group(1)}")
    if n_frames == 0:
        raise InputError(src, f"line {fl}", "the clip has zero frames")
    if n_channels == 0:
        raise InputError(src, f"line {motion_line}", "the hierarchy has no channels")
    return n_frames, frame_time


def fast_values(data: Sequence[tuple[int, str]], n_frames: int, n_channels: int) -> np.ndarray | None:
    """(N, C) values of the frame lines ``data`` ((line number, text) pairs) parsed in one C call,
    or None when any line is not plain numbers with the right count (then :func:`checked_values`
    parses them again and names the faulty line)."""
    try:
        text = io.StringIO("\n".join(line for _, line in data))
        values = np.loadtxt(text, dtype=float, comments=None, ndmin=2)
    except ValueError:
        return None
    return values if values.shape == (n_frames, n_channels) else None


def checked_values(data: Sequence[tuple[int, str]], n_frames: int, n_channels: int, src: str | None,
                   first_frame: int = 0) -> np.ndarray:
    """(N, C) values of the frame lines ``data`` ((line number, text) pairs) parsed token by token,
    raising InputError at the first faulty line (``first_frame``: the frame number of ``data[0]``,
    for the message)."""
    rows = [line.split() for _, line in data]
    counts = np.fromiter((len(r) for r in rows), dtype=int, count=len(rows))
    wrong = np.flatnonzero(counts != n_channels)
    if wrong.size:
        k = int(wrong[0])
        raise InputError(src, f"line {data[k][0]}", f"frame {first_frame + k} has {counts[k]} values, "
                                                    f"the hierarchy has {n_channels} channels")
    flat = [tok for row in rows for tok in row]
    try:
        values = np.array(flat, dtype=float)
    except ValueError:
        for k, row in enumerate(rows):
            for tok in row:
                try:
                    float(tok)
                except ValueError:
                    raise InputError(src, f"line {data[k][0]}",
                                     f"frame {first_frame + k}: {tok[:30]!r} is not a number") from None
        raise InputError(src, None, "malformed number in the MOTION section") from None
    return values.reshape(n_frames, n_channels)
