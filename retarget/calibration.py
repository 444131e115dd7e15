"""Calibration: segment rest offsets that turn a source's segment frames into anatomical frames.

A source's segment frames are arbitrary (each BVH skeleton has its own joint frames; Kinect has none).
Calibration takes one *reference frame* of the clip (the first frame by default, a chosen frame, or a
T-pose frame when the clip has one) and builds, from the joint positions there, the anatomical frame
of every segment:

* pelvis: z up (world), y from the right hip to the left hip, x = y cross z (forward);
* chest: z from the chest joint to the neck, y from the right to the left shoulder;
* every other segment: the parent's anatomical frame swung by the smallest rotation that takes the
  segment's neutral bone direction (down for arm and leg segments, up for the neck, sideways for a
  clavicle) onto its measured bone direction -- the reference posture is taken to have no twist
  relative to the parent (arms down: palms to the thighs; T-pose: palms down);
* except that an upper arm (thigh) whose elbow (knee) is bent by more than 20 degrees at the
  reference frame takes its twist from the hinge: its y axis is the elbow's flexion axis, so that
  elbow flexion is a pure rotation about the robot's elbow axis;
* feet: z up, x along the foot (ankle to toes); segments with no distal joint (head, hands, toes)
  take their parent's frame.

The rest offset of a segment is ``C = R_source(ref)^T A(ref)``; its anatomical orientation at any
frame is ``R_source(t) C``. So the measured posture at the reference frame (bone directions) is kept,
and twist over time comes from the source's own orientations.

Shapes: rotations are (N, 3, 3) matrices, world frame (z up).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.errors import InputError
from retarget.motion import SEGMENT_CHILD, HumanMotion
from retarget.rotations import frame_from_axes, swing, unit

#: Parent used to build each segment's reference frame (the robot has no clavicles: arms hang
#: from the chest).
FRAME_PARENT: dict[str, str] = {
    "neck": "chest",
    "head": "neck",
    "left_clavicle": "chest",
    "right_clavicle": "chest",
    "left_upper_arm": "chest",
    "right_upper_arm": "chest",
    "left_forearm": "left_upper_arm",
    "right_forearm": "right_upper_arm",
    "left_hand": "left_forearm",
    "right_hand": "right_forearm",
    "left_thigh": "pelvis",
    "right_thigh": "pelvis",
    "left_shank": "left_thigh",
    "right_shank": "right_thigh",
    "left_toes": "left_foot",
    "right_toes": "right_foot",
}

#: Bone direction (proximal -> distal joint) in the parent's anatomical frame at the neutral posture.
NEUTRAL_DIRECTION: dict[str, tuple[float, float, float]] = {
    "neck": (0.0, 0.0, 1.0),
    "left_clavicle": (0.0, 1.0, 0.0),
    "right_clavicle": (0.0, -1.0, 0.0),
    "left_upper_arm": (0.0, 0.0, -1.0),
    "right_upper_arm": (0.0, 0.0, -1.0),
    "left_forearm": (0.0, 0.0, -1.0),
    "right_forearm": (0.0, 0.0, -1.0),
    "left_thigh": (0.0, 0.0, -1.0),
    "right_thigh": (0.0, 0.0, -1.0),
    "left_shank": (0.0, 0.0, -1.0),
    "right_shank": (0.0, 0.0, -1.0),
}

_UP = np.array([0.0, 0.0, 1.0])


def reference_frames(positions: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Anatomical frames (3, 3) of each segment from its joint positions at one frame.

    Args:
        positions: segment name -> (3,) proximal-joint position, world frame, metres.

    Returns:
        segment name -> (3, 3) rotation (columns: the segment's x, y, z axes in the world).
    """
    frames: dict[str, np.ndarray] = {}
    p = positions
    if "pelvis" in p:
        if "left_thigh" in p and "right_thigh" in p:
            lateral = p["left_thigh"] - p["right_thigh"]
        elif "left_upper_arm" in p and "right_upper_arm" in p:
            lateral = p["left_upper_arm"] - p["right_upper_arm"]
        else:
            lateral = np.array([0.0, 1.0, 0.0])
        frames["pelvis"] = frame_from_axes(_UP, lateral)
    if "chest" in p:
        up = p["neck"] - p["chest"] if "neck" in p else (p["chest"] - p["pelvis"] if "pelvis" in p else _UP)
        if "left_upper_arm" in p and "right_upper_arm" in p:
            lateral = p["left_upper_arm"] - p["right_upper_arm"]
        else:
            lateral = frames.get("pelvis", np.eye(3))[:, 1]
        frames["chest"] = frame_from_axes(up, lateral)
    order = ["neck", "head", "left_clavicle", "right_clavicle", "left_upper_arm", "right_upper_arm",
             "left_forearm", "right_forearm", "left_hand", "right_hand", "left_thigh", "right_thigh",
             "left_shank", "right_shank"]
    for seg in order:
        if seg not in p:
            continue
        parent = FRAME_PARENT[seg]
        if parent not in frames:
            continue
        pf = frames[parent]
        child = SEGMENT_CHILD.get(seg)
        if seg in NEUTRAL_DIRECTION and child in p:
            neutral_dir = pf @ np.array(NEUTRAL_DIRECTION[seg])
            measured = p[child] - p[seg]
            if np.linalg.norm(measured) > 1e-6:
                frames[seg] = swing(neutral_dir, measured, fallback_axis=pf[:, 0]) @ pf
                hinge = _hinge_axis(p, seg)
                if hinge is not None:
                    frames[seg] = frame_from_axes(-measured, hinge)
                continue
        frames[seg] = pf.copy()
    for side in ("left", "right"):
        foot, toes = f"{side}_foot", f"{side}_toes"
        if foot in p:
            if toes in p:
                forward = p[toes] - p[foot]
                forward = forward - _UP * (forward @ _UP)
            else:
                forward = frames.get("pelvis", np.eye(3))[:, 0]
            if np.linalg.norm(forward) < 1e-6:
                forward = np.array([1.0, 0.0, 0.0])
            x = unit(forward)
            frames[foot] = np.stack([x, np.cross(_UP, x), _UP], axis=-1)
            if toes in p:
                frames[toes] = frames[foot].copy()
    return frames


#: Limb segments whose twist at the reference frame is set by the hinge below them (elbow, knee).
HINGE_CHILD = {"left_upper_arm": "left_forearm", "right_upper_arm": "right_forearm",
               "left_thigh": "left_shank", "right_thigh": "right_shank"}
HINGE_MIN_ANGLE = np.radians(20.0)


def _hinge_axis(p: dict[str, np.ndarray], seg: str) -> np.ndarray | None:
    """Flexion axis of the hinge below ``seg`` (elbow for the upper arm), when it is bent enough.

    The axis is the segment's y: flexion is a rotation about -y that swings the distal bone forward
    (``y = unit(distal x proximal)``). Below ``HINGE_MIN_ANGLE`` the plane is ill-defined: None.
    """
    mid = HINGE_CHILD.get(seg)
    end = SEGMENT_CHILD.get(mid) if mid else None
    if mid is None or end is None or mid not in p or end not in p or seg not in p:
        return None
    upper = unit(p[mid] - p[seg])
    lower = unit(p[end] - p[mid])
    if np.arccos(np.clip(upper @ lower, -1.0, 1.0)) < HINGE_MIN_ANGLE:
        return None
    return unit(np.cross(lower, upper))


def find_tpose_frame(motion: HumanMotion, max_frames: int = 5) -> int | None:
    """Index of a T-pose frame among the first few (both upper arms horizontal and straight), or None."""
    need = ["left_upper_arm", "left_forearm", "left_hand", "right_upper_arm", "right_forearm", "right_hand"]
    if not all(motion.has(s) for s in need):
        return None
    for k in range(min(max_frames, motion.n_frames)):
        ok = True
        for side in ("left", "right"):
            arm = unit(motion.position(f"{side}_forearm")[k] - motion.position(f"{side}_upper_arm")[k])
            fore = unit(motion.position(f"{side}_hand")[k] - motion.position(f"{side}_forearm")[k])
            if abs(arm[2]) > 0.2 or arm @ fore < 0.94:
                ok = False
        if ok:
            return k
    return None


def resolve_reference(motion: HumanMotion, reference: int | str = "first") -> int:
    """The frame index that a calibration option names: ``"first"``, ``"tpose"`` or an integer."""
    if reference == "first":
        return 0
    if reference == "tpose":
        k = find_tpose_frame(motion)
        if k is None:
            raise InputError(motion.source, None,
                             "calibration 'tpose' asked for, but the clip has no T-pose frame")
        return k
    try:
        k = int(reference)
    except (TypeError, ValueError):
        raise InputError(motion.source, None,
                         f"calibration reference must be 'first', 'tpose' or a frame index, "
                         f"got {reference!r}") from None
    if not 0 <= k < motion.n_frames:
        raise InputError(motion.source, None,
                         f"calibration frame {k} outside the clip (0..{motion.n_frames - 1})")
    return k


def anatomical_offsets(motion: HumanMotion, reference: int = 0) -> dict[str, np.ndarray]:
    """Rest offsets (3, 3) ``C = R_source(ref)^T A(ref)`` of every segment that can be calibrated."""
    pos_ref = {s: motion.positions[reference, i] for i, s in enumerate(motion.segments)}
    frames = reference_frames(pos_ref)
    if not frames:
        return {}
    names = list(frames)
    r_ref = Rotation.from_quat(motion.orientations[reference, [motion.index(s) for s in names]]).as_matrix()
    return {seg: r_ref[i].T @ frames[seg] for i, seg in enumerate(names)}


def anatomical_rotations(motion: HumanMotion, reference: int = 0, start: int = 0, stop: int | None = None,
                         offsets: dict[str, np.ndarray] | None = None,
                         segments: list[str] | None = None) -> dict[str, np.ndarray]:
    """Anatomical world orientations (M, 3, 3) of every segment that can be calibrated.

    Args:
        motion: the captured motion (its own segment frames).
        reference: index of the calibration frame.
        start, stop: the frames wanted (default: all), so long clips can be done in chunks.
        offsets: :func:`anatomical_offsets` of the reference, when already computed.
        segments: only these segments (default: all that can be calibrated).
    """
    offsets = anatomical_offsets(motion, reference) if offsets is None else offsets
    stop = motion.n_frames if stop is None else stop
    names = [seg for seg in offsets if segments is None or seg in segments]
    if not names:
        return {}
    quats = motion.orientations[start:stop][:, [motion.index(seg) for seg in names]]       # (M, S, 4)
    r_src = Rotation.from_quat(quats.reshape(-1, 4)).as_matrix().reshape(quats.shape[0], len(names), 3, 3)
    return {seg: r_src[:, i] @ offsets[seg] for i, seg in enumerate(names)}
