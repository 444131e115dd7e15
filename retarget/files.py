"""Files the toolkit writes and the scratch data it keeps on disk.

- :class:`AtomicFile`, :func:`atomic_write_bytes`, :func:`atomic_write_text`: every file appears
  whole or not at all (a temporary file in the same folder, then ``os.replace``).
- :func:`json_default`: the one JSON encoder hook for numpy arrays and scalars and paths.
- :class:`SpooledArray` and the order statistics over spooled columns: per-frame data of a long
  clip kept in temporary files, not in memory.
"""

from __future__ import annotations

import os
import tempfile
import uuid
from pathlib import Path
from typing import IO, Any

import numpy as np


class AtomicFile:
    """A temporary file beside ``path`` that replaces ``path`` on :meth:`commit`.

    A reader never sees a half-written file, and a failed write (:meth:`discard`, or an exception
    inside ``with AtomicFile(path) as tmp: ...``) leaves nothing behind. The temporary file is
    created empty with the usual permissions (0666 less umask), named ``.<name>.<random><suffix>``.

    Attributes:
        path: the file to write. tmp: the temporary file (open it, or hand its name to a writer).
    """

    def __init__(self, path: str | Path, suffix: str = ".tmp"):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = self.path.parent / f".{self.path.name}.{uuid.uuid4().hex[:12]}{suffix}"
        os.close(os.open(self.tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))

    def open(self, mode: str = "wb", **kwargs: Any) -> IO:
        """The temporary file opened for writing (``"wb"`` or a text mode with ``encoding``)."""
        return open(self.tmp, mode, **kwargs)

    def commit(self) -> Path:
        """Move the temporary file into place; returns ``path``."""
        os.replace(self.tmp, self.path)
        return self.path

    def discard(self) -> None:
        """Delete the temporary file (nothing is written)."""
        self.tmp.unlink(missing_ok=True)

    def __enter__(self) -> AtomicFile:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.commit()
        else:
            self.discard()


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:class:`AtomicFile`)."""
    with AtomicFile(path) as out, out.open("wb") as fh:
        fh.write(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write_bytes` for UTF-8 text (line ends written as given)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def json_default(obj: Any) -> Any:
    """``json.dumps(..., default=json_default)``: numpy arrays become lists, numpy scalars (bool,
    integer, floating) Python numbers, paths strings."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


# --- spooled per-frame data (bounded memory for long clips) --------------------------------------

class SpooledArray:
    """Rows of one dtype and row shape, appended chunk by chunk to an anonymous temporary file and
    read back in chunks, so a per-frame quantity of a long clip does not stay in memory.

    Attributes:
        row_shape: the shape of one row (``()`` for a per-frame scalar).
        dtype: the rows' dtype.
        n: rows written so far.
    """

    def __init__(self, row_shape: tuple[int, ...] = (), dtype=float, folder: str | Path | None = None):
        self.row_shape = tuple(int(s) for s in row_shape)
        self.dtype = np.dtype(dtype)
        self.row_bytes = self.dtype.itemsize * int(np.prod(self.row_shape, dtype=int))
        self.n = 0
        self._file = tempfile.TemporaryFile(dir=None if folder is None else str(folder))

    def append(self, rows) -> None:
        """Append rows (M, *row_shape) (or M scalars)."""
        a = np.ascontiguousarray(rows, dtype=self.dtype).reshape((-1, *self.row_shape))
        self._file.seek(0, os.SEEK_END)
        self._file.write(a.data if a.size else b"")
        self.n += a.shape[0]

    def read(self, start: int = 0, stop: int | None = None):
        """Rows [start, stop) as a new writable array (M, *row_shape)."""
        stop = self.n if stop is None else min(stop, self.n)
        count = max(stop - start, 0)
        buf = bytearray(count * self.row_bytes)
        self._file.seek(start * self.row_bytes)
        if count and self._file.readinto(buf) != len(buf):
            raise OSError("spool file shorter than written")
        return np.frombuffer(buf, dtype=self.dtype).reshape((count, *self.row_shape))

    def chunks(self, size: int = 1 << 20):
        """Rows in consecutive pieces of at most ``size``."""
        for a in range(0, self.n, max(int(size), 1)):
            yield self.read(a, a + size)

    def copy_to(self, fh, block_rows: int = 1 << 16) -> None:
        """Write the raw rows (C order) to the binary file object ``fh``, piece by piece."""
        for piece in self.chunks(block_rows):
            fh.write(piece.data if piece.size else b"")

    def close(self) -> None:
        self._file.close()


def _values_in(columns, lo: float, hi: float, size: int):
    """Count, min and max of the values v with lo <= v < hi over the spooled columns."""
    count, vmin, vmax = 0, np.inf, -np.inf
    for col in columns:
        for piece in col.chunks(size):
            sel = piece[(piece >= lo) & (piece < hi)]
            if sel.size:
                count += sel.size
                vmin, vmax = min(vmin, float(sel.min())), max(vmax, float(sel.max()))
    return count, vmin, vmax


def order_statistic(columns, rank: int, limit: int = 1 << 20, size: int = 1 << 20) -> float:
    """The value of 0-based ``rank`` in ascending order among all values of the spooled 1-D
    ``columns`` (:class:`SpooledArray`), exactly, holding at most about ``limit`` values at once:
    the candidate value range is narrowed by histograms until it holds few enough values, which
    are then sorted. The values must not be NaN."""
    lo, hi, below = -np.inf, np.inf, 0
    while True:
        count, vmin, vmax = _values_in(columns, lo, hi, size)
        if count <= limit or vmin == vmax:
            if vmin == vmax:
                return vmin
            parts = [p[(p >= lo) & (p < hi)] for col in columns for p in col.chunks(size)]
            cand = np.concatenate(parts)
            return float(np.partition(cand, rank - below)[rank - below])
        edges = np.linspace(vmin, vmax, 1025)
        edges[-1] = np.nextafter(vmax, np.inf)
        edges = np.unique(edges)
        hist = np.zeros(len(edges) - 1, dtype=np.int64)
        for col in columns:
            for p in col.chunks(size):
                p = p[(p >= lo) & (p < hi)]
                hist += np.bincount(np.searchsorted(edges, p, side="right") - 1,
                                    minlength=len(hist))[:len(hist)]
        cum = np.cumsum(hist)
        b = int(np.searchsorted(cum, rank - below, side="right"))
        below += int(cum[b - 1]) if b > 0 else 0
        lo, hi = float(edges[b]), float(edges[b + 1])


def spooled_percentile(columns, percent: float) -> float:
    """``np.percentile(np.concatenate(values), percent)`` (linear method) of spooled 1-D columns,
    exactly (same order statistics, same interpolation arithmetic), in bounded memory."""
    n = sum(c.n for c in columns)
    if n == 0:
        return float("nan")
    virtual = np.asanyarray((n - 1) * np.true_divide(percent, 100))
    previous = np.floor(virtual)
    if virtual >= n - 1:
        return order_statistic(columns, n - 1)
    gamma = np.asanyarray(virtual - previous, dtype=virtual.dtype)
    a = np.float64(order_statistic(columns, int(previous)))
    b = np.float64(order_statistic(columns, int(previous) + 1)) if gamma != 0 else a
    diff = b - a
    return float(b - diff * (1 - gamma) if gamma >= 0.5 else a + diff * gamma)


def spooled_median(columns) -> float:
    """``np.median(np.concatenate(values))`` of spooled 1-D columns, exactly, in bounded memory."""
    n = sum(c.n for c in columns)
    if n == 0:
        return float("nan")
    if n % 2:
        return order_statistic(columns, n // 2)
    return float(np.mean(np.array([order_statistic(columns, n // 2 - 1), order_statistic(columns, n // 2)])))
