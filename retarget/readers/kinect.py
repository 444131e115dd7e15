"""Microsoft Kinect v2 body-tracking CSV: 25 joint positions per frame, no orientations.

File format (one body, one row per frame, no header)::

    ticks, x0, y0, z0, state0, x1, y1, z1, state1, ..., x24, y24, z24, state24,

* ``ticks``: timestamp in 100 ns units;
* then for each of the 25 joints in Kinect v2 ``JointType`` order (:data:`KINECT_JOINTS`) its
  camera-space position in metres (right-handed, Y up, Z from the sensor towards the user) and its
  tracking state (0 not tracked, 1 inferred, 2 tracked);
* rows end with a trailing comma (accepted with or without).

Reading:

* fps = 1e7 / median timestamp interval; irregular intervals are kept (no resampling) and reported
  in ``info["timing"]``;
* a joint with state 0 is invalid at that frame: its last valid position is held (the first valid
  one before it was ever seen); a segment is valid where every joint it is built from is (and no
  two of them coincide);
* the camera tilt is levelled (optional, on by default): the median direction from the feet to
  the spine-shoulder joint is taken as vertical when it is within 15 degrees of the camera's Y axis
  (:func:`level_rotation`).

Segments and their frames (built from positions; ``z`` points from the distal to the proximal
joint, "up the bone"):

* pelvis = SpineBase: y from the right to the left hip, z towards SpineMid (orthogonalised);
* chest = SpineMid: y from the right to the left shoulder, z towards SpineShoulder;
* neck = Neck, head = Head: z from Neck to Head, y from the chest's y (Kinect has no head twist);
* clavicle = SpineShoulder (both sides): z from the shoulder to SpineShoulder, y from the chest z;
* upper_arm = Shoulder, forearm = Elbow: z up the bone, y the normal of the elbow's plane
  (positive for a forward bend: the person's left when the arm hangs);
* thigh = Hip, shank = Knee: z up the bone, y the normal of the knee's plane (left);
* foot = Ankle: z from the Foot joint to the ankle, y the normal of the ankle's plane (left);
* hand = Wrist: the forearm's frame (the wrist-to-hand direction is not used);
* toes = Foot: the foot's frame.

Where a hinge is nearly straight (its plane undefined) the segment keeps its twist relative to
its parent from the last frame where the plane was clear (blended over 10-25 degrees of bend).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.errors import InputError
from retarget.motion import HumanMotion
from retarget.readers.common import RawCapture, check_fps, hold_invalid
from retarget.readers.normalise import finish_motion

KINECT_JOINTS: tuple[str, ...] = (
    "SpineBase", "SpineMid", "Neck", "Head",
    "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight",
    "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
    "HipRight", "KneeRight", "AnkleRight", "FootRight",
    "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight", "ThumbRight",
)
_J = {name: i for i, name in enumerate(KINECT_JOINTS)}
_SIDES = (("left", "Left"), ("right", "Right"))

#: Canonical segment -> the Kinect joint at its proximal end.
SEGMENT_JOINTS: dict[str, str] = {
    "pelvis": "SpineBase", "chest": "SpineMid", "neck": "Neck", "head": "Head",
    "left_clavicle": "SpineShoulder", "left_upper_arm": "ShoulderLeft", "left_forearm": "ElbowLeft",
    "left_hand": "WristLeft",
    "right_clavicle": "SpineShoulder", "right_upper_arm": "ShoulderRight", "right_forearm": "ElbowRight",
    "right_hand": "WristRight",
    "left_thigh": "HipLeft", "left_shank": "KneeLeft", "left_foot": "AnkleLeft", "left_toes": "FootLeft",
    "right_thigh": "HipRight", "right_shank": "KneeRight", "right_foot": "AnkleRight",
    "right_toes": "FootRight",
}

#: Joints each segment's position and orientation are built from (its validity needs all of them).
SEGMENT_DEPENDS: dict[str, tuple[str, ...]] = {
    "pelvis": ("SpineBase", "SpineMid", "HipLeft", "HipRight"),
    "chest": ("SpineMid", "SpineShoulder", "ShoulderLeft", "ShoulderRight"),
    "neck": ("Neck", "Head"),
    "head": ("Neck", "Head"),
    **{f"{s}_clavicle": ("SpineShoulder", f"Shoulder{S}") for s, S in _SIDES},
    **{f"{s}_{part}": (f"Shoulder{S}", f"Elbow{S}", f"Wrist{S}")
       for part in ("upper_arm", "forearm", "hand") for s, S in _SIDES},
    **{f"{s}_{part}": (f"Hip{S}", f"Knee{S}", f"Ankle{S}") for part in ("thigh", "shank") for s, S in _SIDES},
    **{f"{s}_{part}": (f"Knee{S}", f"Ankle{S}", f"Foot{S}") for part in ("foot", "toes") for s, S in _SIDES},
}

TICKS_PER_SECOND = 1e7
_N_VALUES = 1 + 4 * len(KINECT_JOINTS)
#: Hinge bend (sine of the angle between the bones) below which the plane is not used at all,
#: and above which it is used alone.
_BEND_LOW = math.sin(math.radians(10.0))
_BEND_HIGH = math.sin(math.radians(25.0))
#: Largest plausible camera-space coordinate (m); Kinect v2 sees up to about 8 m.
MAX_COORDINATE_M = 1000.0
#: Bones shorter than this (m) define no direction: segments built on them are invalid there.
MIN_BONE_M = 1e-3
#: Largest camera tilt that :func:`level_rotation` corrects.
MAX_LEVEL_DEG = 15.0


def looks_like_kinect(first_line: str) -> bool:
    """True if a CSV line has the Kinect v2 shape: 101 numbers (plus an optional empty field)."""
    fields = [f.strip() for f in first_line.split(",")]
    if fields and fields[-1] == "":
        fields = fields[:-1]
    if len(fields) != _N_VALUES:
        return False
    try:
        [float(f) for f in fields]
    except ValueError:
        return False
    return True


def parse_kinect_csv(text: str, path: str | Path | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parse Kinect v2 CSV text.

    Returns:
        ticks (N,) timestamps (100 ns), positions (N, 25, 3) camera space metres, states (N, 25) int.

    Raises:
        InputError: wrong field counts, malformed or non-finite numbers, bad tracking states,
            timestamps not increasing, no rows (the message names the line).
    """
    rows: list[list[str]] = []
    line_numbers: list[int] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = [f.strip() for f in line.split(",")]
        if fields[-1] == "":
            fields.pop()
        if len(fields) != _N_VALUES:
            raise InputError(path, f"line {number}",
                             f"{len(fields)} values, a Kinect v2 row has {_N_VALUES} "
                             "(timestamp + 25 x (x, y, z, state))")
        rows.append(fields)
        line_numbers.append(number)
    if not rows:
        raise InputError(path, None, "no data rows (zero frames)")
    try:
        values = np.array(rows, dtype=float)
    except ValueError:
        for fields, number in zip(rows, line_numbers, strict=True):
            for c, f in enumerate(fields):
                try:
                    float(f)
                except ValueError:
                    raise InputError(path, f"line {number}",
                                     f"field {c + 1}: {f[:30]!r} is not a number") from None
        raise InputError(path, None, "malformed number") from None
    finite = np.isfinite(values).all(axis=1)
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        raise InputError(path, f"line {line_numbers[k]}", "non-finite value")
    ticks = values[:, 0]
    joints = values[:, 1:].reshape(-1, len(KINECT_JOINTS), 4)
    far = np.abs(joints[..., :3]).max(axis=(1, 2)) > MAX_COORDINATE_M
    if far.any():
        k = int(np.flatnonzero(far)[0])
        raise InputError(path, f"line {line_numbers[k]}",
                         f"a joint coordinate exceeds {MAX_COORDINATE_M:g} m")
    states = joints[..., 3]
    bad = ~np.isin(states, (0.0, 1.0, 2.0))
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise InputError(path, f"line {line_numbers[k]}",
                         f"tracking state of {KINECT_JOINTS[j]} is {states[k, j]:g}, expected 0, 1 or 2")
    if ticks.size > 1:
        step = np.diff(ticks)
        if (step <= 0).any():
            k = int(np.flatnonzero(step <= 0)[0]) + 1
            raise InputError(path, f"line {line_numbers[k]}", "timestamp not after the previous row's")
    return ticks, joints[..., :3].copy(), states.astype(int)


# --- frames from positions ----------------------------------------------------------------------

def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def _unit_or(v: np.ndarray, default: np.ndarray) -> np.ndarray:
    """Unit vectors, with ``default`` where ``v`` is (nearly) zero."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 1e-12, v / np.where(n > 1e-12, n, 1.0), default)


def _orthogonal(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``v`` with its component along unit ``axis`` removed."""
    return v - np.sum(v * axis, axis=-1, keepdims=True) * axis


def _fallback_perpendicular(axis: np.ndarray) -> np.ndarray:
    """Some unit vector perpendicular to each unit ``axis`` (N, 3)."""
    e = np.where(np.abs(axis[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    return _unit(_orthogonal(e, axis))


def frames_from_zy(z: np.ndarray, y_ref: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) with z along ``z`` exactly and y from ``y_ref`` made orthogonal.

    Degenerate input (a zero ``z``, or ``y_ref`` along ``z``) still gives a proper rotation."""
    z = _unit_or(z, np.array([0.0, 0.0, 1.0]))
    y = _orthogonal(y_ref, z)
    weak = np.linalg.norm(y, axis=-1) < 1e-9
    y = np.where(weak[:, None], _fallback_perpendicular(z), _unit(y))
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def frames_from_yz(y: np.ndarray, z_ref: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) with y along ``y`` exactly and z from ``z_ref`` made orthogonal.

    Degenerate input still gives a proper rotation."""
    y = _unit_or(y, np.array([0.0, 1.0, 0.0]))
    z = _orthogonal(z_ref, y)
    weak = np.linalg.norm(z, axis=-1) < 1e-9
    z = np.where(weak[:, None], _fallback_perpendicular(y), _unit(z))
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def limb_frames(z: np.ndarray, plane_normal: np.ndarray | None, parent: np.ndarray) -> np.ndarray:
    """Frames (N, 3, 3) of a limb segment from its bone axis and a hinge plane.

    Args:
        z: (N, 3) bone axis (distal to proximal joint).
        plane_normal: (N, 3) unnormalised normal of the hinge plane (cross product of the two unit
            bone directions, so its length is the sine of the bend), or ``None`` for a segment
            that only inherits its twist.
        parent: (N, 3, 3) the parent segment's frames.

    The y axis is the plane normal where the hinge is bent by more than 25 degrees; below 10 degrees
    it is the y axis the segment had, relative to its parent, at the last clearly bent frame (the
    next one before any; the parent's y or x axis if the hinge is never bent); in between it turns
    about z from the held axis towards the plane normal in proportion to the bend. The normal's
    sign is kept as given: elbows and knees bend one way, so it is meaningful wherever it is used.
    """
    z = _unit(z)
    n = z.shape[0]
    if plane_normal is None:
        bend = np.zeros(n)
        y_plane = np.zeros((n, 3))
    else:
        bend = np.linalg.norm(plane_normal, axis=-1)
        y_plane = _unit(plane_normal)
    weight = np.clip((bend - _BEND_LOW) / (_BEND_HIGH - _BEND_LOW), 0.0, 1.0)
    good = weight >= 1.0
    idx = np.arange(n)
    if good.any():
        last = np.maximum.accumulate(np.where(good, idx, -1))
        nxt = np.minimum.accumulate(np.where(good, idx, n)[::-1])[::-1]
        ref = np.where(last >= 0, last, nxt)
        local = np.einsum("nba,nb->na", parent[ref], y_plane[ref])  # parent^T y at the reference frame
    else:
        z_local = parent[0].T @ z[0]
        axis = 1 if abs(z_local[1]) < 0.9 else 0
        local = np.broadcast_to(np.eye(3)[axis], (n, 3))
    y_held = np.einsum("nab,nb->na", parent, local)
    y_held = _unit(_orthogonal(y_held, z))
    y_plane = _orthogonal(y_plane, z)
    # turn from the held axis towards the plane normal about z, by the blend weight
    angle = np.arctan2(np.sum(np.cross(y_held, y_plane) * z, axis=-1), np.sum(y_held * y_plane, axis=-1))
    angle = np.where(weight > 0, angle * weight, 0.0)
    y = y_held * np.cos(angle)[:, None] + np.cross(z, y_held) * np.sin(angle)[:, None]
    return frames_from_zy(z, y)


def segment_frames(p: np.ndarray) -> dict[str, np.ndarray]:
    """Every canonical segment's frames (N, 3, 3) from Kinect joint positions ``p`` (N, 25, 3).

    The construction uses body vectors only, so it is the same in any rotated world.
    """
    def j(name: str) -> np.ndarray:
        return p[:, _J[name]]

    out: dict[str, np.ndarray] = {}
    out["pelvis"] = frames_from_yz(j("HipLeft") - j("HipRight"), j("SpineMid") - j("SpineBase"))
    out["chest"] = frames_from_yz(j("ShoulderLeft") - j("ShoulderRight"), j("SpineShoulder") - j("SpineMid"))
    out["neck"] = frames_from_zy(j("Head") - j("Neck"), out["chest"][:, :, 1])
    out["head"] = out["neck"]
    for side, S in _SIDES:
        out[f"{side}_clavicle"] = frames_from_zy(j("SpineShoulder") - j(f"Shoulder{S}"),
                                                 out["chest"][:, :, 2])
        d1 = _unit(j(f"Elbow{S}") - j(f"Shoulder{S}"))
        d2 = _unit(j(f"Wrist{S}") - j(f"Elbow{S}"))
        elbow = np.cross(d2, d1)
        out[f"{side}_upper_arm"] = limb_frames(-d1, elbow, out[f"{side}_clavicle"])
        out[f"{side}_forearm"] = limb_frames(-d2, elbow, out[f"{side}_upper_arm"])
        out[f"{side}_hand"] = out[f"{side}_forearm"]
        t1 = _unit(j(f"Knee{S}") - j(f"Hip{S}"))
        t2 = _unit(j(f"Ankle{S}") - j(f"Knee{S}"))
        knee = np.cross(t1, t2)
        out[f"{side}_thigh"] = limb_frames(-t1, knee, out["pelvis"])
        out[f"{side}_shank"] = limb_frames(-t2, knee, out[f"{side}_thigh"])
        f2 = _unit(j(f"Foot{S}") - j(f"Ankle{S}"))
        out[f"{side}_foot"] = limb_frames(-f2, np.cross(f2, t2), out[f"{side}_shank"])
        out[f"{side}_toes"] = out[f"{side}_foot"]
    return out


def level_rotation(p: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, float]:
    """Rotation (3, 3) that makes the body axis vertical (camera Y), and the tilt in degrees.

    The body axis is the median over valid frames of the unit vector from the mean of the ankles
    and feet to SpineShoulder. Identity (and the tilt) when the tilt exceeds :data:`MAX_LEVEL_DEG`.
    """
    feet = [_J[n] for n in ("AnkleLeft", "AnkleRight", "FootLeft", "FootRight")]
    ok = valid[:, feet + [_J["SpineShoulder"]]].all(axis=1)
    if not ok.any():
        return np.eye(3), 0.0
    axis = _unit(p[ok, _J["SpineShoulder"]] - p[ok][:, feet].mean(axis=1))
    axis = _unit(np.median(axis, axis=0))
    up = np.array([0.0, 1.0, 0.0])
    tilt = math.degrees(math.acos(float(np.clip(axis @ up, -1.0, 1.0))))
    if tilt > MAX_LEVEL_DEG or tilt < 1e-9:
        return np.eye(3), tilt
    rotvec = np.cross(axis, up)
    rotvec = rotvec / np.linalg.norm(rotvec) * math.radians(tilt)
    return Rotation.from_rotvec(rotvec).as_matrix(), tilt


# --- loading ------------------------------------------------------------------------------------

def load_kinect(
    path: str | Path, *, unit: str | float | None = None, up: str | None = None,
    fps: float | None = None, level: bool = True,
) -> HumanMotion:
    """Load a Kinect v2 joint CSV as a normalised :class:`HumanMotion`.

    Args:
        path: the file.
        unit: override (Kinect writes metres).
        up: override (Kinect camera space is Y up).
        fps: override the rate measured from the timestamps.
        level: correct the camera tilt (see :func:`level_rotation`).
    """
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"cannot read as text: {exc}") from None
    ticks, p, states = parse_kinect_csv(text, path)
    return motion_from_kinect(ticks, p, states, str(path), unit=unit, up=up, fps=fps, level=level)


def motion_from_kinect(
    ticks: np.ndarray, positions: np.ndarray, states: np.ndarray, source: str = "<memory>", *,
    unit: str | float | None = None, up: str | None = None, fps: float | None = None, level: bool = True,
) -> HumanMotion:
    """Kinect arrays (see :func:`parse_kinect_csv`) as a normalised :class:`HumanMotion`."""
    joint_valid = states > 0
    never = [KINECT_JOINTS[j] for j in np.flatnonzero(~joint_valid.any(axis=0))]
    segments = tuple(s for s, deps in SEGMENT_DEPENDS.items() if not set(deps) & set(never))
    for required in ("pelvis", "chest"):
        if required not in segments:
            lost = sorted(set(SEGMENT_DEPENDS[required]) & set(never))
            raise InputError(source, None,
                             f"joints {', '.join(lost)} are never tracked: no {required} segment")
    p = hold_invalid(positions, joint_valid)
    info: dict = {"convention": "kinect_v2", "mapping": {s: SEGMENT_JOINTS[s] for s in segments},
                  "timing": _timing(ticks)}
    if never:
        info["never_tracked"] = never
    if level:
        rot, tilt = level_rotation(p, joint_valid)
        p = p @ rot.T
        info["level_tilt_deg"] = round(tilt, 3)
        info["levelled"] = bool(tilt <= MAX_LEVEL_DEG)
    if fps is not None:
        rate = check_fps(fps)
        info["fps_overridden"] = True
    elif ticks.size > 1:
        rate = TICKS_PER_SECOND / float(np.median(np.diff(ticks)))
    else:
        rate = 30.0
        info.setdefault("notes", []).append("one frame: fps set to 30")
    frames = segment_frames(p)
    n = p.shape[0]
    pos = np.stack([p[:, _J[SEGMENT_JOINTS[s]]] for s in segments], axis=1)
    rot = np.stack([frames[s] for s in segments], axis=1)
    quat = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat().reshape(n, len(segments), 4)
    valid = np.stack([joint_valid[:, [_J[d] for d in SEGMENT_DEPENDS[s]]].all(axis=1) & _bones_ok(p, s)
                      for s in segments], axis=1)
    raw = RawCapture(rate, segments, pos, quat, valid, None, info)
    return finish_motion(raw, source, fmt="kinect_v2_csv", unit=unit, up=up, known_unit="m", known_up="y")


def _bones_ok(p: np.ndarray, segment: str) -> np.ndarray:
    """(N,) False where two of the joints a segment is built from coincide (no direction)."""
    idx = [_J[d] for d in dict.fromkeys(SEGMENT_DEPENDS[segment])]
    ok = np.ones(p.shape[0], dtype=bool)
    for a in range(len(idx)):
        for b in range(a + 1, len(idx)):
            ok &= np.linalg.norm(p[:, idx[a]] - p[:, idx[b]], axis=-1) >= MIN_BONE_M
    return ok


def _timing(ticks: np.ndarray) -> dict:
    """Timing facts: median and extreme intervals (ms) and how many deviate by more than 25 %."""
    if ticks.size < 2:
        return {"frames": int(ticks.size)}
    dt = np.diff(ticks) / TICKS_PER_SECOND * 1000.0
    med = float(np.median(dt))
    irregular = int(np.sum(np.abs(dt - med) > 0.25 * med))
    return {"median_interval_ms": round(med, 3), "min_interval_ms": round(float(dt.min()), 3),
            "max_interval_ms": round(float(dt.max()), 3), "irregular_intervals": irregular,
            "regular": irregular == 0}
