"""The output timeline of a conversion: a lead-in from the standing posture, the clip, a held end.

Output frame k is lead-in frame k for k < n_lead, clip frame k - n_lead after that, and the last
clip frame held for the final n_out frames. :class:`ClipBuffer` keeps the mapped clip frames a
window at a time, so long clips need memory for a window, not for the clip.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np

__all__ = ["ClipBuffer", "framed", "smoothstep", "timeline_piece"]


def smoothstep(n: int) -> np.ndarray:
    """(n,) the quintic blend s^3 (10 - 15 s + 6 s^2) at s = k / n, k = 0 .. n-1 (0 to just below 1,
    zero velocity and acceleration at both ends)."""
    s = np.linspace(0.0, 1.0, n + 1)[:-1] if n > 0 else np.zeros(0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def framed(chunks: Iterable[tuple[int, np.ndarray]], standing: np.ndarray, n_lead: int,
           n_out: int) -> Iterator[tuple[int, np.ndarray]]:
    """The smoothed clip's pieces framed into the output timeline.

    Args:
        chunks: (first clip frame, piece (M, J) rad), consecutive from frame 0.
        standing: (J,) the standing posture, rad. n_lead, n_out: lead-in and held-end frames.

    Yields:
        (first output frame, piece): the lead-in (``n_lead`` frames blending from ``standing`` into
        the first posture), the pieces shifted by ``n_lead``, the last posture held ``n_out`` frames.
    """
    last, end = None, 0
    for a, positions in chunks:
        if a == 0 and n_lead:
            s = smoothstep(n_lead)[:, None]
            yield 0, standing + s * (positions[0] - standing)
        last, end = positions[-1], a + positions.shape[0]
        yield n_lead + a, positions
    if n_out:
        yield n_lead + end, np.tile(last, (n_out, 1))


def timeline_piece(lead: np.ndarray, clip_at, a: int, b: int, n_lead: int, n_clip: int) -> np.ndarray:
    """Output frames [a, b) of a per-frame quantity: ``lead`` (n_lead, ...) in the lead-in, then the
    clip's values (``clip_at(indices)`` for clip frame indices), the last one held at the end."""
    k = np.arange(a, b)
    out = clip_at(np.clip(k - n_lead, 0, n_clip - 1))
    if a < n_lead:
        out[:n_lead - a] = lead[a:min(b, n_lead)]
    return out


class ClipBuffer:
    """Mapped clip frames [start, stop), one array per quantity (frames first), filled at the end and
    dropped at the front as the conversion moves on."""

    def __init__(self):
        self.start = 0
        self.parts: dict[str, np.ndarray] = {}

    @property
    def stop(self) -> int:
        """One past the last frame held."""
        return self.start + (next(iter(self.parts.values())).shape[0] if self.parts else 0)

    def add(self, arrays: dict[str, np.ndarray]) -> None:
        """Append the next frames (every quantity the same number of frames)."""
        self.parts = (arrays if not self.parts
                      else {k: np.concatenate([v, arrays[k]]) for k, v in self.parts.items()})

    def get(self, key: str, a: int, b: int) -> np.ndarray:
        """Frames [a, b) of a quantity (a view)."""
        return self.parts[key][a - self.start:b - self.start]

    def at(self, key: str, idx: np.ndarray) -> np.ndarray:
        """The frames at clip indices ``idx`` (a copy)."""
        return self.parts[key][idx - self.start]

    def drop_before(self, k: int) -> None:
        """Forget the frames before ``k``."""
        k = min(max(k, self.start), self.stop)
        self.parts = {key: v[k - self.start:] for key, v in self.parts.items()}
        self.start = k
