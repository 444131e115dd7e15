"""Timing the robot can follow: the footstep schedule adapted where the person's is too fast.

People walk with a short double support (about 0.07-0.1 s in the corpus), sometimes none at all
(a foot lands as the other lifts), and run, hop and jump with flight phases. A robot that keeps its
ZMP inside the soles on the ground needs time in double support to move its ZMP, and its load, from
one sole to the other (the LIPM time constant sqrt(z_c / g) is about 0.3 s): the schedule is changed
here, footstep by footstep, and every change is reported.

The schedule is the footstep table of :mod:`retarget.footsteps` (rows of ``FOOTSTEP_COLUMNS``: side,
x, y, yaw, first and last frame of the stance, inclusive). Rules, in time order of the lift-offs:

* **Double support before a lift-off.** When sole A lifts off after frame ``a`` (the last of its
  stance) the other sole B must have stood for at least ``double_support`` s by then. Where it has
  not (B landed too late, or is still in the air: a flight), the deficit is shared: A's lift-off is
  delayed and B's touch-down advanced, each by half, neither swing shorter than ``min_swing`` s (what
  one cannot take, the other takes if it can). A deficit neither swing can absorb is reported
  unresolved (the clip would have to be slowed there).
* **A hop on one foot** (A lifts and lands again while B stays in the air until more than a double
  support later): the two stances of A are joined, so A does not leave the ground (the flight
  becomes stance; the hop is not taken).
* **A flight where both feet are in the air and B lands first** is the first rule: B's touch-down
  is advanced and A's lift-off delayed into a double support. Where A's swing would become shorter
  than ``min_swing``, A's whole swing moves later (its next stance keeping at least the double
  support): a jump on both feet becomes two steps.

Frames are the output timeline's; durations s; the result is a new table (the input is not changed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

__all__ = ["AdaptedSchedule", "TimingChange", "TimingLimits", "adapt_timing", "schedule_contacts"]


@dataclass(frozen=True)
class TimingLimits:
    """What the robot needs of a schedule.

    Attributes:
        double_support: the shortest double support before a lift-off, s.
        min_swing: the shortest swing (frames in the air between two stances of one sole), s.
    """

    double_support: float = 0.1
    min_swing: float = 0.4


@dataclass(frozen=True)
class TimingChange:
    """One change of the schedule.

    Attributes:
        kind: ``"lengthened double support"``, ``"joined hop"`` or ``"unresolved double support"``.
        frame: the frame it concerns (the lift-off it moved, or the first frame of the flight).
        side: the sole that was lifting (0 left, 1 right).
        delayed_liftoff: frames A's lift-off moved later. advanced_touchdown: frames B's touch-down
            moved earlier. missing: frames of double support still short of the limit.
        delayed_touchdown: frames A's next touch-down moved later (its swing moved, not shortened).
    """

    kind: str
    frame: int
    side: int
    delayed_liftoff: int = 0
    advanced_touchdown: int = 0
    missing: int = 0
    delayed_touchdown: int = 0

    def describe(self, fps: float) -> str:
        """One line for the summary: what changed, where (frame and time), by how much (s)."""
        foot = ("left", "right")[self.side]
        where = f"frame {self.frame} ({self.frame / fps:.2f} s)"
        if self.kind == "joined hop":
            return f"{where}: {foot} foot stays down through a hop (flight removed)"
        parts = []
        if self.delayed_liftoff:
            parts.append(f"{foot} lift-off {self.delayed_liftoff / fps:.3f} s later")
        if self.delayed_touchdown:
            parts.append(f"{foot} touch-down {self.delayed_touchdown / fps:.3f} s later")
        if self.advanced_touchdown:
            other = ("right", "left")[self.side]
            parts.append(f"{other} touch-down {self.advanced_touchdown / fps:.3f} s earlier")
        text = f"{where}: {', '.join(parts) or 'no change'}"
        if self.missing:
            text += f"; double support still {self.missing / fps:.3f} s short"
        return text


class AdaptedSchedule(NamedTuple):
    """The result of :func:`adapt_timing`.

    Attributes:
        footsteps: the adapted table (K', >= 6). changes: what changed, in order of processing.
        rows: (K',) the input row each output row comes from.
    """

    footsteps: np.ndarray
    changes: list[TimingChange]
    rows: np.ndarray


def schedule_contacts(footsteps: np.ndarray, n: int) -> np.ndarray:
    """(N, 2) bool: each sole in stance (on one of its footsteps) at each frame."""
    contacts = np.zeros((n, 2), dtype=bool)
    for row in footsteps:
        contacts[int(row[4]):int(row[5]) + 1, int(row[0])] = True
    return contacts


def _stances(table: np.ndarray, side: int) -> list[int]:
    """Row indices of ``side``'s footsteps in time order."""
    rows = np.flatnonzero(table[:, 0] == side)
    return list(rows[np.argsort(table[rows, 4], kind="stable")])


def _share(table: np.ndarray, keep: np.ndarray, i: int, nxt: int, carrier: int, deficit: int,
           min_swing: int, min_stance: int) -> tuple[int, int, int]:
    """How a double-support deficit (frames) before sole A's lift-off (row ``i``; its next stance
    ``nxt``) is shared: A's lift-off delay, the other sole's touch-down advance (row ``carrier``) and
    how much later A's next touch-down comes (when A's swing cannot shrink enough, A's whole swing
    moves later, its next stance keeping ``min_stance`` frames)."""
    last, side = int(table[i, 5]), int(table[i, 0])
    b_first = int(table[carrier, 4])
    before = [int(table[r, 5]) for r in np.flatnonzero(keep) if table[r, 0] != side and table[r, 5] < b_first]
    room_b = max(0, b_first - max(before) - 1 - min_swing) if before else max(0, b_first)
    swing = int(table[nxt, 4]) - last - 1
    room_a = max(0, swing - min_swing)
    room_push = max(0, int(table[nxt, 5]) - int(table[nxt, 4]) + 1 - min_stance)
    advance = min(room_b, deficit // 2)
    delay = min(room_a + room_push, deficit - advance)
    advance = min(room_b, deficit - delay)
    return delay, advance, max(0, delay - room_a)


def adapt_timing(footsteps: np.ndarray, n: int, fps: float,
                 limits: TimingLimits | None = None) -> AdaptedSchedule:
    """The footstep table with the double supports the robot needs (see the module docstring).

    Args:
        footsteps: (K, >= 6) rows side, x, y, yaw, first frame, last frame (inclusive), ...
        n: frames of the timeline. fps: frames per second.

    Returns:
        The :class:`AdaptedSchedule`: the table with first/last frames changed and joined hops as
        one row (rows in the input order), the changes, and where each row came from.
    """
    lim = limits or TimingLimits()
    need = max(1, int(round(lim.double_support * fps)))
    min_swing = max(1, int(round(lim.min_swing * fps)))
    table = np.array(footsteps, dtype=float, copy=True)
    keep = np.ones(len(table), dtype=bool)
    changes: list[TimingChange] = []
    done = np.zeros(len(table), dtype=bool)
    while (keep & ~done).any():
        pending = np.flatnonzero(keep & ~done)
        i = int(pending[np.argmin(table[pending, 5])])
        done[i] = True
        side, last = int(table[i, 0]), int(table[i, 5])
        live = np.flatnonzero(keep)
        own = [int(live[r]) for r in _stances(table[keep], side)]
        pos = own.index(int(i))
        if pos + 1 >= len(own) or last >= n - 1:
            continue                                   # the sole's last stance: it does not lift
        nxt = own[pos + 1]
        # the other sole's stance that carries the robot through A's swing: the first one that
        # still stands after A lifts (or lands later)
        other = [int(r) for r in live if table[r, 0] != side and table[r, 5] > last]
        carrier = min(other, key=lambda r: table[r, 4], default=None)
        if carrier is None or table[carrier, 4] > table[nxt, 4] + need:
            # the other sole lands more than a double support after A lands again (or never): a hop
            # on one foot; join A's stances
            changes.append(TimingChange("joined hop", last + 1, side))
            table[i, 5] = table[nxt, 5]
            keep[nxt], done[i] = False, False          # the joined stance lifts off later: again
            continue
        b_first = int(table[carrier, 4])
        have = last - b_first + 1                       # frames both stand before A lifts
        if have >= need:
            continue
        deficit = need - have
        delay, advance, push = _share(table, keep, i, nxt, carrier, deficit, min_swing, need)
        table[i, 5] += delay
        table[carrier, 4] -= advance
        table[nxt, 4] += push
        missing = deficit - delay - advance
        changes.append(TimingChange("unresolved double support" if missing else "lengthened double support",
                                    last + 1, side, delay, advance, missing, push))
    return AdaptedSchedule(table[keep], changes, np.flatnonzero(keep))
