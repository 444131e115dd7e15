"""Where a conversion reads its frames from: a clip in memory or a file read in chunks.

Both are a :class:`MotionSource`: the clip's rate, length and segments, any frame range as a
:class:`retarget.motion.HumanMotion`, and the whole clip as consecutive chunks. The conversion
engine reads nothing else, so the in-memory and the streamed conversion are one code path.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Protocol

from retarget.motion import HumanMotion

__all__ = ["InMemorySource", "MotionSource"]


class MotionSource(Protocol):
    """A normalised clip (world frame z up, metres, facing +x at frame 0), readable in pieces.

    Attributes:
        source: the file (or ``None`` for data made in memory).
        fps: frames per second. n_frames: N. segments: the canonical segments, S of them.
        chunk: frames per chunk of :meth:`chunks`.

    :class:`retarget.readers.bvh_stream.BvhStream` is one; :class:`InMemorySource` is the other.
    """

    source: str | None
    fps: float
    n_frames: int
    segments: tuple[str, ...]
    chunk: int

    def frames(self, a: int, b: int) -> HumanMotion:
        """Frames [a, b) (b clipped to the clip's end)."""
        ...

    def chunks(self, start: int = 0) -> Iterator[tuple[int, HumanMotion]]:
        """(first frame, frames [first, first + chunk)) for consecutive chunks from ``start`` on."""
        ...


class InMemorySource:
    """A :class:`MotionSource` over a :class:`retarget.motion.HumanMotion` in memory.

    Args:
        motion: the clip. chunk: frames per chunk of :meth:`chunks` (>= 1).
    """

    def __init__(self, motion: HumanMotion, chunk: int):
        self.motion = motion
        self.source, self.fps, self.n_frames, self.segments = (
            motion.source, motion.fps, motion.n_frames, motion.segments)
        self.chunk = max(int(chunk), 1)

    def frames(self, a: int, b: int) -> HumanMotion:
        return self.motion.slice(a, min(b, self.n_frames))

    def chunks(self, start: int = 0) -> Iterator[tuple[int, HumanMotion]]:
        for a in range(start, self.n_frames, self.chunk):
            yield a, self.motion.slice(a, min(a + self.chunk, self.n_frames))
