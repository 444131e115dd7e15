"""BVH files of any length in bounded memory: :func:`open_bvh` and :func:`write_looped_bvh`.

:func:`open_bvh` reads a BVH file once, chunk by chunk (parse, forward kinematics), keeping only
what the normalisation of :func:`retarget.readers.common.finish_motion` needs: the canonical
segments' poses in the file's axes go to a temporary spool file, the whole-clip statistics (up
axis, body height for the unit, the ground, the stature) are accumulated or spooled per frame and
evaluated exactly (:func:`retarget.files.spooled_percentile`). :meth:`BvhStream.chunks` then
yields the normalised :class:`~retarget.motion.HumanMotion` in chunks of ``chunk`` frames. The
frames are bitwise those of :func:`retarget.readers.bvh.load_bvh` (the same element-wise
arithmetic, chunk by chunk), and so is ``info`` (tests/test_long_conversion.py checks every real
clip); so are the error messages of malformed files, with the same precedence (frame count, value
count, bad number, non-finite value, skeleton, coordinates out of range).

Memory: O(chunk) plus a few bytes a frame on disk (about 1.2 kB a frame of spool, deleted on
:meth:`BvhStream.close` or garbage collection).
"""

from __future__ import annotations

import codecs
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from retarget.errors import InputError, RetargetError
from retarget.files import AtomicFile, SpooledArray, spooled_median, spooled_percentile
from retarget.motion import CANONICAL_SEGMENTS, HumanMotion
from retarget.readers import common
from retarget.readers.bvh import (
    _TOKEN,
    MAX_COORDINATE,
    BvhClip,
    _checked_values,
    _fast_values,
    _first_end_site,
    _matrix_quats,
    forward_kinematics,
    motion_header,
    parse_hierarchy,
    snap_fps,
)
from retarget.skeletons import resolve_skeleton

#: Frames per chunk of :func:`open_bvh` (as :data:`retarget.conversion.options.CHUNK_FRAMES`).
CHUNK_FRAMES = 8192
_BLOCK = 1 << 20


def _check_utf8(path: str | Path) -> None:
    """InputError as :func:`retarget.readers.bvh._read_text` raises it: unreadable or not UTF-8."""
    decoder = codecs.getincrementaldecoder("utf-8")()
    done = 0
    try:
        with open(path, "rb") as fh:
            while True:
                block = fh.read(_BLOCK)
                try:
                    decoder.decode(block, final=not block)
                except UnicodeDecodeError as exc:
                    # exc.object: the bytes the decoder held back from the previous block, then this one
                    at = done - (len(exc.object) - len(block)) + exc.start
                    fh.seek(0)
                    line = fh.read(at).count(b"\n") + 1
                    raise InputError(path, f"line {line}",
                                     "not UTF-8 text (binary or corrupt file?)") from None
                if not block:
                    return
                done += len(block)
    except OSError as exc:
        raise InputError(path, None, f"cannot read: {exc.strerror or exc}") from None


def _lines(path: str | Path) -> Iterator[str]:
    """The file's lines as ``str.splitlines`` gives them on the whole decoded text (BOM dropped),
    read block by block."""
    decoder = codecs.getincrementaldecoder("utf-8-sig")()
    carry = ""
    with open(path, "rb") as fh:
        while True:
            block = fh.read(_BLOCK)
            text = carry + decoder.decode(block, final=not block)
            if not block:
                yield from text.splitlines()
                return
            pieces = text.splitlines(keepends=True)
            # the last piece may go on in the next block (no line end yet, or a CR before an LF)
            carry = pieces.pop() if pieces else ""
            for piece in pieces:
                yield piece.splitlines()[0]


class BvhStream:
    """A BVH file normalised like :func:`retarget.readers.bvh.load_bvh`, read in chunks.

    Attributes:
        source: the file.
        fps: frames per second.
        segments: canonical segments, S of them.
        n_frames: N.
        info: as ``load_bvh(path).info``.
        chunk: frames per chunk of :meth:`chunks`.
    """

    def __init__(self, source: str, fps: float, segments: tuple[str, ...], n_frames: int, info: dict,
                 chunk: int, spool: dict[str, SpooledArray], transform: dict):
        self.source, self.fps, self.segments, self.n_frames, self.info = source, fps, segments, n_frames, info
        self.chunk = chunk
        self._spool = spool
        self._t = transform

    def __enter__(self) -> BvhStream:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Delete the spool."""
        for s in self._spool.values():
            s.close()

    def _final(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Frames [a, b): positions (M, S, 3), orientations (M, S, 4), head top (M, 3) or None, in
        the project's world frame (the arithmetic of finish_motion, element by element)."""
        t = self._t
        pos = self._spool["pos"].read(a, b) @ t["rot"].T
        quat = common.quat_multiply(common.matrix_to_quat(t["rot"]), self._spool["quat"].read(a, b))
        top = self._spool["top"].read(a, b) @ t["rot"].T if "top" in self._spool else None
        pos = pos * t["scale"]
        if top is not None:
            top = top * t["scale"]
        pos[..., 2] -= t["ground"]
        if top is not None:
            top[:, 2] -= t["ground"]
        pos = pos @ t["rz"].T
        quat = common.quat_multiply(common.yaw_quat(-t["yaw"]), quat)
        if top is not None:
            top = top @ t["rz"].T
        pos -= t["shift"]
        return pos, quat, top

    def chunks(self, start: int = 0) -> Iterator[tuple[int, HumanMotion]]:
        """(first frame, HumanMotion of frames [first, first + chunk)) from frame ``start`` on."""
        for a in range(start, self.n_frames, self.chunk):
            b = min(a + self.chunk, self.n_frames)
            pos, quat, _ = self._final(a, b)
            yield a, HumanMotion(self.fps, self.segments, pos, quat, np.ones((b - a, len(self.segments)), dtype=bool),
                                 self.source, self.info)

    def frames(self, a: int, b: int) -> HumanMotion:
        """Frames [a, b) as a HumanMotion."""
        b = min(b, self.n_frames)
        pos, quat, _ = self._final(a, b)
        return HumanMotion(self.fps, self.segments, pos, quat, np.ones((b - a, len(self.segments)), dtype=bool),
                           self.source, self.info)

    def load(self) -> HumanMotion:
        """The whole clip in memory (what ``load_bvh`` returns)."""
        return self.frames(0, self.n_frames)


def open_bvh(
    path: str | Path, *, unit: str | float | None = None, up: str | None = None,
    mapping: str | Path | Mapping[str, str] | None = None, convention: str | None = None,
    fps: float | None = None, chunk: int = CHUNK_FRAMES,
) -> BvhStream:
    """Open a BVH file for chunked reading (arguments as :func:`retarget.readers.bvh.load_bvh`).

    Raises:
        InputError: as ``load_bvh`` does, with the same messages.
    """
    src = str(path)
    chunk = max(int(chunk), 2)
    _check_utf8(path)
    lines = _lines(path)
    header: list[str] = []
    for line in lines:
        header.append(line)
        if "MOTION" in _TOKEN.findall(line):
            break
    joints, motion_line = parse_hierarchy(header, src)
    n_channels = sum(len(j.channels) for j in joints)
    names = [j.name for j in joints if not j.end_site]
    head: list[tuple[int, str]] = []
    number = motion_line
    for line in lines:
        number += 1
        if line.strip():
            head.append((number, line))
            if len(head) == 2:
                break
    if len(head) < 2:
        raise InputError(src, f"line {number}", "file ends before 'Frames:' and 'Frame Time:' (truncated?)")
    (fl, ftext), (tl, ttext) = head
    n_frames, frame_time = motion_header(fl, ftext, tl, ttext, motion_line, n_channels, src)
    try:
        match = resolve_skeleton(names, src, mapping=mapping, convention=convention)
        skeleton_error = None
    except RetargetError as exc:
        match, skeleton_error = None, exc
    reader = _Pass1(joints, frame_time, n_channels, match, src)
    data: list[tuple[int, str]] = []
    count, last_line, extra_line = 0, tl, None
    for line in lines:
        number += 1
        if not line.strip():
            continue
        if count == n_frames and extra_line is None:
            extra_line = number
        count += 1
        last_line = number
        if count <= n_frames:
            data.append((number, line))
            if len(data) == chunk + 2:
                # (two frames held back: a one-frame batch of forward kinematics rounds differently)
                reader.add(data[:chunk])
                data = data[chunk:]
    if data:
        reader.add(data)
    if count < n_frames:
        raise InputError(src, f"line {last_line if count else tl}",
                         f"truncated: 'Frames: {n_frames}' but only {count} frame lines")
    if count > n_frames:
        raise InputError(src, f"line {extra_line}", f"'Frames: {n_frames}' but the file has {count} frame lines")
    for err in (reader.count_error, reader.number_error, reader.finite_error, skeleton_error, reader.coord_error):
        if err is not None:
            reader.close()
            raise err
    return reader.finish(src, unit, up, fps, chunk)


class _Pass1:
    """The one pass over the frames: parse, forward kinematics, spool, source-axes statistics."""

    def __init__(self, joints, frame_time, n_channels, match, src):
        self.joints, self.frame_time, self.n_channels, self.match, self.src = joints, frame_time, n_channels, match, src
        self.count_error = self.number_error = self.finite_error = self.coord_error = None
        self.n = 0
        self.spool: dict[str, SpooledArray] = {}
        self.up_sum = np.zeros(3)
        self.heights = {"y": SpooledArray(), "z": SpooledArray()}
        self.first: dict[str, np.ndarray] | None = None
        if match is not None:
            clip = BvhClip(joints, frame_time, np.zeros((0, n_channels)))
            seg = tuple(match.mapping)
            self.segments = tuple(s for s in CANONICAL_SEGMENTS if s in seg)
            self.idx = [clip.index(match.mapping[s]) for s in self.segments]
            self.end = _first_end_site(clip, clip.index(match.mapping["head"])) if "head" in match.mapping else None

    def close(self) -> None:
        for s in [*self.spool.values(), *self.heights.values()]:
            s.close()

    def add(self, data: list[tuple[int, str]]) -> None:
        k0 = self.n
        self.n += len(data)
        if self.count_error is None:
            counts = [len(line.split()) for _, line in data]
            wrong = [k for k, c in enumerate(counts) if c != self.n_channels]
            if wrong:
                k = wrong[0]
                self.count_error = InputError(self.src, f"line {data[k][0]}",
                                              f"frame {k0 + k} has {counts[k]} values, the hierarchy has {self.n_channels} channels")
        if self.count_error is not None or self.number_error is not None:
            return
        values = _fast_values(data, len(data), self.n_channels)
        if values is None:
            try:
                values = _checked_values(data, len(data), self.n_channels, self.src, first_frame=k0)
            except InputError as exc:
                self.number_error = exc
                return
        if self.finite_error is not None:
            return
        finite = np.isfinite(values).all(axis=1)
        if not finite.all():
            k = int(np.flatnonzero(~finite)[0])
            self.finite_error = InputError(self.src, f"line {data[k][0]}", f"frame {k0 + k} has a non-finite value")
            return
        if self.match is None or self.coord_error is not None:
            return
        clip = BvhClip(self.joints, self.frame_time, values)
        with np.errstate(invalid="ignore", over="ignore"):
            pos, rot = forward_kinematics(clip)
        with np.errstate(invalid="ignore"):
            bad = ~(np.isfinite(rot).all(axis=(1, 2, 3)) & (np.abs(pos) < MAX_COORDINATE).all(axis=(1, 2)))
        if bad.any():
            self.coord_error = InputError(self.src, f"frame {k0 + int(np.flatnonzero(bad)[0])}",
                                          "joint coordinates out of range (corrupt values?)")
            return
        n, s = len(data), len(self.idx)
        p = np.asarray(pos[:, self.idx], dtype=float)
        q = common.normalize_quats(_matrix_quats(rot[:, self.idx].reshape(-1, 3, 3)).reshape(n, s, 4))
        top = None if self.end is None else pos[:, self.end]
        for name, arr in (("pos", p), ("quat", q), ("top", top)):
            if arr is not None:
                self.spool.setdefault(name, SpooledArray(arr.shape[1:])).append(arr)
        if self.first is None:
            self.first = {"pos": p[:2].copy(), "quat": q[:2].copy(), "top": None if top is None else top[:2].copy()}
        feet = common.foot_points(self.segments, p)
        foot_pts = np.concatenate(list(feet.values()), axis=1) if feet else p
        self.up_sum += np.sum(common.body_top(self.segments, p, top) - foot_pts.mean(axis=1), axis=0)
        for axis, col in self.heights.items():
            rot_up = common.up_matrix(axis)
            pr = p @ rot_up.T
            col.append(_height_per_frame(self.segments, pr, None if top is None else top @ rot_up.T))

    def finish(self, src: str, unit, up, fps, chunk: int) -> BvhStream:
        """The statistics after the pass; the stream."""
        match, segments, n = self.match, self.segments, self.n
        spool = self.spool
        info = {"format": "bvh"}
        raw_info = {
            "convention": match.convention, "variant": match.variant, "mapping": dict(match.mapping),
            "convention_score": round(match.score, 3),
            "joints": len([j for j in self.joints if not j.end_site]), "frame_time": self.frame_time,
        }
        rate = snap_fps(1.0 / self.frame_time)
        if fps is not None:
            rate = common.check_fps(fps)
            raw_info["fps_overridden"] = True
        info.update({k: list(v) if isinstance(v, list) else v for k, v in raw_info.items()})
        for name in ("pelvis", "chest"):
            if name not in segments:
                self.close()
                raise InputError(src, None, f"the capture has no {name} segment (required)")
        has_top = "top" in spool
        # 1. up axis
        if up is not None:
            up_axis, up_guessed = common.parse_up(up), False
        else:
            d = self.up_sum / n
            up_axis, up_guessed = ("y" if d[1] >= d[2] else "z"), True
        rot = common.up_matrix(up_axis)
        # 2. unit
        height_units = spooled_percentile([self.heights[up_axis]], 90)
        if unit is not None:
            unit_name, scale = common.parse_unit(unit)
            unit_guessed = False
        else:
            unit_name = common.guess_unit(height_units)
            scale = common.UNIT_SCALES[unit_name]
            unit_guessed = True
        for col in self.heights.values():
            col.close()
        # 3. ground, over the spool (the still-foot test looks a window to each side of a frame)
        window = int(min(max(1.0, round(common.STILL_WINDOW_S * rate)), max(n - 1, 1)))
        still_low, all_low, seg_low = SpooledArray(), SpooledArray(), SpooledArray()
        sides = {side: [segments.index(s) for s in names if s in segments] for side, names in common._FEET.items()}
        sides = {side: idx for side, idx in sides.items() if idx}
        for a in range(0, n, chunk):
            b = min(a + chunk, n)
            lo, hi = max(a - window, 0), min(b + window, n)
            pos = (spool["pos"].read(lo, hi) @ rot.T) * scale
            for idx in sides.values():
                pts = pos[:, idx]
                low = pts[a - lo:b - lo, :, 2].min(axis=1)
                still = common.stationary(pts, rate)[a - lo:b - lo]
                still_low.append(low[still])
                all_low.append(low)
            if not sides:
                seg_low.append(pos[a - lo:b - lo, :, 2].min(axis=1))
        if still_low.n >= 3:
            ground, ground_how = spooled_median([still_low]), f"median lowest foot joint over {still_low.n} still foot-frames"
        elif all_low.n:
            ground, ground_how = spooled_percentile([all_low], 5), "5th percentile of the lowest foot joint (no still feet)"
        else:
            ground, ground_how = spooled_percentile([seg_low], 5), "5th percentile of the lowest segment (no valid feet)"
        for col in (still_low, all_low, seg_low):
            col.close()
        # 4. heading, 5. origin (frame 0: every BVH frame is valid)
        first = (self.first["pos"] @ rot.T) * scale
        first[..., 2] -= ground
        valid0 = np.ones(first.shape[:2], dtype=bool)
        yaw, heading_how = common.heading_yaw(segments, first, valid0)
        c, s = np.cos(-yaw), np.sin(-yaw)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        first = first @ rz.T
        shift = first[0, segments.index("pelvis")].copy()
        shift[2] = 0.0
        first -= shift
        transform = {"rot": rot, "scale": scale, "ground": ground, "yaw": yaw, "rz": rz, "shift": shift}
        stream = BvhStream(src, rate, segments, n, info, chunk, spool, transform)
        # 6. chirality; the extent and stature from the final frames
        chirality_ok, toe_ahead = common._toes_ahead(segments, first)
        extent = SpooledArray()
        legs = {side: (SpooledArray(), SpooledArray()) for side in ("left", "right")
                if all(f"{side}_{x}" in segments for x in ("thigh", "shank", "foot"))}
        for a in range(0, n, chunk):
            pos, _, top = stream._final(a, min(a + chunk, n))
            extent.append(_height_per_frame(segments, pos, top))
            for side, (thigh, shank) in legs.items():
                i = [segments.index(f"{side}_{x}") for x in ("thigh", "shank", "foot")]
                p = pos[:, i]
                thigh.append(np.linalg.norm(p[:, 0] - p[:, 1], axis=-1))
                shank.append(np.linalg.norm(p[:, 1] - p[:, 2], axis=-1))
        extent_m = spooled_percentile([extent], 90)
        extent.close()
        leg_lengths = [float(spooled_median([t]) + spooled_median([k])) for t, k in legs.values()]
        for t, k in legs.values():
            t.close()
            k.close()
        common.record_normalisation(
            info, unit_name=unit_name, scale=scale, unit_guessed=unit_guessed, up_axis=up_axis,
            up_guessed=up_guessed,
            leg_stature=float(np.mean(leg_lengths)) / common.LEG_FRACTION_OF_STATURE if leg_lengths else None,
            extent_m=extent_m, has_top=has_top, n_frames=int(n), fps=float(rate),
            invalid_frames={name: 0 for name in segments}, ground_how=ground_how, ground=ground,
            heading_how=heading_how, yaw=float(yaw), chirality_ok=chirality_ok, toe_ahead=toe_ahead)
        return stream


def _height_per_frame(segments: tuple[str, ...], pos: np.ndarray, top: np.ndarray | None) -> np.ndarray:
    """(M,) the body top above the lowest foot joint (or segment) per frame, Z-up (what
    :func:`retarget.readers.common.measure_height` takes the 90th percentile of)."""
    feet = common.foot_points(segments, pos)
    if feet:
        low = np.min(np.concatenate(list(feet.values()), axis=1)[..., 2], axis=1)
    else:
        low = pos[..., 2].min(axis=1)
    return common.body_top(segments, pos, top)[:, 2] - low


def write_looped_bvh(source: str | Path, path: str | Path, times: int) -> Path:
    """Write a BVH file ``times`` as long as ``source``: its frames played forwards, then backwards,
    alternately (continuous: the root returns along its path), with the same hierarchy and frame
    time. The frame lines are copied as text, so every value is the source's. Streamed: the memory
    is one copy of the source's frame lines; written atomically (temporary file, ``os.replace``).

    Args:
        source: a BVH file (parsed first, so a malformed one raises InputError).
        path: the output.
        times: repetitions, >= 1.
    """
    from retarget.readers.bvh import read_bvh

    if int(times) < 1:
        raise ValueError(f"times must be >= 1, got {times}")
    read_bvh(source)                                  # checks the file
    lines = list(_lines(source))
    motion_line = next(i for i, line in enumerate(lines) if "MOTION" in _TOKEN.findall(line))
    body = [line for line in lines[motion_line + 1:] if line.strip()]
    frames = body[2:]
    with AtomicFile(path) as out, out.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(lines[:motion_line]) + "\nMOTION\n")
        fh.write(f"Frames: {len(frames) * int(times)}\n{body[1].strip()}\n")
        forward = "\n".join(frames) + "\n"
        backward = "\n".join(frames[::-1]) + "\n"
        for i in range(int(times)):
            fh.write(forward if i % 2 == 0 else backward)
    return Path(path)
