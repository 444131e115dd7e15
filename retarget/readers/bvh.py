"""BVH (Biovision hierarchy) reader and writer.

Reading
-------
:func:`parse_bvh` turns BVH text into a :class:`BvhClip` (the hierarchy and the raw channel
values); :func:`forward_kinematics` poses every joint over all frames at once; :func:`load_bvh`
maps the joints to canonical segments (:mod:`retarget.skeletons`) and normalises them
(:mod:`retarget.readers.common`) into a :class:`~retarget.motion.HumanMotion`.

Conventions honoured:

* any channel order and count per joint (3- or 6-channel joints, or any subset); rotation channels
  are degrees, applied in the listed order as intrinsic rotations (``Zrotation Xrotation Yrotation``
  is ``R = Rz Rx Ry``);
* a joint's translation from its parent is its OFFSET, except for the components it has position
  channels for, which REPLACE the offset (the Bandai-Namco files carry the bone offset in the
  position channels of every joint; adding both would double the bones). The same holds for a
  root: its position is its position channels (its OFFSET only where it has none);
* End Sites are kept as extra leaf joints (``end_site=True``, named ``<parent>_End``);
* tabs or spaces, CRLF/LF/CR line ends, mixed;
* errors are :class:`~retarget.errors.InputError` naming the file and the line.

Frames and units: a clip is in its file's own axes and length unit; :func:`load_bvh` guesses the
unit (m, cm, mm, inch, CMU units) from the body height and the up axis (Y or Z) from the body,
both overridable.

Writing
-------
:func:`write_bvh` writes a clip atomically (temporary file, then ``os.replace``). To make a clip
from poses use :func:`clip_from_poses`; to re-encode one, :func:`rename_joints`,
:func:`scale_clip`, :func:`rotate_world` and :func:`set_rotation_order` (or :func:`reencode`,
which chains them). Each returns a new clip with the same motion: the same global joint positions
up to the scale and world rotation asked for.
"""

from __future__ import annotations

import io
import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.errors import InputError
from retarget.motion import HumanMotion
from retarget.files import atomic_write_text
from retarget.readers.common import RawCapture, check_fps, finish_motion
from retarget.skeletons import resolve_skeleton

POSITION_CHANNELS: dict[str, int] = {"Xposition": 0, "Yposition": 1, "Zposition": 2}
ROTATION_CHANNELS: dict[str, str] = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}
_CHANNEL_NAMES = {name.lower(): name for name in (*POSITION_CHANNELS, *ROTATION_CHANNELS)}
_TOKEN = re.compile(r"[{}]|[^\s{}]+")
#: Joint coordinates beyond this (file units: 100 km in cm) are rejected as corrupt.
MAX_COORDINATE = 1e7


@dataclass(frozen=True)
class BvhJoint:
    """One joint of a BVH hierarchy.

    Attributes:
        name: joint name (End Sites: ``<parent>_End``).
        parent: index of the parent joint, -1 for a root. Parents come before children.
        offset: (3,) translation from the parent's origin in the parent's frame, file unit.
        channels: channel names in file order (``Xposition`` ... ``Zrotation``); empty for End Sites.
        end_site: True for an End Site.
    """

    name: str
    parent: int
    offset: tuple[float, float, float]
    channels: tuple[str, ...] = ()
    end_site: bool = False

    @property
    def rotation_order(self) -> str:
        """The rotation axes in channel order, e.g. ``"ZXY"`` (empty without rotation channels)."""
        return "".join(ROTATION_CHANNELS[c] for c in self.channels if c in ROTATION_CHANNELS)


@dataclass(frozen=True)
class BvhClip:
    """A BVH file's content: the hierarchy and the channel values.

    Attributes:
        joints: the hierarchy, parents before children (End Sites included).
        frame_time: seconds per frame.
        motion: (N, C) channel values, in the order of the joints and of their channels.
    """

    joints: tuple[BvhJoint, ...]
    frame_time: float
    motion: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def names(self) -> list[str]:
        """Names of the real joints (End Sites excluded)."""
        return [j.name for j in self.joints if not j.end_site]

    def index(self, name: str) -> int:
        """Index of the real joint (not End Site) called ``name``."""
        for i, joint in enumerate(self.joints):
            if joint.name == name and not joint.end_site:
                return i
        raise KeyError(name)

    def channel_starts(self) -> np.ndarray:
        """(J,) index of each joint's first channel in a motion row."""
        counts = np.array([len(j.channels) for j in self.joints], dtype=int)
        return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)


# --- parsing ------------------------------------------------------------------------------------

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
    channels = [j.channels for j in joints]
    frames, frame_time, motion = _parse_motion(lines, motion_line, sum(len(c) for c in channels), src)
    return BvhClip(joints, frame_time, motion)


def parse_hierarchy(lines: Sequence[str], src: str | None = None) -> tuple[tuple[BvhJoint, ...], int]:
    """The HIERARCHY section of a BVH file's lines: the joints and the (1-based) line of ``MOTION``.

    Only the lines up to the one with the ``MOTION`` token are looked at (a reader that streams
    the file may pass just those). Raises :class:`InputError` as :func:`parse_bvh` does.
    """
    toks = _Tokens(lines, src)
    first, line = toks.next()
    if first != "HIERARCHY":
        raise InputError(src, f"line {line}", f"not a BVH file: expected 'HIERARCHY', found {first!r}")

    names: list[str] = []
    parents: list[int] = []
    offsets: list[tuple[float, float, float] | None] = []
    channels: list[tuple[str, ...]] = []
    ends: list[bool] = []
    stack: list[int] = []
    seen: set[str] = set()

    def read_name(line_no: int) -> str:
        parts = []
        while True:
            tok, tline = toks.peek()
            if tok == "{" or tline != line_no:
                break
            parts.append(tok)
            toks.pos += 1
        if not parts:
            raise InputError(src, f"line {line_no}", "joint without a name")
        return " ".join(parts)

    motion_line = None
    while True:
        tok, line = toks.next()
        if tok in ("ROOT", "JOINT"):
            if (tok == "ROOT") != (not stack):
                where = "inside a joint" if stack else "outside any ROOT"
                raise InputError(src, f"line {line}", f"{tok} {where}")
            name = read_name(line)
            if name in seen:
                raise InputError(src, f"line {line}", f"duplicate joint name {name!r}")
            seen.add(name)
            toks.expect("{")
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            offsets.append(None)
            channels.append(())
            ends.append(False)
            stack.append(len(names) - 1)
        elif tok == "End" and stack:
            toks.expect("Site")
            toks.expect("{")
            toks.expect("OFFSET")
            off = (toks.number("OFFSET"), toks.number("OFFSET"), toks.number("OFFSET"))
            toks.expect("}")
            names.append(f"{names[stack[-1]]}_End")
            parents.append(stack[-1])
            offsets.append(off)
            channels.append(())
            ends.append(True)
        elif tok == "OFFSET" and stack:
            if offsets[stack[-1]] is not None:
                raise InputError(src, f"line {line}", f"second OFFSET for joint {names[stack[-1]]!r}")
            offsets[stack[-1]] = (toks.number("OFFSET"), toks.number("OFFSET"), toks.number("OFFSET"))
        elif tok == "CHANNELS" and stack:
            if channels[stack[-1]]:
                raise InputError(src, f"line {line}", f"second CHANNELS for joint {names[stack[-1]]!r}")
            count_tok, cline = toks.next()
            if not count_tok.isdigit() or not 0 <= int(count_tok) <= 64:
                raise InputError(src, f"line {cline}", f"CHANNELS count {count_tok!r} is not a small integer")
            chans = []
            for _ in range(int(count_tok)):
                ch, chline = toks.next()
                canonical = _CHANNEL_NAMES.get(ch.lower())
                if canonical is None:
                    raise InputError(src, f"line {chline}", f"unknown channel {ch!r} (CHANNELS {count_tok} declared)")
                chans.append(canonical)
            channels[stack[-1]] = tuple(chans)
        elif tok == "}" and stack:
            j = stack.pop()
            if offsets[j] is None:
                raise InputError(src, f"line {line}", f"joint {names[j]!r} has no OFFSET")
        elif tok == "MOTION" and not stack and names:
            motion_line = line
            break
        else:
            where = f"inside joint {names[stack[-1]]!r}" if stack else "in the HIERARCHY"
            raise InputError(src, f"line {line}", f"unexpected {tok!r} {where}")

    joints = tuple(
        BvhJoint(n, p, o, c, e)  # type: ignore[arg-type]
        for n, p, o, c, e in zip(names, parents, offsets, channels, ends, strict=True)
    )
    return joints, motion_line


_FRAMES = re.compile(r"^\s*Frames\s*:\s*(\S+)\s*$", re.IGNORECASE)
_FRAME_TIME = re.compile(r"^\s*Frame\s+Time\s*:\s*(\S+)\s*$", re.IGNORECASE)


def _parse_motion(lines: Sequence[str], motion_line: int, n_channels: int, src: str | None):
    """Parse the MOTION section after line ``motion_line`` (1-based). Returns (N, frame_time, (N, C))."""
    body = [(i + 1, line) for i, line in enumerate(lines[motion_line:], start=motion_line) if line.strip()]
    if len(body) < 2:
        raise InputError(src, f"line {len(lines)}", "file ends before 'Frames:' and 'Frame Time:' (truncated?)")
    (fl, ftext), (tl, ttext) = body[0], body[1]
    n_frames, frame_time = motion_header(fl, ftext, tl, ttext, motion_line, n_channels, src)
    data = body[2:]
    if len(data) < n_frames:
        last = data[-1][0] if data else tl
        raise InputError(src, f"line {last}", f"truncated: 'Frames: {n_frames}' but only {len(data)} frame lines")
    if len(data) > n_frames:
        raise InputError(src, f"line {data[n_frames][0]}",
                         f"'Frames: {n_frames}' but the file has {len(data)} frame lines")
    values = _fast_values(data, n_frames, n_channels)
    if values is None:
        values = _checked_values(data, n_frames, n_channels, src)
    finite = np.isfinite(values).all(axis=1)
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        raise InputError(src, f"line {data[k][0]}", f"frame {k} has a non-finite value")
    return n_frames, frame_time, values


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
        raise InputError(src, f"line {tl}", f"frame time must be a positive number of seconds, got {m.group(1)}")
    if n_frames == 0:
        raise InputError(src, f"line {fl}", "the clip has zero frames")
    if n_channels == 0:
        raise InputError(src, f"line {motion_line}", "the hierarchy has no channels")
    return n_frames, frame_time


def _fast_values(data: Sequence[tuple[int, str]], n_frames: int, n_channels: int) -> np.ndarray | None:
    """(N, C) frame values parsed in one C call, or None when any line is not plain numbers with the
    right count (then :func:`_checked_values` parses them again and names the faulty line)."""
    try:
        values = np.loadtxt(io.StringIO("\n".join(line for _, line in data)), dtype=float, comments=None, ndmin=2)
    except ValueError:
        return None
    return values if values.shape == (n_frames, n_channels) else None


def _checked_values(data: Sequence[tuple[int, str]], n_frames: int, n_channels: int, src: str | None,
                    first_frame: int = 0) -> np.ndarray:
    """(N, C) frame values parsed token by token, raising InputError at the first faulty line
    (``first_frame``: the frame number of ``data[0]``, for the message)."""
    rows = [line.split() for _, line in data]
    counts = np.fromiter((len(r) for r in rows), dtype=int, count=len(rows))
    wrong = np.flatnonzero(counts != n_channels)
    if wrong.size:
        k = int(wrong[0])
        raise InputError(src, f"line {data[k][0]}",
                         f"frame {first_frame + k} has {counts[k]} values, the hierarchy has {n_channels} channels")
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


def read_bvh(path: str | Path) -> BvhClip:
    """Read and parse a BVH file (see :func:`parse_bvh`)."""
    return parse_bvh(_read_text(path), path)


def _read_text(path: str | Path) -> str:
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(path, None, f"cannot read: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputError(path, f"line {line}", "not UTF-8 text (binary or corrupt file?)") from None


# --- kinematics ---------------------------------------------------------------------------------

def local_poses(clip: BvhClip) -> tuple[np.ndarray, np.ndarray]:
    """Every joint's pose in its parent's frame, over all frames.

    Returns:
        translations (N, J, 3) in the file unit (position channels replace the offset), and
        rotations (N, J, 3, 3).
    """
    n = clip.n_frames
    nj = len(clip.joints)
    trans = np.empty((n, nj, 3))
    rots = np.empty((n, nj, 3, 3))
    starts = clip.channel_starts()
    groups: dict[str, list[tuple[int, list[int]]]] = {}  # rotation order -> (joint, motion columns)
    for j, joint in enumerate(clip.joints):
        trans[:, j] = joint.offset
        angle_cols = []
        for c, ch in enumerate(joint.channels):
            if ch in POSITION_CHANNELS:
                trans[:, j, POSITION_CHANNELS[ch]] = clip.motion[:, starts[j] + c]
            else:
                angle_cols.append(int(starts[j] + c))
        groups.setdefault(joint.rotation_order, []).append((j, angle_cols))
    for order, members in groups.items():
        # one vectorised product per rotation order, over all its joints and frames
        joints = [j for j, _ in members]
        angles = np.stack([clip.motion[:, cols] for _, cols in members], axis=1)  # (N, G, len(order))
        mats = _euler_matrices(order, angles.reshape(n * len(members), len(order)))
        rots[:, joints] = mats.reshape(n, len(members), 3, 3)
    return trans, rots


def _axis_matrices(axis: str, degrees: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations about the X, Y or Z axis by ``degrees`` (M,)."""
    a = np.radians(degrees)
    with np.errstate(invalid="ignore", over="ignore"):  # absurd angles give NaN, caught by the caller
        c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    i = "XYZ".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    out[:, i, i] = 1.0
    out[:, j, j] = c
    out[:, k, k] = c
    out[:, j, k] = -s
    out[:, k, j] = s
    return out


def _euler_matrices(axes: str, degrees: np.ndarray) -> np.ndarray:
    """(M, 3, 3) products of intrinsic rotations about ``axes`` by ``degrees`` (M, len(axes)):
    ``R = R_axes[0] @ R_axes[1] @ ...`` (the BVH channel order).

    Right-multiplying by a rotation about axis i mixes only columns j, k (``c A_j + s A_k``,
    ``c A_k - s A_j``), so each further factor costs four products instead of a 3x3 matrix
    product (the same sums as the product: the skipped terms are exact zeros).
    """
    out = _axis_matrices(axes[0], degrees[:, 0]) if axes else np.broadcast_to(np.eye(3), (degrees.shape[0], 3, 3)).copy()
    rad = np.radians(degrees)
    with np.errstate(invalid="ignore", over="ignore"):
        cos, sin = np.cos(rad), np.sin(rad)
    for col, axis in enumerate(axes[1:], start=1):
        i = "XYZ".index(axis)
        j, k = (i + 1) % 3, (i + 2) % 3
        c, s = cos[:, col, None], sin[:, col, None]
        a_j, a_k = out[:, :, j].copy(), out[:, :, k]
        with np.errstate(invalid="ignore", over="ignore"):
            out[:, :, j] = a_j * c + a_k * s
            out[:, :, k] = a_j * -s + a_k * c
    return out


def forward_kinematics(clip: BvhClip) -> tuple[np.ndarray, np.ndarray]:
    """Global pose of every joint frame over all frames (file axes and unit).

    Returns:
        positions (N, J, 3): each joint's origin; rotations (N, J, 3, 3): each joint frame's
        orientation in the file world (End Sites take their parent's).

    Joint by joint on contiguous (N, ...) arrays: a constant offset is applied as three column
    products, each rotation channel as a rotation of two columns of the parent's frame (the
    intrinsic product R_parent R_1 R_2 R_3 without building R_1 R_2 R_3), a joint without rotation
    channels takes its parent's frame. Equal to composing :func:`local_poses` to rounding.
    """
    n = clip.n_frames
    motion = clip.motion
    starts = clip.channel_starts()
    positions: list[np.ndarray] = []
    rotations: list[np.ndarray] = []
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))
    with np.errstate(invalid="ignore", over="ignore"):  # absurd values give NaN, caught by the caller
        for j, joint in enumerate(clip.joints):
            offset = np.asarray(joint.offset, dtype=float)
            moved = {POSITION_CHANNELS[ch]: int(starts[j] + c) for c, ch in enumerate(joint.channels)
                     if ch in POSITION_CHANNELS}
            turns = [(ROTATION_CHANNELS[ch], int(starts[j] + c)) for c, ch in enumerate(joint.channels)
                     if ch in ROTATION_CHANNELS]
            p = joint.parent
            r_parent = eye if p < 0 else rotations[p]
            if moved:
                t = np.tile(offset, (n, 1))
                for axis, col in moved.items():
                    t[:, axis] = motion[:, col]
                pos = t.copy() if p < 0 else positions[p] + (r_parent @ t[:, :, None])[..., 0]
            elif p < 0:
                pos = np.tile(offset, (n, 1))
            else:
                pos = positions[p].copy()
                for c in range(3):
                    if offset[c] != 0.0:
                        pos += r_parent[:, :, c] * offset[c]
            if turns:
                rot = np.array(r_parent, dtype=float, copy=True)
                for axis, col in turns:
                    i = "XYZ".index(axis)
                    a, b = (i + 1) % 3, (i + 2) % 3
                    angle = np.radians(motion[:, col])
                    cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
                    col_a, col_b = rot[:, :, a].copy(), rot[:, :, b]
                    rot[:, :, a] = col_a * cos + col_b * sin
                    rot[:, :, b] = col_a * -sin + col_b * cos
            else:
                rot = r_parent
            positions.append(pos)
            rotations.append(rot)
    return np.stack(positions, axis=1), np.stack(rotations, axis=1)


# --- loading ------------------------------------------------------------------------------------

def load_bvh(
    path: str | Path, *, unit: str | float | None = None, up: str | None = None,
    mapping: str | Path | Mapping[str, str] | None = None, convention: str | None = None,
    fps: float | None = None,
) -> HumanMotion:
    """Load a BVH file as a normalised :class:`HumanMotion` (z up, metres, ground z = 0, facing +x).

    Args:
        path: the file.
        unit: length unit override (``"m"``, ``"cm"``, ``"mm"``, ``"inch"``, ``"cmu"`` or metres
            per unit); guessed from the body height when ``None``.
        up: ``"y"`` or ``"z"``; guessed from the body when ``None``.
        mapping: a mapping file (or dict) ``{canonical_segment: joint_name}``; else the naming
            convention is recognised from the joint names.
        convention: force a naming convention (see :mod:`retarget.skeletons`).
        fps: override the frame rate given by ``Frame Time``.

    Segment orientations are the BVH joint frames in the world.
    """
    clip = read_bvh(path)
    return motion_from_clip(clip, str(path), unit=unit, up=up, mapping=mapping, convention=convention, fps=fps)


def motion_from_clip(
    clip: BvhClip, source: str = "<memory>", *, unit: str | float | None = None, up: str | None = None,
    mapping: str | Path | Mapping[str, str] | None = None, convention: str | None = None,
    fps: float | None = None,
) -> HumanMotion:
    """A parsed clip as a normalised :class:`HumanMotion` (see :func:`load_bvh`)."""
    match = resolve_skeleton(clip.names, source, mapping=mapping, convention=convention)
    with np.errstate(invalid="ignore", over="ignore"):
        pos, rot = forward_kinematics(clip)
    segments = tuple(match.mapping)
    idx = [clip.index(match.mapping[s]) for s in segments]
    n = clip.n_frames
    with np.errstate(invalid="ignore"):
        bad = ~(np.isfinite(rot).all(axis=(1, 2, 3)) & (np.abs(pos) < MAX_COORDINATE).all(axis=(1, 2)))
    if bad.any():
        raise InputError(source, f"frame {int(np.flatnonzero(bad)[0])}", "joint coordinates out of range (corrupt values?)")
    quats = _matrix_quats(rot[:, idx].reshape(-1, 3, 3)).reshape(n, len(idx), 4)
    head_top = None
    if "head" in match.mapping:
        end = _first_end_site(clip, clip.index(match.mapping["head"]))
        if end is not None:
            head_top = pos[:, end]
    rate = snap_fps(clip.fps)
    info = {
        "convention": match.convention, "variant": match.variant, "mapping": dict(match.mapping),
        "convention_score": round(match.score, 3),
        "joints": len(clip.names), "frame_time": clip.frame_time,
    }
    if fps is not None:
        rate = check_fps(fps)
        info["fps_overridden"] = True
    raw = RawCapture(rate, segments, pos[:, idx], quats, np.ones((n, len(idx)), dtype=bool), head_top, info)
    return finish_motion(raw, source, fmt="bvh", unit=unit, up=up)


def _matrix_quats(r: np.ndarray) -> np.ndarray:
    """Quaternions (M, 4) x, y, z, w of rotation matrices (M, 3, 3), as scipy's
    ``Rotation.from_matrix(r).as_quat()`` gives them (the largest of |x|, |y|, |z|, |w| chosen by
    the largest of the diagonal and the trace, and positive), without its per-call checks: 5x
    faster on the orthonormal matrices forward kinematics makes. Equal to scipy's to rounding."""
    m00, m11, m22 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    trace = m00 + m11 + m22
    choice = np.argmax(np.stack([m00, m11, m22, trace], axis=-1), axis=-1)
    q = np.empty((r.shape[0], 4))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        sel = choice == i
        rs = r[sel]
        q[sel, i] = 1.0 - trace[sel] + 2.0 * rs[:, i, i]
        q[sel, j] = rs[:, j, i] + rs[:, i, j]
        q[sel, k] = rs[:, k, i] + rs[:, i, k]
        q[sel, 3] = rs[:, k, j] - rs[:, j, k]
    sel = choice == 3
    rs = r[sel]
    q[sel, 0] = rs[:, 2, 1] - rs[:, 1, 2]
    q[sel, 1] = rs[:, 0, 2] - rs[:, 2, 0]
    q[sel, 2] = rs[:, 1, 0] - rs[:, 0, 1]
    q[sel, 3] = 1.0 + trace[sel]
    with np.errstate(invalid="ignore", divide="ignore"):
        return q / np.linalg.norm(q, axis=-1, keepdims=True)


def snap_fps(fps: float, tolerance: float = 1e-4) -> float:
    """The integer rate a rounded ``Frame Time`` stands for (0.0333333 s -> 30 fps), else ``fps``.

    BVH writers print the frame time with a few digits, so 1 / frame_time is a hair off the true
    rate; a rate within ``tolerance`` (relative) of an integer is taken to be that integer.
    """
    nearest = round(fps)
    return float(nearest) if nearest > 0 and abs(fps - nearest) <= tolerance * fps else float(fps)


def _first_end_site(clip: BvhClip, joint: int) -> int | None:
    """Index of the first End Site below ``joint`` (depth first), or ``None``."""
    frontier = [joint]
    while frontier:
        j = frontier.pop(0)
        children = [i for i, c in enumerate(clip.joints) if c.parent == j]
        for c in children:
            if clip.joints[c].end_site:
                return c
        frontier.extend(children)
    return None


# --- building and re-encoding -------------------------------------------------------------------

def clip_from_poses(
    joints: Sequence[BvhJoint], translations: np.ndarray, rotations: np.ndarray, frame_time: float,
) -> BvhClip:
    """Encode local poses as channel values for the given hierarchy.

    Args:
        joints: the hierarchy (names, parents, offsets, channels). A joint without position channels
            must have its translation equal to its offset (it is not checked). A joint with rotation
            channels needs exactly three, about three different axes.
        translations: (N, J, 3) local translations (file unit).
        rotations: (N, J, 3, 3) local rotation matrices, or (N, J, 4) quaternions x, y, z, w.
        frame_time: seconds per frame.

    Raises:
        ValueError: a joint has 1, 2 or more than 3 rotation channels but a general rotation.
    """
    translations = np.asarray(translations, dtype=float)
    rotations = np.asarray(rotations, dtype=float)
    n = translations.shape[0]
    cols: list[np.ndarray] = []
    for j, joint in enumerate(joints):
        order = joint.rotation_order
        euler = None
        if order:
            if len(order) != 3 or len(set(order)) != 3:
                raise ValueError(f"joint {joint.name!r}: cannot encode a rotation in channels {order!r}")
            r = rotations[:, j]
            rot = Rotation.from_quat(r) if r.shape[-1] == 4 else Rotation.from_matrix(r)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # gimbal lock: angles still exact
                euler = rot.as_euler(order, degrees=True).reshape(n, 3)
        k = 0
        for ch in joint.channels:
            if ch in POSITION_CHANNELS:
                cols.append(translations[:, j, POSITION_CHANNELS[ch]])
            else:
                cols.append(euler[:, k])  # type: ignore[index]
                k += 1
    motion = np.stack(cols, axis=1) if cols else np.zeros((n, 0))
    return BvhClip(tuple(joints), float(frame_time), motion)


def rename_joints(clip: BvhClip, names: Mapping[str, str]) -> BvhClip:
    """A copy with joints renamed (``{old: new}``; unnamed joints keep their names, End Sites follow
    their parent)."""
    out = []
    for joint in clip.joints:
        if joint.end_site:
            parent_name = out[joint.parent].name
            out.append(replace(joint, name=f"{parent_name}_End"))
        else:
            out.append(replace(joint, name=names.get(joint.name, joint.name)))
    new_names = [j.name for j in out if not j.end_site]
    if len(set(new_names)) != len(new_names):
        raise ValueError("renaming makes two joints share a name")
    return BvhClip(tuple(out), clip.frame_time, clip.motion.copy())


def scale_clip(clip: BvhClip, factor: float) -> BvhClip:
    """A copy with every length (offsets and position channels) multiplied by ``factor``."""
    joints = tuple(replace(j, offset=tuple(float(v) * factor for v in j.offset)) for j in clip.joints)
    motion = clip.motion.copy()
    starts = clip.channel_starts()
    for j, joint in enumerate(clip.joints):
        for c, ch in enumerate(joint.channels):
            if ch in POSITION_CHANNELS:
                motion[:, starts[j] + c] *= factor
    return BvhClip(joints, clip.frame_time, motion)


def rotate_world(clip: BvhClip, matrix: np.ndarray) -> BvhClip:
    """A copy expressed in a rotated world: global positions become ``matrix @ p``.

    Only the roots change (their translation and rotation are pre-multiplied), so every joint frame
    keeps its local axes and the joint orientations become ``matrix @ R``. Roots need three position
    channels or none.
    """
    m = np.asarray(matrix, dtype=float)
    trans, rots = local_poses(clip)
    joints = list(clip.joints)
    for j, joint in enumerate(clip.joints):
        if joint.parent >= 0:
            continue
        trans[:, j] = trans[:, j] @ m.T
        rots[:, j] = m @ rots[:, j]
        joints[j] = replace(joint, offset=tuple(float(v) for v in m @ np.asarray(joint.offset)))
        n_pos = sum(ch in POSITION_CHANNELS for ch in joint.channels)
        if n_pos not in (0, 3):
            raise ValueError(f"root {joint.name!r} has {n_pos} position channels; cannot rotate the world")
        if joint.rotation_order == "" and not np.allclose(m, np.eye(3)):
            raise ValueError(f"root {joint.name!r} has no rotation channels; cannot rotate the world")
    return clip_from_poses(joints, trans, rots, clip.frame_time)


def set_rotation_order(clip: BvhClip, order: str, position_first: bool = True) -> BvhClip:
    """A copy whose rotating joints use the rotation channel order ``order`` (e.g. ``"XYZ"``),
    with the rotation values converted so the motion is unchanged."""
    order = order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"rotation order must be a permutation of XYZ, got {order!r}")
    trans, rots = local_poses(clip)
    joints = []
    for joint in clip.joints:
        if not joint.rotation_order:
            joints.append(joint)
            continue
        pos = [c for c in joint.channels if c in POSITION_CHANNELS]
        rot = [f"{a}rotation" for a in order]
        joints.append(replace(joint, channels=tuple(pos + rot if position_first else rot + pos)))
    return clip_from_poses(joints, trans, rots, clip.frame_time)


def reencode(
    clip: BvhClip, *, names: Mapping[str, str] | None = None, rotation_order: str | None = None,
    scale: float = 1.0, world: np.ndarray | None = None,
) -> BvhClip:
    """Rename, rescale, rotate the world and change the rotation order, in that order."""
    out = rename_joints(clip, names) if names else clip
    if scale != 1.0:
        out = scale_clip(out, scale)
    if world is not None:
        out = rotate_world(out, world)
    if rotation_order is not None:
        out = set_rotation_order(out, rotation_order)
    return out


# --- writing ------------------------------------------------------------------------------------

def format_bvh(clip: BvhClip, precision: int = 12) -> str:
    """BVH text for a clip (tab indentation, LF line ends, ``precision`` significant digits)."""
    fmt = f"{{:.{precision}g}}"
    children: dict[int, list[int]] = {}
    for j, joint in enumerate(clip.joints):
        children.setdefault(joint.parent, []).append(j)
    out = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        joint = clip.joints[j]
        pad = "\t" * depth
        off = " ".join(fmt.format(v) for v in joint.offset)
        if joint.end_site:
            out.extend([f"{pad}End Site", f"{pad}{{", f"{pad}\tOFFSET {off}", f"{pad}}}"])
            return
        out.append(f"{pad}{'ROOT' if joint.parent < 0 else 'JOINT'} {joint.name}")
        out.append(f"{pad}{{")
        out.append(f"{pad}\tOFFSET {off}")
        out.append(f"{pad}\tCHANNELS {len(joint.channels)}" + "".join(f" {c}" for c in joint.channels))
        for c in children.get(j, []):
            emit(c, depth + 1)
        out.append(f"{pad}}}")

    for root in children.get(-1, []):
        emit(root, 0)
    out.append("MOTION")
    out.append(f"Frames: {clip.n_frames}")
    out.append(f"Frame Time: {clip.frame_time:.10g}")
    for row in clip.motion:
        out.append(" ".join(fmt.format(v) for v in row))
    return "\n".join(out) + "\n"


def write_bvh(path: str | Path, clip: BvhClip, precision: int = 12) -> Path:
    """Write a clip to ``path`` atomically (a temporary file in the same folder, then
    ``os.replace``). Returns the path."""
    path = Path(path)
    text = format_bvh(clip, precision)
    return atomic_write_text(path, text)
