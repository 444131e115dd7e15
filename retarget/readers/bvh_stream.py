"""BVH files of any length in bounded memory: :func:`open_bvh` -> :class:`BvhStream`.

:func:`open_bvh` reads a BVH file once, chunk by chunk (parse, forward kinematics): the canonical
segments' poses in the file's axes go to a temporary spool, and the per-frame quantities the
normalisation needs are summed or spooled. It then plans the normalisation with
:func:`retarget.readers.normalise.plan_normalisation` (the code :func:`retarget.readers.bvh.load_bvh`
uses), the whole-clip statistics coming from the spool (:class:`_Pass`), and
:meth:`BvhStream.chunks` applies it chunk by chunk. The frames, ``info`` and the errors of
malformed files are those of ``load_bvh``, the errors with the same precedence (frame count, value
count, bad number, non-finite value, skeleton, coordinates out of range).

Memory: O(chunk). Disk: the spool, deleted on :meth:`BvhStream.close` or garbage collection.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from retarget.errors import InputError, RetargetError
from retarget.files import SpooledArray
from retarget.motion import HumanMotion
from retarget.readers import textfile
from retarget.readers.body import ClipMeasures, GroundSamples, frame_heights, still_window, top_offsets
from retarget.readers.bvh import clip_info, first_corrupt_frame, segment_joints
from retarget.readers.bvh_clip import BvhClip
from retarget.readers.bvh_kinematics import forward_kinematics, matrix_quats
from retarget.readers.bvh_parse import (
    checked_values,
    fast_values,
    is_motion_line,
    motion_header,
    parse_hierarchy,
)
from retarget.readers.common import normalize_quats
from retarget.readers.normalise import (
    Normalisation,
    plan_normalisation,
    reader_info,
    record_normalisation,
    require_trunk,
    up_matrix,
)
from retarget.readers.samples import SpooledSamples
from retarget.skeletons import SkeletonMatch, resolve_skeleton

#: Frames per chunk of :func:`open_bvh` (as :data:`retarget.conversion.options.CHUNK_FRAMES`).
CHUNK_FRAMES = 8192


class BvhStream:
    """A BVH file normalised like :func:`retarget.readers.bvh.load_bvh`, read in chunks from its spool.

    Attributes:
        source: the file.
        fps: frames per second.
        segments: canonical segments, S of them.
        n_frames: N.
        info: as ``load_bvh(path).info``.
        chunk: frames per chunk of :meth:`chunks`.
    """

    def __init__(self, source: str, fps: float, segments: tuple[str, ...], n_frames: int, info: dict,
                 chunk: int, spool: dict[str, SpooledArray], norm: Normalisation):
        self.source, self.fps, self.segments, self.n_frames, self.info = source, fps, segments, n_frames, info
        self.chunk = chunk
        self._spool = spool
        self._norm = norm

    def __enter__(self) -> BvhStream:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Delete the spool."""
        for s in self._spool.values():
            s.close()

    def _final(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Frames [a, b) in the world frame: positions (M, S, 3), orientations (M, S, 4), head top
        (M, 3) or None."""
        top = self._spool["top"].read(a, b) if "top" in self._spool else None
        return self._norm.apply(self._spool["pos"].read(a, b), self._spool["quat"].read(a, b), top)

    def chunks(self, start: int = 0) -> Iterator[tuple[int, HumanMotion]]:
        """(first frame, HumanMotion of frames [first, first + chunk)) from frame ``start`` on."""
        for a in range(start, self.n_frames, self.chunk):
            yield a, self.frames(a, a + self.chunk)

    def frames(self, a: int, b: int) -> HumanMotion:
        """Frames [a, b) as a HumanMotion (b clipped to the clip's end)."""
        b = min(b, self.n_frames)
        pos, quat, _ = self._final(a, b)
        valid = np.ones((b - a, len(self.segments)), dtype=bool)
        return HumanMotion(self.fps, self.segments, pos, quat, valid, self.source, self.info)

    def load(self) -> HumanMotion:
        """The whole clip in memory (what ``load_bvh`` returns)."""
        return self.frames(0, self.n_frames)


def open_bvh(
    path: str | Path, *, unit: str | float | None = None, up: str | None = None,
    mapping: str | Path | Mapping[str, str] | None = None, convention: str | None = None,
    fps: float | None = None, chunk: int = CHUNK_FRAMES,
) -> BvhStream:
    """Open a BVH file for chunked reading (arguments as :func:`retarget.readers.bvh.load_bvh`;
    ``chunk``: frames per chunk, at least 2).

    Raises:
        InputError: as ``load_bvh`` does, with the same messages.
    """
    src = str(path)
    chunk = max(int(chunk), 2)
    textfile.check_utf8(path)
    lines = textfile.lines(path)
    header: list[str] = []
    for line in lines:
        header.append(line)
        if is_motion_line(line):
            break
    joints, motion_line = parse_hierarchy(header, src)
    n_channels = sum(len(j.channels) for j in joints)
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
        match = resolve_skeleton([j.name for j in joints if not j.end_site], src, mapping=mapping,
                                 convention=convention)
        skeleton_error = None
    except RetargetError as exc:
        match, skeleton_error = None, exc
    reader = _Pass(BvhClip(joints, frame_time, np.zeros((0, n_channels))), match, src, chunk)
    _read_frames(reader, lines, number, n_frames, tl)
    for err in (reader.count_error, reader.number_error, reader.finite_error, skeleton_error,
                reader.coord_error):
        if err is not None:
            reader.close()
            raise err
    return reader.finish(unit, up, fps)


def _read_frames(reader: _Pass, lines: Iterator[str], number: int, n_frames: int, tl: int) -> None:
    """Feed the frame lines after line ``number`` to ``reader`` in chunks of ``reader.chunk``;
    InputError where their count is not ``n_frames`` (``tl``: the ``Frame Time`` line)."""
    chunk = reader.chunk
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
        reader.close()
        raise InputError(reader.src, f"line {last_line if count else tl}",
                         f"truncated: 'Frames: {n_frames}' but only {count} frame lines")
    if count > n_frames:
        reader.close()
        raise InputError(reader.src, f"line {extra_line}",
                         f"'Frames: {n_frames}' but the file has {count} frame lines")


class _Pass:
    """The one pass over a BVH file's frames (parse, forward kinematics, spool, per-frame sums and
    samples in the file's axes), then the :class:`~retarget.readers.normalise.ClipStatistics` of
    the spooled clip.

    Args:
        clip: the hierarchy and frame time (no frames).
        match: the skeleton's canonical mapping, or None where it failed (then the frames are only
            checked).
        src: the file, for messages.
        chunk: frames per chunk, of the reading and of the passes over the spool.
    """

    def __init__(self, clip: BvhClip, match: SkeletonMatch | None, src: str, chunk: int):
        self.clip, self.match, self.src, self.chunk = clip, match, src, chunk
        self.n_channels = sum(len(j.channels) for j in clip.joints)
        self.count_error = self.number_error = self.finite_error = self.coord_error = None
        self.n = 0
        self.spool: dict[str, SpooledArray] = {}
        self.up_sum = np.zeros(3)
        self.heights = {"y": SpooledSamples(), "z": SpooledSamples()}
        self.first_pos: np.ndarray | None = None
        self.fps = 0.0                                  # the clip's rate, known in finish()
        if match is not None:
            self.segments, self.idx, self.end = segment_joints(clip, match)

    def close(self) -> None:
        for s in [*self.spool.values(), *self.heights.values()]:
            s.close()

    def add(self, data: list[tuple[int, str]]) -> None:
        """Take the next frame lines ((line number, text) pairs); the first error of each kind is kept."""
        k0 = self.n
        self.n += len(data)
        if self.count_error is None:
            counts = [len(line.split()) for _, line in data]
            wrong = [k for k, c in enumerate(counts) if c != self.n_channels]
            if wrong:
                k = wrong[0]
                self.count_error = InputError(
                    self.src, f"line {data[k][0]}",
                    f"frame {k0 + k} has {counts[k]} values, the hierarchy has {self.n_channels} channels")
        if self.count_error is not None or self.number_error is not None:
            return
        values = fast_values(data, len(data), self.n_channels)
        if values is None:
            try:
                values = checked_values(data, len(data), self.n_channels, self.src, first_frame=k0)
            except InputError as exc:
                self.number_error = exc
                return
        if self.finite_error is not None:
            return
        finite = np.isfinite(values).all(axis=1)
        if not finite.all():
            k = int(np.flatnonzero(~finite)[0])
            self.finite_error = InputError(self.src, f"line {data[k][0]}",
                                           f"frame {k0 + k} has a non-finite value")
            return
        if self.match is not None and self.coord_error is None:
            self._spool_poses(values, k0)

    def _spool_poses(self, values: np.ndarray, k0: int) -> None:
        """Pose frames k0.. (channel values (M, C)), spool the segments and gather the sums and samples."""
        pos, rot = forward_kinematics(BvhClip(self.clip.joints, self.clip.frame_time, values))
        bad = first_corrupt_frame(pos, rot)
        if bad is not None:
            self.coord_error = InputError(self.src, f"frame {k0 + bad}",
                                          "joint coordinates out of range (corrupt values?)")
            return
        n, s = values.shape[0], len(self.idx)
        p = np.asarray(pos[:, self.idx], dtype=float)
        q = normalize_quats(matrix_quats(rot[:, self.idx].reshape(-1, 3, 3)).reshape(n, s, 4))
        top = None if self.end is None else pos[:, self.end]
        for name, arr in (("pos", p), ("quat", q), ("top", top)):
            if arr is not None:
                self.spool.setdefault(name, SpooledArray(arr.shape[1:])).append(arr)
        if self.first_pos is None:
            self.first_pos = p[:2].copy()
        self.up_sum += np.sum(top_offsets(self.segments, p, top), axis=0)
        for axis, heights in self.heights.items():
            rot_up = up_matrix(axis)
            top_up = None if top is None else top @ rot_up.T
            heights.append(frame_heights(self.segments, p @ rot_up.T, top_up))

    def finish(self, unit: str | float | None, up: str | None, fps: float | None) -> BvhStream:
        """The normalised stream (the spool passes to it), its ``info`` filled in."""
        chunk = self.chunk
        try:
            self.fps, raw_info = clip_info(self.match, self.clip, fps)
            info = reader_info("bvh", raw_info)
            require_trunk(self.segments, self.src)
            norm = plan_normalisation(self, unit=unit, up=up)
        except BaseException:
            self.close()
            raise
        for heights in self.heights.values():
            heights.close()
        stream = BvhStream(self.src, self.fps, self.segments, self.n, info, chunk, self.spool, norm)
        measures = ClipMeasures(self.segments, SpooledSamples)
        for a in range(0, self.n, chunk):
            pos, _, top = stream._final(a, min(a + chunk, self.n))
            measures.add(pos, top, np.ones(pos.shape[:2], dtype=bool))
        record_normalisation(info, norm, measures, n_frames=int(self.n), fps=float(self.fps),
                             invalid_frames={name: 0 for name in self.segments})
        measures.close()
        return stream

    # --- ClipStatistics of the spooled clip (source axes and unit; every frame valid) -----------

    def up_direction(self) -> np.ndarray:
        return self.up_sum / self.n

    def body_height(self, up_axis: str) -> float:
        return self.heights[up_axis].percentile(90)

    def ground(self, rotation: np.ndarray, scale: float) -> tuple[float, str]:
        n, chunk = self.n, self.chunk
        margin = still_window(self.fps, n)           # the still-foot test looks this far to each side
        ground = GroundSamples(self.segments, self.fps, SpooledSamples)
        try:
            for a in range(0, n, chunk):
                b = min(a + chunk, n)
                lo, hi = max(a - margin, 0), min(b + margin, n)
                pos = (self.spool["pos"].read(lo, hi) @ rotation.T) * scale
                ground.add(pos, np.ones(pos.shape[:2], dtype=bool), slice(a - lo, b - lo))
            return ground.level()
        finally:
            ground.close()

    def leading_frames(self, rotation: np.ndarray, scale: float,
                       ground: float) -> tuple[np.ndarray, np.ndarray]:
        first = (self.first_pos @ rotation.T) * scale
        first[..., 2] -= ground
        return first, np.ones(first.shape[:2], dtype=bool)
