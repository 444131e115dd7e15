"""convert(): the stages wired together.

HumanMotion -> calibration (anatomical frames) -> mapping (chain angles) -> Kalman smoothing ->
lead-in from the standing configuration -> safety limiter -> balanced two-task IK (or, with
``stabilise=False``, the kinematic result) -> Trajectory with the multibody ZMP and a summary.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation, Slerp

from ik.balance import BalanceOptions, sole_polygon, track
from ik.robot import Robot, load_robot
from retarget import fidelity
from retarget.calibration import anatomical_rotations, find_tpose_frame, resolve_reference
from retarget.errors import OptionError
from retarget.limiter import DEFAULT_MARGIN, DEFAULT_VELOCITY_FACTOR, DEFAULT_ZONE, JointLimits, limit
from retarget.mapping import chain_models, decompose
from retarget.motion import HumanMotion, resample
from retarget.smoothing import DEFAULT_MEASUREMENT_STD, smooth_causal, smooth_offline
from retarget.stepping import foot_motion
from retarget.trajectory import Trajectory
from stabiliser.lipm import LipmGains
from stabiliser.support import polygon_centre, signed_distance
from stabiliser.zmp import finite_difference_motion, trajectory_zmp

__version__ = "0.1.0"

STEPPING_MESSAGE = "stepping detected: feet held fixed, lower-body motion not imitated"


@dataclass
class ConvertOptions:
    """Options of :func:`convert` (defaults are the documented ones).

    Attributes:
        solver: ``"qp"`` (default: limits by construction) or ``"pinv"`` (the paper's eq. 13).
        stabilise: run the balance stage; False gives the kinematic result (base placed so the lower
            sole rests on z = 0).
        calibration: ``"auto"`` (a T-pose frame at the start if there is one, else the first frame),
            ``"first"``, ``"tpose"`` or a frame index.
        smoothing: ``"offline"`` (Kalman + RTS) or ``"causal"``; kalman_model ``"cv"`` or ``"ca"``.
        measurement_std: Kalman measurement noise, rad.
        velocity_factor: limiter speed = this x URDF velocity limit.
        limit_zone: limiter deceleration zone, rad.  limit_margin: rad inside the URDF limits.
        lead_in: seconds of blend from the standing configuration into the first captured posture.
        output_fps: the trajectory's rate (default: the capture's). The capture is resampled first
            (positions linearly, orientations by slerp), so every stage runs at this rate; robot
            controllers usually want 100 Hz or more, and fast motion captured at 30 fps is tracked
            and balanced more accurately at a higher rate.
        lead_out: seconds the last captured posture is held at the end, so the robot comes to rest
            (a trajectory that stops mid-motion cannot be played to its end balanced).
        gamma, k_xi: stabiliser gains (1/s); variable_height: LIPM with variable CoM height.
    """

    solver: str = "qp"
    stabilise: bool = True
    calibration: str | int = "auto"
    smoothing: str = "offline"
    kalman_model: str = "cv"
    measurement_std: float = DEFAULT_MEASUREMENT_STD
    velocity_factor: float = DEFAULT_VELOCITY_FACTOR
    limit_zone: float = DEFAULT_ZONE
    limit_margin: float = DEFAULT_MARGIN
    lead_in: float = 1.0
    lead_out: float = 0.5
    output_fps: float | None = None
    gamma: float = 0.5
    k_xi: float = 4.0
    variable_height: bool = False

    def validate(self) -> None:
        if self.solver not in ("qp", "pinv"):
            raise OptionError(f"unknown solver {self.solver!r} (use qp or pinv)")
        if self.smoothing not in ("offline", "causal"):
            raise OptionError(f"unknown smoothing {self.smoothing!r} (use offline or causal)")
        if self.kalman_model not in ("cv", "ca"):
            raise OptionError(f"unknown Kalman model {self.kalman_model!r} (use cv or ca)")
        if not self.lead_in >= 0:
            raise OptionError(f"lead-in must be >= 0 s, got {self.lead_in}")
        if self.output_fps is not None and not (np.isfinite(self.output_fps) and 1.0 <= self.output_fps <= 2000.0):
            raise OptionError(f"output fps must be between 1 and 2000, got {self.output_fps}")
        if not self.lead_out >= 0:
            raise OptionError(f"lead-out must be >= 0 s, got {self.lead_out}")
        if not self.measurement_std > 0:
            raise OptionError(f"measurement noise must be > 0, got {self.measurement_std}")
        if not 0 < self.velocity_factor <= 1:
            raise OptionError(f"velocity factor must be in (0, 1], got {self.velocity_factor}")
        if not self.limit_zone > 0:
            raise OptionError(f"limit zone must be > 0 rad, got {self.limit_zone}")
        if self.gamma < 0 or self.k_xi < 0:
            raise OptionError("stabiliser gains must be >= 0")


@dataclass
class JointTargets:
    """Mapped robot joint targets for a clip.

    Attributes:
        angles: (N, J) rad (standing values for joints no chain drives).
        valid: (N, J) bool, measured (False: predicted/held).
        held: chain name -> reason, for chains that hold the standing posture.
        reference_frame: the calibration frame.
        base_rotation: (N, 3, 3) base orientation reference (world).
        base_position: (N, 3) scaled pelvis trajectory (the base reference), m.
        stepping: whether the clip steps (legs then held).
    """

    angles: np.ndarray
    valid: np.ndarray
    held: dict[str, str]
    reference_frame: int
    base_rotation: np.ndarray
    base_position: np.ndarray
    stepping: bool
    foot_displacement: float = 0.0
    warnings: list[str] = field(default_factory=list)


def map_motion(motion: HumanMotion, robot: Robot, calibration: str | int = "auto") -> JointTargets:
    """Calibrate and map a clip to robot joint targets (no smoothing or limiting yet)."""
    ref = _reference_frame(motion, calibration)
    anat = anatomical_rotations(motion, ref)
    n = motion.n_frames
    standing = robot.joint_positions(robot.q_standing)
    angles = np.tile(standing, (n, 1))
    valid = np.ones((n, robot.n_joints), dtype=bool)
    held: dict[str, str] = {}
    feet = foot_motion(motion)
    warnings = []
    if feet.stepping:
        warnings.append(STEPPING_MESSAGE)
    leg_joints = set(robot.profile.groups.get("legs", []))
    for chain in chain_models(robot):
        spec = chain.spec
        missing = [s for s in (spec.parent_segment, spec.child_segment) if s not in anat]
        if missing:
            held[spec.name] = f"segments {missing} missing from the clip"
            continue
        if feet.stepping and set(spec.joints) & leg_joints:
            held[spec.name] = "stepping: lower body held at the standing posture"
            continue
        rel = np.swapaxes(anat[spec.parent_segment], -1, -2) @ anat[spec.child_segment]
        q = decompose(rel, chain)
        if spec.relative:
            q = standing[chain.joints] + (q - q[ref])
        angles[:, chain.joints] = q
        ok = motion.valid[:, motion.index(spec.parent_segment)] & motion.valid[:, motion.index(spec.child_segment)]
        valid[:, chain.joints] = ok[:, None]
    joints_of = {spec.name: spec.joints for spec in robot.profile.chains}
    for name, reason in held.items():
        if not reason.startswith("stepping"):
            warnings.append(f"chain {name} ({', '.join(joints_of[name])}) held at the standing posture: {reason}")
    # base references: pelvis rotation relative to the calibration frame; scaled pelvis path
    if "pelvis" in anat and not feet.stepping:
        rel = anat["pelvis"] @ anat["pelvis"][ref].T
        base_rot = rel @ _standing_base_rotation(robot)
    else:
        base_rot = np.tile(_standing_base_rotation(robot), (n, 1, 1))
    scale = robot.leg_length() / _human_leg_length(motion)
    pelvis = motion.position("pelvis")
    base_pos = robot.q_standing[:3] + scale * (pelvis - pelvis[ref])
    return JointTargets(angles, valid, held, ref, base_rot, base_pos, feet.stepping, feet.max_displacement, warnings)


def _reference_frame(motion: HumanMotion, calibration: str | int) -> int:
    if calibration == "auto":
        k = find_tpose_frame(motion, max_frames=2)
        return 0 if k is None else k
    return resolve_reference(motion, calibration)


def _standing_base_rotation(robot: Robot) -> np.ndarray:
    return pin.Quaternion(robot.q_standing[6], *robot.q_standing[3:6]).toRotationMatrix()


def _human_leg_length(motion: HumanMotion) -> float:
    lengths = []
    for side in ("left", "right"):
        segs = [f"{side}_thigh", f"{side}_shank", f"{side}_foot"]
        if all(motion.has(s) for s in segs):
            p = [motion.position(s) for s in segs]
            lengths.append(np.median(np.linalg.norm(p[1] - p[0], axis=1) + np.linalg.norm(p[2] - p[1], axis=1)))
    if not lengths:
        return 0.85  # an adult's leg, when the clip has no legs (upper-body trackers)
    return float(np.mean(lengths))


def _smoothstep(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n + 1)[:-1] if n > 0 else np.zeros(0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _leading_tpose(motion: HumanMotion, ref: int, calibration) -> int:
    """Frames to drop at the start: a converter's T-pose frame followed by a jump into the capture."""
    if calibration != "auto" or ref != 0 or motion.n_frames < 3:
        return 0
    if find_tpose_frame(motion, max_frames=1) != 0:
        return 0
    jump = np.max(np.linalg.norm(motion.positions[1] - motion.positions[0], axis=-1))
    typical = np.median(np.max(np.linalg.norm(np.diff(motion.positions[1:], axis=0), axis=-1), axis=-1))
    return 1 if jump > 10 * max(typical, 1e-4) else 0


def convert(motion: HumanMotion, robot: str | Robot = "talos", progress: Callable[[str, int, int], None] | None = None,
            urdf: str | None = None, profile: str | None = None, **options: Any) -> Trajectory:
    """Convert captured human motion into a balanced, limit-safe robot trajectory.

    Args:
        motion: the clip (:func:`retarget.load_motion`).
        robot: a bundled robot name (``talos``, ``g1``) or a loaded :class:`ik.robot.Robot`.
        progress: optional callback (stage, done, total).
        urdf, profile: any other robot (``--urdf/--profile``).
        **options: fields of :class:`ConvertOptions`.

    Returns:
        The :class:`Trajectory`; ``trajectory.metadata["summary"]`` holds the figures
        (:func:`summarise`).
    """
    try:
        opts = ConvertOptions(**options)
    except TypeError as exc:
        raise OptionError(str(exc)) from None
    opts.validate()
    started = time.perf_counter()
    rob = robot if isinstance(robot, Robot) else load_robot(robot, urdf=urdf, profile=profile)
    if opts.output_fps is not None:
        motion = resample(motion, opts.output_fps)
    clock = {"load_robot": time.perf_counter() - started}
    mark = time.perf_counter()
    targets = map_motion(motion, rob, opts.calibration)
    clock["map"] = time.perf_counter() - mark
    mark = time.perf_counter()
    drop = _leading_tpose(motion, targets.reference_frame, opts.calibration)
    fps = motion.fps
    sl = slice(drop, None)
    angles, valid = targets.angles[sl], targets.valid[sl]
    smooth = smooth_offline if opts.smoothing == "offline" else smooth_causal
    smoothed = smooth(angles, fps, valid, model=opts.kalman_model, measurement_std=opts.measurement_std)
    clock["smooth"] = time.perf_counter() - mark
    mark = time.perf_counter()
    # lead-in from standing
    standing = rob.joint_positions(rob.q_standing)
    n_lead = int(round(opts.lead_in * fps))
    s = _smoothstep(n_lead)[:, None]
    lead = standing + s * (smoothed.positions[0] - standing)
    n_out = int(round(opts.lead_out * fps))
    hold = np.tile(smoothed.positions[-1], (n_out, 1))
    joint_path = np.vstack([lead, smoothed.positions, hold])
    limits = JointLimits.from_model(rob.lower, rob.upper, rob.velocity_limit, opts.velocity_factor, opts.limit_margin)
    limited = limit(joint_path, fps, limits, zone=opts.limit_zone, start=np.clip(standing, limits.lower, limits.upper))
    clock["limit"] = time.perf_counter() - mark
    mark = time.perf_counter()
    base_rot_clip = targets.base_rotation[sl]
    r0 = _standing_base_rotation(rob)
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([r0, base_rot_clip[0]])))
    base_rot = np.concatenate([slerp(s[:, 0]).as_matrix(), base_rot_clip, np.tile(base_rot_clip[-1], (n_out, 1, 1))])
    n_total = joint_path.shape[0]
    if progress:
        progress("map", 1, 1)

    if opts.stabilise:
        balance = BalanceOptions(solver=opts.solver, lipm=LipmGains(opts.gamma, opts.k_xi, variable_height=opts.variable_height))
        cb = (lambda done: progress("balance", done, n_total)) if progress else None
        result = track(rob, limited.positions, limited.velocities, fps, base_orientations=base_rot, options=balance,
                       progress=cb)
        configurations = result.configurations
        polygon, relaxed = result.support_polygon, result.relaxed_frames
        shortfalls = result.margin_shortfalls
    else:
        base_pos = np.vstack([np.tile(rob.q_standing[:3], (n_lead, 1)), targets.base_position[sl],
                              np.tile(targets.base_position[-1], (n_out, 1))])
        configurations = _kinematic_configurations(rob, limited.positions, base_pos, base_rot)
        polygon, relaxed, shortfalls = sole_polygon(rob, configurations[0]), 0, 0
    clock["balance" if opts.stabilise else "kinematic"] = time.perf_counter() - mark
    mark = time.perf_counter()

    zmp = trajectory_zmp(rob.model, configurations, fps)
    velocities, _ = finite_difference_motion(rob.model, configurations, fps)
    data = rob.model.createData()
    com = np.array([pin.centerOfMass(rob.model, data, q) for q in configurations])
    traj = Trajectory(
        fps=fps, robot=rob.name, joint_names=list(rob.joint_names), base_position=configurations[:, :3].copy(),
        base_orientation=configurations[:, 3:7].copy(), joint_positions=rob.joint_positions(configurations).copy(),
        joint_velocities=velocities[:, rob.idx_v].copy(), com=com, zmp=zmp, support_polygon=polygon, metadata={})
    human = fidelity.human_landmarks(motion.slice(drop))
    robot_points = fidelity.robot_landmarks(rob, configurations[n_lead:n_lead + len(smoothed.positions)])
    fid = fidelity.compare(human, robot_points)
    clock["evaluate"] = time.perf_counter() - mark
    elapsed = time.perf_counter() - started
    summary = summarise(rob, traj, limited.limited_frames, fid, elapsed, n_lead, relaxed)
    summary["stage_seconds"] = clock
    summary["zmp_margin_shortfall_frames"] = shortfalls
    summary["warnings"] = targets.warnings
    summary["held_chains"] = targets.held
    summary["stepping"] = targets.stepping
    summary["dropped_leading_frames"] = drop
    traj.metadata = {
        "source": motion.source, "tool": "humanoid-retarget", "tool_version": __version__,
        "options": asdict(opts), "lead_in_frames": n_lead, "lead_out_frames": n_out,
        "calibration_frame": targets.reference_frame,
        "summary": summary,
    }
    return traj


def _kinematic_configurations(robot: Robot, joints: np.ndarray, base_pos: np.ndarray, base_rot: np.ndarray) -> np.ndarray:
    """Configurations with the base on the scaled pelvis path, lifted so the lower sole is on z = 0."""
    model = robot.model
    data = model.createData()
    qs = np.empty((len(joints), model.nq))
    for k in range(len(joints)):
        q = robot.q_standing.copy()
        q[:3] = base_pos[k]
        q[3:7] = Rotation.from_matrix(base_rot[k]).as_quat()
        q[robot.idx_q] = joints[k]
        pin.framesForwardKinematics(model, data, q)
        lowest = np.inf
        for side, fid in robot.sole_frame_ids.items():
            m = data.oMf[fid]
            corners = robot.profile.soles[side].corners() @ m.rotation.T + m.translation
            lowest = min(lowest, corners[:, 2].min())
        q[2] -= lowest
        qs[k] = q
    return qs


def summarise(robot: Robot, traj: Trajectory, limited_frames: np.ndarray, fid: dict, elapsed: float,
              n_lead: int, relaxed: int) -> dict[str, Any]:
    """The figures a user checks: drift, ZMP margin, limit events, fidelity, time."""
    model = robot.model
    data = model.createData()
    qs = traj.configurations()
    pin.framesForwardKinematics(model, data, qs[0])
    start = {s: data.oMf[f].copy() for s, f in robot.sole_frame_ids.items()}
    start_height = max(abs(m.translation[2]) for m in start.values())
    start_tilt = max(np.degrees(np.linalg.norm(pin.log3(m.rotation))) for m in start.values())
    drift_mm, drift_deg = 0.0, 0.0
    for q in qs:
        pin.framesForwardKinematics(model, data, q)
        for s, f in robot.sole_frame_ids.items():
            err = pin.log6(start[s].actInv(data.oMf[f])).vector
            drift_mm = max(drift_mm, 1e3 * float(np.linalg.norm(start[s].translation - data.oMf[f].translation)))
            drift_deg = max(drift_deg, float(np.degrees(np.linalg.norm(err[3:]))))
    margin = signed_distance(traj.zmp, traj.support_polygon)
    centre = polygon_centre(traj.support_polygon)
    dist_centre = np.linalg.norm(traj.zmp - centre, axis=1)
    q_j = traj.joint_positions
    pos_viol = int(np.sum((q_j < robot.lower - 1e-9) | (q_j > robot.upper + 1e-9)))
    vel_viol = int(np.sum(np.abs(traj.joint_velocities) > robot.velocity_limit + 1e-9))
    return {
        "frames": traj.n_frames, "duration_s": traj.n_frames / traj.fps, "lead_in_frames": n_lead,
        "compute_time_s": elapsed, "realtime_factor": (traj.n_frames / traj.fps) / max(elapsed, 1e-9),
        "sole_start_height_mm": 1e3 * start_height, "sole_start_tilt_deg": start_tilt,
        "sole_drift_mm": drift_mm, "sole_drift_deg": drift_deg,
        "zmp_margin_min_mm": 1e3 * float(margin.min()), "zmp_margin_mean_mm": 1e3 * float(margin.mean()),
        "zmp_inside_all_frames": bool(np.all(margin > 0)),
        "zmp_centre_distance_mean_mm": 1e3 * float(dist_centre.mean()),
        "zmp_centre_distance_max_mm": 1e3 * float(dist_centre.max()),
        "position_limit_violations": pos_viol, "velocity_limit_violations": vel_viol,
        "limiter_frames": {n: int(c) for n, c in zip(robot.joint_names, limited_frames, strict=True) if c},
        "qp_relaxed_frames": relaxed,
        "fidelity": fid,
    }
