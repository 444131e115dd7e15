"""Xsens MVNX (MVN Analyze XML export, version 4) reader.

What is read:

* ``subject/@frameRate``: frames per second;
* ``subject/segments/segment``: the segment labels (their order is the order of the values in every
  frame) and the ``pTopOfHead`` point of the Head segment (segment frame, metres), used to measure
  height;
* ``subject/sensors/sensor``: which segments carry a sensor. A side without any leg sensor (the
  ``UpperBody`` configuration) has its leg segments marked invalid: Xsens still writes them, in a
  default pose;
* ``frames/frame`` with ``type="normal"``: ``position`` (3 values per segment: the segment origin,
  which is its proximal joint, world frame, metres) and ``orientation`` (4 values per segment: the
  segment's orientation in the world). Frames of any other type (``identity``, ``tpose``,
  ``tpose-isb``: calibration poses) are skipped and counted in ``info["skipped_frames"]``.

Quaternion order: **Xsens writes quaternions w, x, y, z (scalar first); this reader converts them
to x, y, z, w (scalar last)**, the order used everywhere else in the project.

The Xsens world is z up (x north/forward at calibration), metres; the segment labels are mapped to
canonical segments by the ``xsens`` / ``mvnx`` naming convention (:mod:`retarget.skeletons`):
pelvis = Pelvis, chest = T8, neck = Neck, head = Head, clavicle = <side>Shoulder, upper_arm =
<side>UpperArm, forearm = <side>ForeArm, hand = <side>Hand, thigh = <side>UpperLeg, shank =
<side>LowerLeg, foot = <side>Foot, toes = <side>Toe.

Errors (malformed XML, wrong value counts, non-finite values, no normal frames) are
:class:`~retarget.errors.InputError` naming the file and the line (XML) or frame.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.errors import InputError
from retarget.motion import HumanMotion
from retarget.readers.common import RawCapture, check_fps
from retarget.readers.normalise import finish_motion
from retarget.skeletons import resolve_skeleton


def _local(tag: str) -> str:
    """Tag name without its XML namespace."""
    return tag.rsplit("}", 1)[-1]


def _floats(text: str | None, count: int, path: str, where: str, what: str) -> np.ndarray:
    """(count,) the finite numbers of an element's text; InputError (at ``where``, about ``what``)
    for another count, a bad or a non-finite number."""
    parts = (text or "").split()
    if len(parts) != count:
        raise InputError(path, where, f"{what} has {len(parts)} values, expected {count}")
    try:
        values = np.array(parts, dtype=float)
    except ValueError:
        bad = next(p for p in parts if not _is_float(p))
        raise InputError(path, where, f"{what}: {bad[:30]!r} is not a number") from None
    if not np.isfinite(values).all():
        raise InputError(path, where, f"{what} has a non-finite value")
    return values


def _is_float(text: str) -> bool:
    """True if ``float(text)`` works."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def parse_mvnx(path: str | Path) -> dict:
    """Parse an MVNX file.

    Returns:
        dict with ``labels`` (S segment labels), ``fps`` (float, or None when ``frameRate`` is missing
        or not a number; ``frame_rate_text`` holds it as written), ``positions`` (N, S, 3)
        metres, ``orientations`` (N, S, 4) quaternions **x, y, z, w** (converted from Xsens's
        w, x, y, z), ``frame_index`` (N,) the frames' ``index`` attributes, ``skipped`` (dict type ->
        count), ``points`` (label -> {point: (3,) segment-frame position}), ``version``,
        ``sensors`` (the sensor labels), ``configuration`` (the subject's, or None).

    Raises:
        InputError: malformed XML (with its line), wrong value counts, no segments or no normal frames.
    """
    src = str(path)
    content = _MvnxContent(src)
    try:
        for event, elem in ET.iterparse(src, events=("start", "end")):
            if event == "start":
                content.start(_local(elem.tag), elem)
            else:
                content.end(_local(elem.tag), elem)
    except ET.ParseError as exc:
        line = exc.position[0] if getattr(exc, "position", None) else None
        msg = str(exc).split(":")[0]
        raise InputError(src, f"line {line}" if line else None, f"malformed XML ({msg})") from None
    except OSError as exc:
        raise InputError(src, None, f"cannot read: {exc.strerror or exc}") from None
    return content.result()


class _MvnxContent:
    """What :func:`parse_mvnx` gathers from an MVNX file, element by element."""

    def __init__(self, src: str):
        self.src = src
        self.labels: list[str] = []
        self.points: dict[str, dict[str, np.ndarray]] = {}
        self.fps: float | None = None
        self.rate_text: str | None = None
        self.version: str | None = None
        self.positions: list[np.ndarray] = []
        self.orientations: list[np.ndarray] = []
        self.frame_index: list[int] = []
        self.skipped: dict[str, int] = {}
        self.sensors: list[str] = []
        self.configuration: str | None = None
        self.segment: str | None = None         # the segment element being read
        self.point: str | None = None           # the point element being read

    def start(self, tag: str, elem: ET.Element) -> None:
        """An element opens (its attributes are known, not its content)."""
        if tag == "mvnx":
            self.version = elem.get("version")
        elif tag == "subject":
            self.configuration = elem.get("configuration")
            self.rate_text = elem.get("frameRate")
            try:
                self.fps = None if self.rate_text is None else float(self.rate_text)
            except ValueError:
                self.fps = None
        elif tag == "segment":
            self.segment = elem.get("label")
            if self.segment is None:
                raise InputError(self.src, None, f"segment {len(self.labels) + 1} has no label")
            self.labels.append(self.segment)
            self.points[self.segment] = {}
        elif tag == "point":
            self.point = elem.get("label")
        elif tag == "sensor" and elem.get("label"):
            self.sensors.append(elem.get("label", ""))

    def end(self, tag: str, elem: ET.Element) -> None:
        """An element closes (its content is read)."""
        if tag == "pos_b" and self.segment is not None and self.point is not None:
            try:
                self.points[self.segment][self.point] = _floats(
                    elem.text, 3, self.src, f"segment {self.segment}", f"point {self.point}")
            except InputError:
                pass  # points only help measure height
        elif tag == "segment":
            self.segment = None
        elif tag == "frame":
            kind = elem.get("type", "normal")
            if kind != "normal":
                self.skipped[kind] = self.skipped.get(kind, 0) + 1
            else:
                self._frame(elem)
            elem.clear()

    def _frame(self, elem: ET.Element) -> None:
        """A ``normal`` frame: S positions and S orientations (w, x, y, z in the file)."""
        k = len(self.positions)
        where = f"frame {elem.get('index', k)}"
        s = len(self.labels)
        if s == 0:
            raise InputError(self.src, where, "frames before any segment definition")
        pos = ori = None
        for child in elem:
            name = _local(child.tag)
            if name == "position":
                pos = _floats(child.text, 3 * s, self.src, where, "position")
            elif name == "orientation":
                ori = _floats(child.text, 4 * s, self.src, where, "orientation")
        if pos is None or ori is None:
            raise InputError(self.src, where, "frame lacks its position or orientation")
        wxyz = ori.reshape(s, 4)
        self.positions.append(pos.reshape(s, 3))
        self.orientations.append(wxyz[:, [1, 2, 3, 0]])
        try:
            self.frame_index.append(int(elem.get("index", k)))
        except ValueError:
            self.frame_index.append(k)

    def result(self) -> dict:
        """The dict :func:`parse_mvnx` returns; InputError without segments or normal frames."""
        if not self.labels:
            raise InputError(self.src, None, "no segments: not an MVNX file?")
        if not self.positions:
            raise InputError(self.src, None, "no frames of type 'normal' (zero frames)")
        return {
            "labels": self.labels, "fps": self.fps, "positions": np.stack(self.positions),
            "orientations": np.stack(self.orientations), "frame_index": np.array(self.frame_index),
            "skipped": self.skipped, "points": self.points, "version": self.version, "sensors": self.sensors,
            "configuration": self.configuration, "frame_rate_text": self.rate_text,
        }


def load_mvnx(
    path: str | Path, *, unit: str | float | None = None, up: str | None = None,
    mapping: str | Path | Mapping[str, str] | None = None, convention: str | None = None,
    fps: float | None = None,
) -> HumanMotion:
    """Load an Xsens MVNX file as a normalised :class:`HumanMotion`.

    Args:
        path: the file.
        unit, up: overrides (MVNX is metres, z up).
        mapping, convention: as for BVH (the ``xsens`` convention is recognised by default).
        fps: override ``frameRate``.
    """
    data = parse_mvnx(path)
    src = str(path)
    labels = data["labels"]
    match = resolve_skeleton(labels, src, mapping=mapping, convention=convention)
    segments = tuple(match.mapping)
    idx = [labels.index(match.mapping[s]) for s in segments]
    pos = data["positions"][:, idx]
    quat = data["orientations"][:, idx]
    norms = np.linalg.norm(quat, axis=-1)
    if (norms < 1e-6).any():
        k, j = np.argwhere(norms < 1e-6)[0]
        raise InputError(src, f"frame {data['frame_index'][k]}",
                         f"zero orientation quaternion for {segments[j]}")
    head_top = None
    head_label = match.mapping.get("head")
    top_point = data["points"].get(head_label or "", {}).get("pTopOfHead")
    if head_label is not None and top_point is not None:
        h = labels.index(head_label)
        rot = Rotation.from_quat(data["orientations"][:, h])
        head_top = data["positions"][:, h] + rot.apply(top_point)
    valid = np.ones(pos.shape[:2], dtype=bool)
    unmeasured = _unmeasured_legs(segments, match.mapping, data["sensors"])
    for name in unmeasured:
        valid[:, segments.index(name)] = False
    rate = data["fps"]
    info = {
        "convention": match.convention, "variant": match.variant, "mapping": dict(match.mapping),
        "mvnx_version": data["version"], "skipped_frames": data["skipped"],
        "quaternion_order_in_file": "w, x, y, z (converted to x, y, z, w)",
        "configuration": data["configuration"], "sensors": list(data["sensors"]),
    }
    if unmeasured:
        info.setdefault("notes", []).append(
            f"no leg sensors ({data['configuration'] or 'configuration unknown'}): "
            f"{', '.join(unmeasured)} are the model's default pose, marked invalid")
    if fps is not None:
        rate = check_fps(fps)
        info["fps_overridden"] = True
    if rate is None or not math.isfinite(rate) or rate <= 0:
        given = data["frame_rate_text"]
        what = "no frameRate attribute" if given is None else f"frameRate {given!r} is not a positive number"
        raise InputError(src, None, f"{what} on <subject>; pass fps")
    raw = RawCapture(float(rate), segments, pos, quat, valid, head_top, info)
    return finish_motion(raw, src, fmt="mvnx", unit=unit, up=up, known_unit="m", known_up="z")


def _unmeasured_legs(segments: tuple[str, ...], mapping: Mapping[str, str], sensors: list[str]) -> list[str]:
    """Leg segments of a side with no sensor on its thigh, shank or foot (Xsens "UpperBody"
    recordings still write legs, in a default pose). Empty when the file lists no sensors."""
    if not sensors:
        return []
    have = set(sensors)
    out = []
    for side in ("left", "right"):
        legs = [f"{side}_{part}" for part in ("thigh", "shank", "foot", "toes")
                if f"{side}_{part}" in segments]
        if legs and not any(mapping[s] in have for s in legs):
            out.extend(legs)
    return out
