"""Values of one per-frame quantity gathered chunk by chunk, with their exact median and percentiles.

:class:`ArraySamples` holds them in memory (a clip read whole); :class:`SpooledSamples` writes
them to a temporary file (a clip of any length read in chunks). Both give the quantiles
:func:`numpy.median` and :func:`numpy.percentile` (linear method) give on all the values, bit for
bit, so a measure taken over a spool equals the one taken over the arrays.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from retarget.files import SpooledArray, spooled_median, spooled_percentile


class Samples(Protocol):
    """A 1-D collection of float values, appended in pieces.

    Attributes:
        n: values appended so far.
    """

    n: int

    def append(self, values: np.ndarray) -> None:
        """Append (M,) values."""
        ...

    def median(self) -> float:
        """The median of all values (NaN when there are none)."""
        ...

    def percentile(self, percent: float) -> float:
        """The ``percent`` percentile (0..100, linear interpolation) of all values."""
        ...

    def close(self) -> None:
        """Release the storage."""
        ...


class ArraySamples:
    """:class:`Samples` held in memory."""

    def __init__(self) -> None:
        self._parts: list[np.ndarray] = []
        self.n = 0

    def append(self, values: np.ndarray) -> None:
        self._parts.append(values)
        self.n += len(values)

    def _values(self) -> np.ndarray:
        return np.concatenate(self._parts) if self._parts else np.empty(0)

    def median(self) -> float:
        return float(np.median(self._values()))

    def percentile(self, percent: float) -> float:
        return float(np.percentile(self._values(), percent))

    def close(self) -> None:
        self._parts.clear()


class SpooledSamples(SpooledArray):
    """:class:`Samples` written to an anonymous temporary file (a :class:`retarget.files.SpooledArray`
    of scalars); the quantiles are found in bounded memory."""

    def __init__(self) -> None:
        super().__init__(())

    def median(self) -> float:
        return spooled_median([self])

    def percentile(self, percent: float) -> float:
        return spooled_percentile([self], percent)
