"""Time series a report plots, derived from a trajectory (and the capture it came from).

All arrays run over the trajectory's N frames at ``trajectory.fps`` unless said otherwise; world
frame, z up; lengths in metres unless the name says mm, angles in radians unless it says deg.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from retarget import fidelity


def sole_corners(robot, q: np.ndarray) -> dict[str, np.ndarray]:
    """Sole rectangle corners (4, 3) per side (``left``, ``right``) at configuration q (nq,), world."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    out = {}
    for side, fid in robot.sole_frame_ids.items():
        m = data.oMf[fid]
        out[side] = robot.profile.soles[side].corners() @ m.rotation.T + m.translation
    return out


def sole_drift(robot, trajectory) -> dict[str, dict[str, np.ndarray]]:
    """How far each sole moves from where it starts.

    Returns:
        side -> {"position_mm": (N,) distance of the sole frame origin from frame 0, mm;
        "rotation_deg": (N,) angle of the sole frame's rotation from frame 0, degrees}.
    """
    model = robot.model
    data = model.createData()
    qs = trajectory.configurations()
    start: dict[str, pin.SE3] = {}
    out = {side: {"position_mm": np.empty(len(qs)), "rotation_deg": np.empty(len(qs))}
           for side in robot.sole_frame_ids}
    for k, q in enumerate(qs):
        pin.framesForwardKinematics(model, data, q)
        for side, fid in robot.sole_frame_ids.items():
            m = data.oMf[fid]
            if k == 0:
                start[side] = m.copy()
            out[side]["position_mm"][k] = 1e3 * np.linalg.norm(m.translation - start[side].translation)
            angle = np.linalg.norm(pin.log3(start[side].rotation.T @ m.rotation))
            out[side]["rotation_deg"][k] = np.degrees(angle)
    return out


def velocity_usage(robot, trajectory) -> np.ndarray:
    """(N, J) |joint velocity| / URDF velocity limit (NaN where a joint has no limit)."""
    limit = np.where(robot.velocity_limit > 0, robot.velocity_limit, np.nan)
    return np.abs(trajectory.joint_velocities) / limit


def limit_clearance(robot, trajectory) -> np.ndarray:
    """(J,) smallest distance of each joint to its nearer position limit over the clip, rad (< 0: outside)."""
    q = trajectory.joint_positions
    return np.minimum(q - robot.lower, robot.upper - q).min(axis=0)


def inset_polygon(polygon: np.ndarray, margin: float) -> np.ndarray | None:
    """The convex polygon (K, 2, counter-clockwise) shrunk by ``margin`` (m); ``None`` if nothing is left."""
    a = np.asarray(polygon, dtype=float)
    edge = np.roll(a, -1, axis=0) - a
    normal = np.column_stack([edge[:, 1], -edge[:, 0]])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    offset = np.sum(normal * a, axis=1) - margin
    out = []
    k = len(a)
    for i in range(k):
        j = (i + 1) % k  # vertex between edge i and edge j
        m = np.vstack([normal[i], normal[j]])
        if abs(np.linalg.det(m)) < 1e-12:
            continue
        out.append(np.linalg.solve(m, [offset[i], offset[j]]))
    pts = np.array(out)
    if len(pts) < 3 or np.any(pts @ normal.T > offset + 1e-9):
        return None
    return pts


@dataclass(frozen=True)
class DescriptorSeries:
    """One fidelity descriptor over the captured part of the clip.

    Attributes:
        time: (M,) s on the trajectory's clock (the lead-in excluded).
        human, robot: (M,) degrees; NaN where undefined (azimuth of a hanging arm).
    """

    time: np.ndarray
    human: np.ndarray
    robot: np.ndarray

    def error(self) -> np.ndarray:
        """(M,) absolute difference, degrees (wrapped for angles of direction), NaN where undefined."""
        return np.abs((self.human - self.robot + 180.0) % 360.0 - 180.0)


def fidelity_series(robot, trajectory, motion) -> dict[str, DescriptorSeries]:
    """Human and robot posture descriptors (:mod:`retarget.fidelity`) per frame, per descriptor.

    Azimuths are NaN on frames where either arm elevation is below
    ``retarget.fidelity.AZIMUTH_MIN_ELEVATION`` (the comparison the summary makes).
    """
    lead = int(trajectory.metadata.get("lead_in_frames", 0))
    dropped = int(trajectory.metadata.get("summary", {}).get("dropped_leading_frames", 0))
    human = fidelity.descriptors(fidelity.human_landmarks(motion.slice(dropped)))
    rob = fidelity.descriptors(fidelity.robot_landmarks(robot, trajectory.configurations()[lead:]))
    m = min(trajectory.n_frames - lead, motion.n_frames - dropped)
    time = (lead + np.arange(m)) / trajectory.fps
    out = {}
    for name in sorted(human.keys() & rob.keys()):
        h, r = human[name][:m].astype(float).copy(), rob[name][:m].astype(float).copy()
        if name.endswith("azimuth"):
            side = name.split("_")[0]
            low = ((human[f"{side}_arm_elevation"][:m] <= fidelity.AZIMUTH_MIN_ELEVATION)
                   | (rob[f"{side}_arm_elevation"][:m] <= fidelity.AZIMUTH_MIN_ELEVATION))
            h[low], r[low] = np.nan, np.nan
        out[name] = DescriptorSeries(time, h, r)
    return out
