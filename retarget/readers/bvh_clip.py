"""A BVH clip in memory: the joint hierarchy (:class:`BvhJoint`) and the channel values (:class:`BvhClip`).

Lengths are in the file's unit, rotation channels in degrees, the axes are the file's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Position channel name -> the axis (0, 1, 2) it sets.
POSITION_CHANNELS: dict[str, int] = {"Xposition": 0, "Yposition": 1, "Zposition": 2}
#: Rotation channel name -> the axis ("X", "Y", "Z") it turns about.
ROTATION_CHANNELS: dict[str, str] = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}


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
        """N, the number of frames."""
        return int(self.motion.shape[0])

    @property
    def fps(self) -> float:
        """Frames per second, ``1 / frame_time`` as written (not snapped to an integer rate)."""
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


def first_end_site(clip: BvhClip, joint: int) -> int | None:
    """Index of the End Site nearest below ``joint`` (breadth first, children in file order), or
    ``None``."""
    frontier = [joint]
    while frontier:
        j = frontier.pop(0)
        children = [i for i, c in enumerate(clip.joints) if c.parent == j]
        for c in children:
            if clip.joints[c].end_site:
                return c
        frontier.extend(children)
    return None
