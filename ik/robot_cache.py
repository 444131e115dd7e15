"""Caches of a process: robot models already built, and what is derived once per robot.

Building a robot (the profile's YAML read and checked, the URDF parsed into a Pinocchio model, the
standing pose placed) costs tens of milliseconds, and so do the fixed numbers the balance step and
the evaluation derive from it (friction cones, torque limits read from the URDF, the support
polygon's centre). A library call that converts one short clip paid all of them every time.

:func:`cached_build` keeps built objects under a key that names every input (file contents by
SHA-256, not their times: a file rewritten within one clock tick is still seen as changed), and
replays the warnings the first build gave, so a caller sees the same warnings on every call; it
keeps the :data:`MAX_BUILT` most recently used.
:func:`derived` keeps per-robot values for as long as the robot lives (a weak reference).

Cached objects are shared: callers treat a :class:`ik.robot.Robot` and what :func:`derived` returns
as read-only (the library never writes to them). Each cache is guarded by a lock, so threads may
load robots at once; values holding scratch state (a Pinocchio ``Data``) are kept per thread by
their callers (:func:`derived` with the thread in the key).
"""

from __future__ import annotations

import hashlib
import threading
import warnings
import weakref
from collections import OrderedDict
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any

__all__ = ["MAX_BUILT", "cached_build", "clear", "derived", "file_digest"]

#: robots kept at most (the least recently loaded go first: a process that drafts and edits many
#: profiles keeps only the latest)
MAX_BUILT = 8

_LOCK = threading.RLock()
_BUILT: OrderedDict[Hashable, tuple[Any, list[warnings.WarningMessage], tuple]] = OrderedDict()
_DERIVED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def file_digest(path: str | Path | None) -> tuple[str, str] | None:
    """(resolved path, SHA-256 of the contents) of a file; None for None; the path and "" for a
    file that cannot be read (the build then reports it)."""
    if path is None:
        return None
    p = Path(path)
    try:
        return str(p.resolve()), hashlib.sha256(p.read_bytes()).hexdigest()
    except OSError:
        return str(p), ""


def cached_build(key: Hashable, build: Callable[[], Any], still_valid: Callable[[Any, tuple], bool],
                 fingerprint: Callable[[Any], tuple]) -> Any:
    """The object built for ``key``, building it (once) with ``build()`` when it is missing or stale.

    Args:
        key: names the inputs known before the build (paths and contents).
        build: makes the object; its exceptions pass through and nothing is kept.
        still_valid: ``still_valid(obj, fingerprint)`` is False when an input found only by the
            build (say the URDF a profile names) has changed since: then it is built again.
        fingerprint: ``fingerprint(obj)`` records those inputs after a build.

    Warnings the build issued are issued again on every later hit.
    """
    with _LOCK:
        hit = _BUILT.get(key)
        if hit is not None:
            _BUILT.move_to_end(key)
    if hit is not None and still_valid(hit[0], hit[2]):
        for caught in hit[1]:
            warnings.warn(caught.message, stacklevel=3)
        return hit[0]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        obj = build()
    for w in caught:
        warnings.warn(w.message, stacklevel=3)
    with _LOCK:
        _BUILT[key] = (obj, list(caught), fingerprint(obj))
        _BUILT.move_to_end(key)
        while len(_BUILT) > MAX_BUILT:
            _BUILT.popitem(last=False)
    return obj


def derived(owner: Any, key: Hashable, build: Callable[[], Any]) -> Any:
    """A value derived from ``owner`` (a robot) once: ``build()`` on the first call with ``key``, the
    same object afterwards, for as long as ``owner`` lives."""
    with _LOCK:
        table = _DERIVED.get(owner)
        if table is None:
            table = _DERIVED[owner] = {}
        if key in table:
            return table[key]
    value = build()
    with _LOCK:
        return table.setdefault(key, value)


def clear() -> None:
    """Forget every cached robot and derived value (tests; a long process that edits profiles
    in place needs no call: contents are part of the keys)."""
    with _LOCK:
        _BUILT.clear()
        _DERIVED.clear()
