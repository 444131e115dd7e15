"""UTF-8 capture files as text: decoded whole (:func:`read_text`), or checked and split into lines
block by block, in bounded memory (:func:`check_utf8`, :func:`lines`)."""

from __future__ import annotations

import codecs
from collections.abc import Iterator
from pathlib import Path

from retarget.errors import InputError

#: Bytes read at a time.
BLOCK = 1 << 20


def read_text(path: str | Path) -> str:
    """The whole file decoded as UTF-8 (a BOM dropped).

    Raises:
        InputError: unreadable, or not UTF-8 (naming the line of the first bad byte).
    """
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(path, None, f"cannot read: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputError(path, f"line {line}", "not UTF-8 text (binary or corrupt file?)") from None


def check_utf8(path: str | Path) -> None:
    """Raise the InputError :func:`read_text` raises for the file (unreadable, or not UTF-8), if any,
    reading it block by block."""
    decoder = codecs.getincrementaldecoder("utf-8")()
    done = 0
    try:
        with open(path, "rb") as fh:
            while True:
                block = fh.read(BLOCK)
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


def lines(path: str | Path) -> Iterator[str]:
    """The file's lines as ``str.splitlines`` gives them on the whole decoded text (BOM dropped),
    read block by block."""
    decoder = codecs.getincrementaldecoder("utf-8-sig")()
    carry = ""
    with open(path, "rb") as fh:
        while True:
            block = fh.read(BLOCK)
            text = carry + decoder.decode(block, final=not block)
            if not block:
                yield from text.splitlines()
                return
            pieces = text.splitlines(keepends=True)
            # the last piece may go on in the next block (no line end yet, or a CR before an LF)
            carry = pieces.pop() if pieces else ""
            for piece in pieces:
                yield piece.splitlines()[0]
