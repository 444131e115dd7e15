"""Imitation fidelity from point positions only, computed identically for the person and the robot.

Landmarks (world frame, metres, arrays (N, 3)): left/right shoulder, elbow, wrist, hip, knee, ankle.
Trunk frame per frame: z from the mid-hip point to the mid-shoulder point, y towards the left
shoulder (made perpendicular to z), x = y cross z (forward). Where a robot's shoulder landmark moves
with its first shoulder joint (TALOS: the shoulder-yaw joint swings the shoulder centre forward), the
profile names torso-fixed ``{side}_trunk_shoulder`` points for the trunk frame instead.

Descriptors, degrees:
* ``{side}_elbow_flexion``: angle between upper arm (shoulder->elbow) and forearm (elbow->wrist).
* ``{side}_arm_elevation``: angle between the upper arm and the trunk's downward axis (0 hanging).
* ``{side}_arm_azimuth``: direction of the upper arm in the trunk's horizontal plane, atan2(y, x);
  compared only on frames where both elevations exceed 30 degrees (undefined for a hanging arm).
* ``trunk_inclination``: angle of the trunk axis from the world vertical.
* ``trunk_lateral_bend``: angle of the trunk axis towards the left in the hip frontal plane.
* ``{side}_knee_flexion``: angle between thigh (hip->knee) and shank (knee->ankle).

Errors are absolute differences; per descriptor the mean and 95th percentile, and summaries:
``arm`` (elbow, elevation, azimuth of both arms), ``overall`` (every descriptor).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from retarget.rotations import unit

LANDMARKS = tuple(f"{side}_{part}" for side in ("left", "right")
                  for part in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle"))

#: Human landmark -> canonical segment whose proximal joint it is.
HUMAN_LANDMARK_SEGMENT = {
    f"{side}_{part}": f"{side}_{seg}" for side in ("left", "right")
    for part, seg in (("shoulder", "upper_arm"), ("elbow", "forearm"), ("wrist", "hand"),
                      ("hip", "thigh"), ("knee", "shank"), ("ankle", "foot"))
}

ARM_DESCRIPTORS = tuple(f"{side}_{d}" for side in ("left", "right")
                        for d in ("elbow_flexion", "arm_elevation", "arm_azimuth"))
AZIMUTH_MIN_ELEVATION = 30.0


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(unit(a) * unit(b), axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def descriptors(points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Posture descriptors (N,) in degrees from landmark positions (N, 3); missing ones are skipped."""
    p = points
    out: dict[str, np.ndarray] = {}
    have = lambda *names: all(n in p for n in names)  # noqa: E731
    if not have("left_shoulder", "right_shoulder", "left_hip", "right_hip"):
        return out
    mid_hip = 0.5 * (p["left_hip"] + p["right_hip"])
    left_sh = p.get("left_trunk_shoulder", p["left_shoulder"])
    right_sh = p.get("right_trunk_shoulder", p["right_shoulder"])
    mid_sh = 0.5 * (left_sh + right_sh)
    z = unit(mid_sh - mid_hip)
    lat = left_sh - right_sh
    y = unit(lat - z * np.sum(lat * z, axis=-1, keepdims=True))
    x = np.cross(y, z)
    up = np.array([0.0, 0.0, 1.0])
    out["trunk_inclination"] = _angle(z, np.broadcast_to(up, z.shape))
    hip_lat = unit(p["left_hip"] - p["right_hip"])
    out["trunk_lateral_bend"] = np.degrees(np.arctan2(np.sum(z * hip_lat, axis=-1), z[..., 2]))
    for side in ("left", "right"):
        s, e, w = f"{side}_shoulder", f"{side}_elbow", f"{side}_wrist"
        if have(s, e):
            arm = p[e] - p[s]
            out[f"{side}_arm_elevation"] = _angle(arm, -z)
            out[f"{side}_arm_azimuth"] = np.degrees(np.arctan2(np.sum(arm * y, -1), np.sum(arm * x, -1)))
            if w in p:
                out[f"{side}_elbow_flexion"] = _angle(arm, p[w] - p[e])
        h, k, a = f"{side}_hip", f"{side}_knee", f"{side}_ankle"
        if have(h, k, a):
            out[f"{side}_knee_flexion"] = _angle(p[k] - p[h], p[a] - p[k])
    return out


def compare(human: dict[str, np.ndarray], robot: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """Errors between human and robot descriptors.

    Returns:
        descriptor -> {"mean": deg, "p95": deg, "frames": count}, plus "arm" and "overall" summaries
        (pooled over frames of their descriptors).
    """
    return report(errors(human, robot))


def errors(human: dict[str, np.ndarray], robot: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per-frame descriptor errors (M,) in degrees (azimuths: only frames where both arms are raised).

    Frame by frame, so a long clip can be compared in chunks: concatenate the chunks' errors per
    descriptor, then :func:`report`.
    """
    dh, dr = descriptors(human), descriptors(robot)
    out: dict[str, np.ndarray] = {}
    for name in [n for n in dh if n in dr]:          # dh's order: the pooled figures sum in a fixed order
        err = np.abs(dh[name] - dr[name])
        if name.endswith("azimuth"):
            err = np.abs((dh[name] - dr[name] + 180.0) % 360.0 - 180.0)
            side = name.split("_")[0]
            ok = ((dh[f"{side}_arm_elevation"] > AZIMUTH_MIN_ELEVATION)
                  & (dr[f"{side}_arm_elevation"] > AZIMUTH_MIN_ELEVATION))
            err = err[ok]
        out[name] = err
    return out


def report(errors: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """The statistics of :func:`compare` from descriptor errors (:func:`errors`)."""
    out = {name: _stats(err) for name, err in sorted(errors.items())}
    arm = [errors[n] for n in ARM_DESCRIPTORS if n in errors]
    out["arm"] = _stats(np.concatenate(arm) if arm else np.zeros(0))
    out["overall"] = _stats(np.concatenate(list(errors.values())) if errors else np.zeros(0))
    return out


def _stats(err: np.ndarray) -> dict[str, float]:
    if err.size == 0:
        return {"mean": float("nan"), "p95": float("nan"), "frames": 0}
    return {"mean": float(np.mean(err)), "p95": float(np.percentile(err, 95)), "frames": int(err.size)}


def human_landmarks(motion) -> dict[str, np.ndarray]:
    """Landmark positions (N, 3) of a HumanMotion."""
    return {lm: motion.position(seg) for lm, seg in HUMAN_LANDMARK_SEGMENT.items() if motion.has(seg)}


def robot_landmarks(robot, configurations: np.ndarray) -> dict[str, np.ndarray]:
    """Landmark positions (N, 3) of a robot trajectory of configurations (N, nq)."""
    model = robot.model
    ids = {lm: model.getJointId(j) for lm, j in robot.profile.landmarks.items()}
    placed = joint_placements(model, configurations, list(ids.values()))
    if placed is not None:
        return {lm: placed[1][jid] for lm, jid in ids.items()}
    data = model.createData()
    out = {lm: np.empty((len(configurations), 3)) for lm in ids}
    for k, q in enumerate(configurations):
        pin.forwardKinematics(model, data, q)
        for lm, jid in ids.items():
            out[lm][k] = data.oMi[jid].translation
    return out


_AXIS = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def joint_placements(model, configurations: np.ndarray, joint_ids) -> tuple[dict, dict] | None:
    """World placements of some joints over all frames at once (batched forward kinematics).

    Args:
        model: a Pinocchio model whose joints are a free flyer (or a fixed base) and revolute
            joints about x, y or z.
        configurations: (N, nq).
        joint_ids: the joints wanted (their ancestors are computed too).

    Returns:
        (rotations, translations): joint id -> (N, 3, 3), (N, 3), world frame; or None when the
        model has other joint types (then use Pinocchio frame by frame). Equal to Pinocchio's
        ``data.oMi`` to rounding.
    """
    qs = np.asarray(configurations, dtype=float)
    n = qs.shape[0]
    need: set[int] = set()
    for jid in joint_ids:
        while jid > 0 and jid not in need:
            need.add(jid)
            jid = model.parents[jid]
    rot: dict[int, np.ndarray] = {0: np.broadcast_to(np.eye(3), (n, 3, 3))}
    pos: dict[int, np.ndarray] = {0: np.zeros((n, 3))}
    for jid in sorted(need):
        joint = model.joints[jid]
        kind = joint.shortname()
        parent = model.parents[jid]
        placement = model.jointPlacements[jid]
        r_parent = rot[parent]
        p = _apply(r_parent, placement.translation, pos[parent])
        r = r_parent if np.array_equal(placement.rotation, np.eye(3)) else r_parent @ placement.rotation
        if kind == "JointModelFreeFlyer":
            i = joint.idx_q
            x, y, z, w = (qs[:, i + 3 + c] for c in range(4))
            local = np.stack([
                np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)
            p = p + np.einsum("nij,nj->ni", r, qs[:, i:i + 3])
            r = r @ local
        elif kind in _AXIS:
            a = _AXIS[kind]
            b, c = (a + 1) % 3, (a + 2) % 3
            angle = qs[:, joint.idx_q]
            cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
            r = np.array(r, copy=True)
            col_b, col_c = r[:, :, b].copy(), r[:, :, c]
            r[:, :, b] = col_b * cos + col_c * sin
            r[:, :, c] = col_c * cos - col_b * sin
        else:
            return None
        rot[jid], pos[jid] = r, p
    return rot, pos


def _apply(r: np.ndarray, t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """p + r @ t for rotations (N, 3, 3), a fixed vector t (3,) and points p (N, 3)."""
    out = p.copy()
    for c in range(3):
        if t[c] != 0.0:
            out += r[:, :, c] * t[c]
    return out
