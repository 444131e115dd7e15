"""The summary of a trajectory: the figures a user checks, gathered chunk by chunk.

One builder serves the conversion (in memory or streamed), the learning stage and any trajectory
in memory (:func:`summarise`). Units: mm and degrees for the soles and the ZMP, degrees for
fidelity; the ZMP margin is the signed distance of the multibody ZMP to the support polygon's
boundary (positive inside), the centre distance its distance to the polygon's centre (the point furthest
from its boundary, :func:`stabiliser.support.polygon_centre`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ik.robot import Robot
from ik.robot_cache import derived
from retarget import fidelity
from retarget.files import SpooledArray, spooled_percentile
from retarget.rotations import log3
from retarget.trajectory import Trajectory
from stabiliser.sole_contact import cop_margin
from stabiliser.support import polygon_centre, signed_distance

__all__ = ["FidelityErrors", "SpooledFidelityErrors", "SummaryBuilder", "sole_drift", "summarise"]

#: A sole carrying less than this normal force (N) is not counted as loaded (its CoP is undefined).
LOADED_NEWTONS = 1.0


class FidelityErrors:
    """Per-frame fidelity errors (deg) per descriptor, kept in memory; :meth:`report` is
    :func:`retarget.fidelity.report` of the whole clip."""

    def __init__(self):
        self.parts: dict[str, list[np.ndarray]] = {}

    def add(self, errors: dict[str, np.ndarray]) -> None:
        for name, err in errors.items():
            self.parts.setdefault(name, []).append(err)

    def report(self) -> dict[str, dict[str, float]]:
        return fidelity.report({name: np.concatenate(parts) for name, parts in self.parts.items()})


class SpooledFidelityErrors:
    """:class:`FidelityErrors` spooled to temporary files (bounded memory for long clips); the report
    has the same percentiles and the same means up to the order of summation."""

    def __init__(self):
        self.columns: dict[str, SpooledArray] = {}
        self.sums: dict[str, float] = {}

    def add(self, errors: dict[str, np.ndarray]) -> None:
        for name, err in errors.items():
            if name not in self.columns:
                self.columns[name], self.sums[name] = SpooledArray(), 0.0
            self.columns[name].append(err)
            self.sums[name] += float(np.sum(err))

    def _stats(self, names: list[str]) -> dict[str, float]:
        cols = [self.columns[k] for k in names]
        size = sum(c.n for c in cols)
        if size == 0:
            return {"mean": float("nan"), "p95": float("nan"), "frames": 0}
        return {"mean": sum(self.sums[k] for k in names) / size, "p95": spooled_percentile(cols, 95),
                "frames": int(size)}

    def report(self) -> dict[str, dict[str, float]]:
        out = {name: self._stats([name]) for name in sorted(self.columns)}
        out["arm"] = self._stats([k for k in fidelity.ARM_DESCRIPTORS if k in self.columns])
        out["overall"] = self._stats(list(self.columns))
        for column in self.columns.values():
            column.close()
        return out


def sole_drift(start: list[tuple[np.ndarray, np.ndarray]], rotations: np.ndarray,
               positions: np.ndarray) -> tuple[float, float]:
    """The largest sole displacement (mm) and rotation (deg) from the start.

    Args:
        start: per sole its (rotation (3, 3), position (3,)) at frame 0 (world).
        rotations: (S, M, 3, 3), positions: (S, M, 3) the soles over M frames (world, m).
    """
    drift_mm, drift_deg = 0.0, 0.0
    for i, (r_start, t_start) in enumerate(start):
        drift_mm = max(drift_mm, 1e3 * float(np.max(np.linalg.norm(t_start - positions[i], axis=-1))))
        angle = np.linalg.norm(log3(r_start.T @ rotations[i]), axis=-1)
        drift_deg = max(drift_deg, float(np.degrees(np.max(angle))))
    return drift_mm, drift_deg


class SummaryBuilder:
    """Accumulates a trajectory's figures chunk by chunk (:meth:`add`), then :meth:`summary`.

    Args:
        robot: the robot. fps: frames per second. polygon: (K, 2) support polygon (world, m).
        q0: (nq,) the first configuration (the soles' start height and tilt).
        errors: where fidelity errors go (:class:`FidelityErrors` or :class:`SpooledFidelityErrors`).
        splitter: the :class:`ik.contact_wrenches.ContactWrenchSplitter` whose wrenches and torques
            :meth:`add_contacts` gets (its torque limits and cones); None: no contact figures.
    """

    def __init__(self, robot: Robot, fps: float, polygon: np.ndarray, q0: np.ndarray, errors=None,
                 splitter=None):
        self.robot, self.fps, self.polygon, self.splitter = robot, fps, polygon, splitter
        self.torque_use = np.zeros(robot.n_joints)              # per joint the largest |tau| / limit
        self.torque_frames = np.zeros(robot.n_joints, dtype=int)  # per joint the frames over its limit
        self.torque_over_frames = 0
        self.cop_min = np.full(len(robot.sole_frame_ids), np.inf)
        self.split_levels = np.zeros(3, dtype=int)
        # the same polygon for every conversion of a robot that starts standing: its centre once
        key = ("polygon_centre", np.asarray(polygon, dtype=float).tobytes())
        self.centre = derived(robot, key, lambda: polygon_centre(polygon)).copy()
        self.errors = FidelityErrors() if errors is None else errors
        model = robot.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, q0)
        placements = [data.oMf[f] for f in robot.sole_frame_ids.values()]
        self.sole_start = [(m.rotation.copy(), m.translation.copy()) for m in placements]
        self.start_height = max(abs(m.translation[2]) for m in placements)
        self.start_tilt = max(np.degrees(np.linalg.norm(pin.log3(m.rotation))) for m in placements)
        self.n = 0
        self.drift_mm = self.drift_deg = 0.0
        self.margin_min, self.margin_sum, self.inside, self.margin_n = np.inf, 0.0, True, 0
        self.dist_sum, self.dist_max = 0.0, -np.inf
        self.pos_viol = self.vel_viol = 0

    def add(self, zmp: np.ndarray, joint_positions: np.ndarray, joint_velocities: np.ndarray,
            drift: tuple[float, float] = (0.0, 0.0), errors: dict[str, np.ndarray] | None = None,
            margins: np.ndarray | None = None) -> None:
        """The next frames: zmp (M, 2) m, joint positions (M, J) rad and velocities (M, J) rad/s, the
        chunk's sole drift (mm, deg) and fidelity errors (descriptor -> (M',) deg); ``margins`` (M,)
        m: the ZMP's distance inside each frame's own support polygon (a stepping trajectory: the
        grounded soles'; NaN in flight), instead of inside the one polygon."""
        robot = self.robot
        self.n += len(zmp)
        self.drift_mm, self.drift_deg = max(self.drift_mm, drift[0]), max(self.drift_deg, drift[1])
        if errors:
            self.errors.add(errors)
        margin = signed_distance(zmp, self.polygon) if margins is None else margins[np.isfinite(margins)]
        self.margin_n += len(margin)
        margin = margin if len(margin) else np.full(1, np.inf)
        self.margin_min, self.margin_sum = (min(self.margin_min, float(margin.min())),
                                            self.margin_sum + float(margin[np.isfinite(margin)].sum()))
        self.inside = self.inside and bool(np.all(margin > 0))
        dist_centre = np.linalg.norm(zmp - self.centre, axis=1)
        self.dist_sum, self.dist_max = (self.dist_sum + float(dist_centre.sum()),
                                        max(self.dist_max, float(dist_centre.max())))
        self.pos_viol += int(np.sum((joint_positions < robot.lower - 1e-9)
                                    | (joint_positions > robot.upper + 1e-9)))
        self.vel_viol += int(np.sum(np.abs(joint_velocities) > robot.velocity_limit + 1e-9))

    def add_contacts(self, wrenches: np.ndarray, torques: np.ndarray, levels: np.ndarray) -> None:
        """The next frames' sole wrenches (M, S, 6) (sole frames, N and N m), joint torques (M, J)
        N m and split feasibility levels (M,) (:class:`ik.contact_wrenches.ContactSplit`)."""
        use = np.abs(torques) / self.splitter.torque_limit
        self.torque_use = np.maximum(self.torque_use, use.max(axis=0, initial=0.0))
        over = use > 1.0 + 1e-9
        self.torque_frames += over.sum(axis=0)
        self.torque_over_frames += int(np.sum(over.any(axis=1)))
        for i, cone in enumerate(self.splitter.loose):
            loaded = wrenches[:, i, 2] > LOADED_NEWTONS
            if loaded.any():
                margins = cop_margin(wrenches[loaded, i], cone.x, cone.y)
                self.cop_min[i] = min(self.cop_min[i], float(np.min(margins)))
        self.split_levels += np.bincount(levels, minlength=3)

    def contact_figures(self) -> dict[str, Any]:
        """The torque and contact figures (empty without a splitter)."""
        if self.splitter is None:
            return {}
        names = self.robot.joint_names
        worst = int(np.argmax(self.torque_use))
        sides = list(self.robot.sole_frame_ids)
        return {
            "torque_use_max": float(self.torque_use[worst]), "torque_use_max_joint": names[worst],
            "torque_over_limit_frames": self.torque_over_frames,
            "torque_over_limit_joints": {names[j]: int(c) for j, c in enumerate(self.torque_frames) if c},
            "sole_cop_margin_min_mm": {side: 1e3 * float(m) if np.isfinite(m) else None
                                       for side, m in zip(sides, self.cop_min, strict=True)},
            "contact_split_frames": {"within_margin": int(self.split_levels[2]),
                                     "without_margin": int(self.split_levels[1]),
                                     "infeasible": int(self.split_levels[0])},
        }

    def summary(self, limited_frames: np.ndarray, elapsed: float, n_lead: int,
                relaxed: int) -> dict[str, Any]:
        """The summary dict (frames, time, soles, ZMP, limits, fidelity).

        Args:
            limited_frames: (J,) frames the limiter changed per joint. elapsed: compute time, s.
            n_lead: lead-in frames. relaxed: frames where the QP was relaxed.
        """
        n = self.n
        return {
            "frames": n, "duration_s": n / self.fps, "lead_in_frames": n_lead,
            "compute_time_s": elapsed, "realtime_factor": (n / self.fps) / max(elapsed, 1e-9),
            "sole_start_height_mm": 1e3 * self.start_height, "sole_start_tilt_deg": self.start_tilt,
            "sole_drift_mm": self.drift_mm, "sole_drift_deg": self.drift_deg,
            "zmp_margin_min_mm": 1e3 * self.margin_min,
            "zmp_margin_mean_mm": 1e3 * self.margin_sum / max(self.margin_n, 1),
            "zmp_inside_all_frames": self.inside,
            "zmp_centre_distance_mean_mm": 1e3 * self.dist_sum / n,
            "zmp_centre_distance_max_mm": 1e3 * self.dist_max,
            "position_limit_violations": self.pos_viol, "velocity_limit_violations": self.vel_viol,
            "limiter_frames": {name: int(c)
                               for name, c in zip(self.robot.joint_names, limited_frames, strict=True) if c},
            "qp_relaxed_frames": relaxed,
            **self.contact_figures(),
            "fidelity": self.errors.report(),
        }


def summarise(robot: Robot, traj: Trajectory, limited_frames: np.ndarray | None = None, elapsed: float = 0.0,
              n_lead: int = 0, relaxed: int = 0,
              errors: dict[str, np.ndarray] | None = None) -> dict[str, Any]:
    """The summary of a trajectory in memory (sole drift measured over its frames).

    Args:
        errors: fidelity errors per descriptor (deg, per frame), when there is a person to compare.
        limited_frames, elapsed, n_lead, relaxed: as :meth:`SummaryBuilder.summary` (default none).
    """
    qs = traj.configurations()
    builder = SummaryBuilder(robot, traj.fps, traj.support_polygon, qs[0])
    model, data = robot.model, robot.model.createData()
    soles = list(robot.sole_frame_ids.values())
    rotations = np.empty((len(soles), len(qs), 3, 3))
    positions = np.empty((len(soles), len(qs), 3))
    for k, q in enumerate(qs):
        pin.framesForwardKinematics(model, data, q)
        for i, f in enumerate(soles):
            rotations[i, k], positions[i, k] = data.oMf[f].rotation, data.oMf[f].translation
    builder.add(traj.zmp, traj.joint_positions, traj.joint_velocities,
                sole_drift(builder.sole_start, rotations, positions), errors)
    limited = np.zeros(robot.n_joints, dtype=int) if limited_frames is None else limited_frames
    return builder.summary(limited, elapsed, n_lead, relaxed)
