"""convert(): the stages wired together.

HumanMotion -> calibration (anatomical frames) -> mapping (chain angles) -> Kalman smoothing ->
lead-in from the standing configuration -> safety limiter -> balanced two-task IK (or, with
``stabilise=False``, the kinematic result) -> Trajectory with the multibody ZMP and a summary.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation, Slerp

from ik.balance import BalanceOptions, BalanceTracker, sole_polygon
from ik.robot import Robot, load_robot
from retarget import fidelity
from retarget.calibration import anatomical_offsets, anatomical_rotations, find_tpose_frame, resolve_reference
from retarget.errors import OptionError
from retarget.limiter import DEFAULT_MARGIN, DEFAULT_VELOCITY_FACTOR, DEFAULT_ZONE, JointLimits, Limiter
from retarget.mapping import chain_models, decompose
from retarget.motion import HumanMotion, resample
from retarget.rotations import log3
from retarget.smoothing import DEFAULT_MEASUREMENT_STD, smooth_causal, smooth_offline_chunks
from retarget.stepping import foot_motion
from retarget.trajectory import Trajectory
from stabiliser.lipm import LipmGains
from stabiliser.support import polygon_centre, signed_distance
from stabiliser.zmp import trajectory_dynamics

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


#: Frames per chunk of the bounded-memory stages (mapping, smoothing, limiting, balance, evaluation).
CHUNK_FRAMES = 8192


def map_motion(motion: HumanMotion, robot: Robot, calibration: str | int = "auto",
               chunk: int = CHUNK_FRAMES) -> JointTargets:
    """Calibrate and map a clip to robot joint targets (no smoothing or limiting yet).

    The frames are mapped ``chunk`` at a time (each chain's angles kept continuous across chunks),
    so the intermediate rotations take memory for one chunk, not for the clip.
    """
    ref = _reference_frame(motion, calibration)
    offsets = anatomical_offsets(motion, ref)
    n = motion.n_frames
    standing = robot.joint_positions(robot.q_standing)
    angles = np.tile(standing, (n, 1))
    valid = np.ones((n, robot.n_joints), dtype=bool)
    feet = foot_motion(motion)
    active, held, warnings = _active_chains(robot, offsets, feet.stepping)
    for chain in active:
        spec = chain.spec
        ok = motion.valid[:, motion.index(spec.parent_segment)] & motion.valid[:, motion.index(spec.child_segment)]
        valid[:, chain.joints] = ok[:, None]
    # base references: pelvis rotation relative to the calibration frame; scaled pelvis path
    pelvis_base = "pelvis" in offsets and not feet.stepping
    r_base = _standing_base_rotation(robot)
    base_rot = np.empty((n, 3, 3)) if pelvis_base else np.tile(r_base, (n, 1, 1))
    pelvis_ref = anatomical_rotations(motion, ref, ref, ref + 1, offsets, ["pelvis"])["pelvis"][0] if pelvis_base else None
    needed = sorted({s for c in active for s in (c.spec.parent_segment, c.spec.child_segment)}
                    | ({"pelvis"} if pelvis_base else set()))
    previous: dict[str, np.ndarray | None] = {c.name: None for c in active}
    for start in range(0, n, max(int(chunk), 1)):
        stop = min(n, start + max(int(chunk), 1))
        anat = anatomical_rotations(motion, ref, start, stop, offsets, needed)
        for chain in active:
            spec = chain.spec
            rel = np.swapaxes(anat[spec.parent_segment], -1, -2) @ anat[spec.child_segment]
            q = decompose(rel, chain, previous[chain.name])
            angles[start:stop, chain.joints] = q
            previous[chain.name] = q[-1]
        if pelvis_base:
            base_rot[start:stop] = (anat["pelvis"] @ pelvis_ref.T) @ r_base
    for chain in active:
        if chain.spec.relative:
            at_ref = angles[ref, chain.joints].copy()
            angles[:, chain.joints] = standing[chain.joints] + (angles[:, chain.joints] - at_ref)
    scale = robot.leg_length() / _human_leg_length(motion)
    pelvis = motion.position("pelvis")
    base_pos = robot.q_standing[:3] + scale * (pelvis - pelvis[ref])
    return JointTargets(angles, valid, held, ref, base_rot, base_pos, feet.stepping, feet.max_displacement, warnings)


def _balance_options(opts: ConvertOptions) -> BalanceOptions:
    return BalanceOptions(solver=opts.solver, lipm=LipmGains(opts.gamma, opts.k_xi, variable_height=opts.variable_height))


def _limit_chunk(limiter, path: np.ndarray, a: int) -> tuple[np.ndarray, np.ndarray]:
    """Limited positions and velocities (n, J) of the joint path's chunk that starts at frame ``a``
    (frame 0 is the limiter's start, clamped into the limits)."""
    positions = np.empty_like(path)
    velocities = np.zeros_like(path)
    i0 = 0
    if a == 0:
        limiter.limited_frames += np.abs(limiter.position - path[0]) > 1e-12
        positions[0] = limiter.position
        i0 = 1
    positions[i0:], velocities[i0:] = limiter.run(path[i0:])
    return positions, velocities


class _ChunkedBalance:
    """:func:`ik.balance.track` across chunks: step k imitates the limited posture of frame k-1 with
    the velocity that leads into frame k; the tracker is created on frame 0 (standing legs, the
    first limited posture) and runs each chunk as one block (:meth:`ik.balance.BalanceTracker.run`)."""

    def __init__(self, robot: Robot, fps: float, options: BalanceOptions, progress, n_total: int):
        self.robot, self.fps, self.options, self.progress, self.n_total = robot, fps, options, progress, n_total
        self.tracker: BalanceTracker | None = None
        self.previous: np.ndarray | None = None      # the limited posture of the frame before the chunk

    def run(self, a: int, positions: np.ndarray, velocities: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """Configurations (n, nq) of frames a .. a+n-1 from their limited positions and velocities
        (n, J) and base orientations (n, 3, 3)."""
        robot = self.robot
        out = np.empty((len(positions), robot.model.nq))
        first = 0
        if a == 0:
            q = robot.q_standing.copy()
            q[robot.idx_q] = positions[0]
            self.tracker = BalanceTracker(robot, self.fps, q, self.options, rot[0])
            out[0] = self.tracker.q
            self.previous, first = positions[0], 1
        if first < len(positions):
            # row j of the block: frame a+first+j-1 (row 0: the current state); the last target is
            # not used (it would lead into the next chunk's first frame)
            targets = np.vstack([self.previous[None], positions[first:-1], positions[-1:]])
            vel = np.vstack([velocities[:1], velocities[first:]])
            rots = np.concatenate([rot[:1], rot[first:]])
            done = a + first - 1
            report = None if self.progress is None else (lambda k: self.progress("balance", done + k, self.n_total))
            qs, _, _ = self.tracker.run(targets, vel, rots, report)
            out[first:] = qs[1:]
        self.previous = positions[-1]
        return out


def _active_chains(robot: Robot, offsets: dict, stepping: bool) -> tuple[list, dict[str, str], list[str]]:
    """The chains the clip drives, the held ones with the reason, and the warnings to report.

    A chain is held at the standing posture when a segment it needs is missing from the clip
    (``offsets``: the anatomical offsets of the segments present), or when the clip steps and the
    chain moves the legs.
    """
    held: dict[str, str] = {}
    warnings = [STEPPING_MESSAGE] if stepping else []
    leg_joints = set(robot.profile.groups.get("legs", []))
    active = []
    for chain in chain_models(robot):
        spec = chain.spec
        missing = [s for s in (spec.parent_segment, spec.child_segment) if s not in offsets]
        if missing:
            held[spec.name] = f"segments {missing} missing from the clip"
        elif stepping and set(spec.joints) & leg_joints:
            held[spec.name] = "stepping: lower body held at the standing posture"
        else:
            active.append(chain)
    joints_of = {spec.name: spec.joints for spec in robot.profile.chains}
    for name, reason in held.items():
        if not reason.startswith("stepping"):
            warnings.append(f"chain {name} ({', '.join(joints_of[name])}) held at the standing posture: {reason}")
    return active, held, warnings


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
    # the largest joint displacement of every frame step after the first, in chunks (bounded memory)
    steps = np.empty(motion.n_frames - 2)
    for a in range(1, motion.n_frames - 1, CHUNK_FRAMES):
        b = min(a + CHUNK_FRAMES, motion.n_frames - 1)
        steps[a - 1:b - 1] = np.max(np.linalg.norm(motion.positions[a + 1:b + 1] - motion.positions[a:b], axis=-1), axis=-1)
    typical = np.median(steps)
    return 1 if jump > 10 * max(typical, 1e-4) else 0


def convert(motion: HumanMotion, robot: str | Robot = "talos", progress: Callable[[str, int, int], None] | None = None,
            urdf: str | None = None, profile: str | None = None, chunk_frames: int = CHUNK_FRAMES,
            **options: Any) -> Trajectory:
    """Convert captured human motion into a balanced, limit-safe robot trajectory.

    Args:
        motion: the clip (:func:`retarget.load_motion`).
        robot: a bundled robot name (``talos``, ``g1``) or a loaded :class:`ik.robot.Robot`.
        progress: optional callback (stage, done, total).
        urdf, profile: any other robot (``--urdf/--profile``).
        chunk_frames: frames per chunk. Every stage runs chunk by chunk (mapping, offline
            smoothing with a lookahead, limiter, balance tracker and evaluation carry their state
            across chunks), so the working memory beyond the clip, the mapped targets (about 400
            bytes a frame) and the result (about 600) is bounded by the chunk; the result equals
            the whole-clip computation to rounding (smoothing: 1e-9 rad; tests/test_pipeline.py).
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
    chunk_frames = max(int(chunk_frames), 2)
    started = time.perf_counter()
    rob = robot if isinstance(robot, Robot) else load_robot(robot, urdf=urdf, profile=profile)
    if opts.output_fps is not None:
        motion = resample(motion, opts.output_fps)
    clock = {"load_robot": time.perf_counter() - started, "map": 0.0, "smooth": 0.0, "limit": 0.0,
             "balance" if opts.stabilise else "kinematic": 0.0, "evaluate": 0.0}
    mark = time.perf_counter()
    targets = map_motion(motion, rob, opts.calibration, chunk_frames)
    clock["map"] = time.perf_counter() - mark
    drop = _leading_tpose(motion, targets.reference_frame, opts.calibration)
    fps = motion.fps
    n_clip = motion.n_frames - drop
    standing = rob.joint_positions(rob.q_standing)
    n_lead = int(round(opts.lead_in * fps))
    n_out = int(round(opts.lead_out * fps))
    n_total = n_lead + n_clip + n_out
    limits = JointLimits.from_model(rob.lower, rob.upper, rob.velocity_limit, opts.velocity_factor, opts.limit_margin)
    limiter = Limiter(np.clip(standing, limits.lower, limits.upper), fps, limits, opts.limit_zone)
    base_rot_clip = targets.base_rotation[drop:]
    r0 = _standing_base_rotation(rob)
    s_lead = _smoothstep(n_lead)
    lead_rot = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([r0, base_rot_clip[0]])))(s_lead).as_matrix()
    base_pos_clip = targets.base_position[drop:]

    def base_piece(arr_lead, arr_clip, a: int, b: int) -> np.ndarray:
        """Frames [a, b) of the output timeline of a clip quantity: lead-in, clip, held end."""
        k = np.arange(a, b)
        idx = np.clip(k - n_lead, 0, n_clip - 1)
        out = arr_clip[idx]
        if a < n_lead:
            out[:n_lead - a] = arr_lead[a:min(b, n_lead)]
        return out

    lead_pos = np.tile(rob.q_standing[:3], (n_lead, 1))
    # the result, kept compact: the configurations are split into the trajectory's arrays as they come
    poses = _Poses(rob, n_total)
    polygon = None
    balancer = _ChunkedBalance(rob, fps, _balance_options(opts), progress, n_total)
    stage = "balance" if opts.stabilise else "kinematic"
    for a, path in _joint_path(targets.angles[drop:], targets.valid[drop:], fps, opts, standing, n_lead, n_out,
                               chunk_frames, clock):
        mark = time.perf_counter()
        b = a + path.shape[0]
        positions, velocities = _limit_chunk(limiter, path, a)
        rot = base_piece(lead_rot, base_rot_clip, a, b)
        clock["limit"] += time.perf_counter() - mark
        if a == 0 and progress:
            progress("map", 1, 1)
        mark = time.perf_counter()
        if opts.stabilise:
            poses.put(slice(a, b), balancer.run(a, positions, velocities, rot))
        else:
            poses.put(slice(a, b), _kinematic_configurations(rob, positions, base_piece(lead_pos, base_pos_clip, a, b), rot))
        clock[stage] += time.perf_counter() - mark
    # the mapped targets are done with: release them before the evaluation (long clips)
    del base_rot_clip, base_pos_clip, positions, velocities, path, rot
    targets = replace(targets, angles=None, valid=None, base_rotation=None, base_position=None)
    if opts.stabilise:
        tracker = balancer.tracker
        polygon, relaxed, shortfalls = tracker.polygon, tracker.relaxed_frames, tracker.margin_shortfalls
    else:
        polygon, relaxed, shortfalls = sole_polygon(rob, poses.get(0, 1)[0]), 0, 0
    mark = time.perf_counter()
    traj, fid, drift = _evaluate(rob, motion, poses, fps, polygon, drop, n_lead, n_clip, chunk_frames)
    clock["evaluate"] = time.perf_counter() - mark
    elapsed = time.perf_counter() - started
    summary = summarise(rob, traj, limiter.limited_frames.copy(), fid, elapsed, n_lead, relaxed, sole_drift=drift)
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


def _joint_path(angles: np.ndarray, valid: np.ndarray, fps: float, opts: ConvertOptions, standing: np.ndarray,
                n_lead: int, n_out: int, chunk: int, clock: dict[str, float]):
    """The smoothed joint path (frames, J) with its lead-in and held end, in pieces.

    Yields:
        (first output frame, piece (M, J) rad): the lead-in (blend from standing into the first
        smoothed posture), the smoothed clip chunk by chunk, the held last posture.
    """
    mark = time.perf_counter()
    if opts.smoothing == "offline":
        chunks = ((a, st[..., 0]) for a, _, st in smooth_offline_chunks(
            angles, fps, valid, model=opts.kalman_model, measurement_std=opts.measurement_std, chunk=chunk))
    else:
        whole = smooth_causal(angles, fps, valid, model=opts.kalman_model, measurement_std=opts.measurement_std).positions
        chunks = ((a, whole[a:a + chunk]) for a in range(0, whole.shape[0], chunk))
    def timed():
        nonlocal mark
        for a, positions in chunks:
            clock["smooth"] += time.perf_counter() - mark
            yield a, positions
            mark = time.perf_counter()
        clock["smooth"] += time.perf_counter() - mark

    yield from _framed(timed(), standing, n_lead, n_out)


def _framed(chunks, standing: np.ndarray, n_lead: int, n_out: int):
    """The smoothed clip's pieces (first clip frame, (M, J) rad) framed into the output: the lead-in
    (``n_lead`` frames blending from ``standing`` into the first posture), the pieces shifted by
    ``n_lead``, the last posture held ``n_out`` frames. Yields (first output frame, piece)."""
    last, end = None, 0
    for a, positions in chunks:
        if a == 0 and n_lead:
            s = _smoothstep(n_lead)[:, None]
            yield 0, standing + s * (positions[0] - standing)
        last, end = positions[-1], a + positions.shape[0]
        yield n_lead + a, positions
    if n_out:
        yield n_lead + end, np.tile(last, (n_out, 1))


class _Poses:
    """Configurations (N, nq) stored as the trajectory's arrays: base position (N, 3), orientation
    (N, 4) and joint angles (N, J) (no second copy of the result)."""

    def __init__(self, robot: Robot, n: int):
        self.robot = robot
        self.base_position = np.empty((n, 3))
        self.base_orientation = np.empty((n, 4))
        self.joint_positions = np.empty((n, robot.n_joints))

    def put(self, k, q: np.ndarray) -> None:
        self.base_position[k] = q[..., :3]
        self.base_orientation[k] = q[..., 3:7]
        self.joint_positions[k] = q[..., self.robot.idx_q]

    def get(self, a: int, b: int) -> np.ndarray:
        q = np.tile(self.robot.q_standing, (b - a, 1))
        q[:, :3] = self.base_position[a:b]
        q[:, 3:7] = self.base_orientation[a:b]
        q[:, self.robot.idx_q] = self.joint_positions[a:b]
        return q


def _evaluate(robot: Robot, motion: HumanMotion, poses: _Poses, fps: float, polygon: np.ndarray,
              drop: int, n_lead: int, n_clip: int, chunk: int) -> tuple[Trajectory, dict, tuple[float, float]]:
    """Trajectory (multibody ZMP, velocities, CoM), fidelity and sole drift, chunk by chunk.

    Per chunk, the finite differences, ZMP and CoM (:func:`stabiliser.zmp.trajectory_dynamics`,
    one pass) get one frame of context on each side, so they equal the whole-trajectory ones; the
    fidelity landmarks and the sole frames (for the drift) come from one batched forward
    kinematics over the chunk (:func:`retarget.fidelity.joint_placements`; Pinocchio frame by
    frame for models it does not cover).
    """
    model = robot.model
    data = model.createData()
    n = poses.joint_positions.shape[0]
    com = np.empty((n, 3))
    zmp = np.empty((n, 2))
    joint_velocities = np.empty((n, robot.n_joints))
    landmark_ids = {lm: model.getJointId(j) for lm, j in robot.profile.landmarks.items()}
    human_idx = {lm: motion.index(seg) for lm, seg in fidelity.HUMAN_LANDMARK_SEGMENT.items() if motion.has(seg)}
    soles = list(robot.sole_frame_ids.values())
    sole_frames = [(model.frames[f].parentJoint, model.frames[f].placement) for f in soles]
    pin.framesForwardKinematics(model, data, poses.get(0, 1)[0])
    start = [(data.oMf[f].rotation.copy(), data.oMf[f].translation.copy()) for f in soles]
    drift_mm, drift_deg = 0.0, 0.0
    errors: dict[str, list[np.ndarray]] = {}
    bounds = list(range(0, n, chunk)) + [n]
    if len(bounds) > 2 and bounds[-1] - bounds[-2] < 2:
        del bounds[-2]                          # no one-frame chunk at the end (its differences need two)
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        lo, hi = max(a - 1, 0), min(b + 1, n)
        configurations = poses.get(lo, hi)
        v, _, zmp_part, com_part = trajectory_dynamics(model, configurations, fps)
        zmp[a:b] = zmp_part[a - lo:b - lo]
        com[a:b] = com_part[a - lo:b - lo]
        joint_velocities[a:b] = v[a - lo:b - lo][:, robot.idx_v]
        c_lo, c_hi = max(a, n_lead), min(b, n_lead + n_clip)
        points, d_mm, d_deg = _chunk_placements(model, data, configurations[a - lo:b - lo], a, c_lo, c_hi,
                                                landmark_ids, soles, sole_frames, start)
        drift_mm, drift_deg = max(drift_mm, d_mm), max(drift_deg, d_deg)
        if c_hi > c_lo:
            frames = slice(drop + c_lo - n_lead, drop + c_hi - n_lead)
            human = {lm: motion.positions[frames, i] for lm, i in human_idx.items()}
            for name, err in fidelity.errors(human, points).items():
                errors.setdefault(name, []).append(err)
    traj = Trajectory(
        fps=fps, robot=robot.name, joint_names=list(robot.joint_names), base_position=poses.base_position,
        base_orientation=poses.base_orientation, joint_positions=poses.joint_positions,
        joint_velocities=joint_velocities, com=com, zmp=zmp, support_polygon=polygon, metadata={})
    fid = fidelity.report({name: np.concatenate(parts) for name, parts in errors.items()})
    return traj, fid, (drift_mm, drift_deg)


def _chunk_placements(model: pin.Model, data: pin.Data, configurations: np.ndarray, a: int, c_lo: int, c_hi: int,
                      landmark_ids: dict[str, int], soles: list[int], sole_frames: list, start: list
                      ) -> tuple[dict[str, np.ndarray], float, float]:
    """Fidelity landmarks and sole drift of one evaluation chunk.

    Args:
        configurations: (b - a, nq) the chunk's configurations, frames a .. b-1.
        c_lo, c_hi: the captured frames inside the chunk (landmarks are taken there).
        landmark_ids: landmark -> joint id. soles: sole frame ids; sole_frames: their (parent joint,
            placement in it). start: per sole (rotation (3, 3), translation (3,)) at frame 0.

    Returns:
        landmark -> (c_hi - c_lo, 3) positions (world, m); the largest sole drift in the chunk (mm, deg).
    """
    b = a + len(configurations)
    sole_rot = np.empty((len(soles), b - a, 3, 3))
    sole_pos = np.empty((len(soles), b - a, 3))
    placed = fidelity.joint_placements(model, configurations, list(landmark_ids.values()) + [j for j, _ in sole_frames])
    if placed is not None:
        rots, trans = placed
        points = {lm: trans[jid][c_lo - a:c_hi - a] for lm, jid in landmark_ids.items()}
        for i, (jid, frame) in enumerate(sole_frames):
            sole_rot[i] = rots[jid] @ frame.rotation
            sole_pos[i] = trans[jid] + rots[jid] @ frame.translation
    else:
        points = {lm: np.empty((max(c_hi - c_lo, 0), 3)) for lm in landmark_ids}
        for k in range(a, b):
            pin.forwardKinematics(model, data, configurations[k - a])
            if c_lo <= k < c_hi:
                for lm, jid in landmark_ids.items():
                    points[lm][k - c_lo] = data.oMi[jid].translation
            for i, f in enumerate(soles):
                m = pin.updateFramePlacement(model, data, f)
                sole_rot[i, k - a] = m.rotation
                sole_pos[i, k - a] = m.translation
    drift_mm, drift_deg = 0.0, 0.0
    for i, (r_start, t_start) in enumerate(start):
        drift_mm = max(drift_mm, 1e3 * float(np.max(np.linalg.norm(t_start - sole_pos[i], axis=-1))))
        angle = np.linalg.norm(log3(r_start.T @ sole_rot[i]), axis=-1)
        drift_deg = max(drift_deg, float(np.degrees(np.max(angle))))
    return points, drift_mm, drift_deg


def _kinematic_configurations(robot: Robot, joints: np.ndarray, base_pos: np.ndarray, base_rot: np.ndarray) -> np.ndarray:
    """Configurations with the base on the scaled pelvis path, lifted so the lower sole is on z = 0."""
    model = robot.model
    data = model.createData()
    qs = np.tile(robot.q_standing, (len(joints), 1))
    qs[:, :3] = base_pos
    qs[:, 3:7] = Rotation.from_matrix(base_rot).as_quat() if len(joints) else np.zeros((0, 4))
    qs[:, robot.idx_q] = joints
    corners = {side: robot.profile.soles[side].corners() for side in robot.sole_frame_ids}
    frames = {side: (model.frames[f].parentJoint, model.frames[f].placement) for side, f in robot.sole_frame_ids.items()}
    placed = fidelity.joint_placements(model, qs, [j for j, _ in frames.values()]) if len(qs) else None
    if placed is not None:
        # all frames at once: sole corners (K, 3) in the world, the lowest one per frame
        rots, trans = placed
        lowest = np.full(len(qs), np.inf)
        for side, (jid, frame) in frames.items():
            r = rots[jid] @ frame.rotation
            t = trans[jid] + rots[jid] @ frame.translation
            z = corners[side] @ r[:, 2, :].T + t[:, 2]                 # (K, N)
            lowest = np.minimum(lowest, z.min(axis=0))
        qs[:, 2] -= lowest
        return qs
    for q in qs:
        pin.forwardKinematics(model, data, q)
        lowest = np.inf
        for side, fid in robot.sole_frame_ids.items():
            m = pin.updateFramePlacement(model, data, fid)
            lowest = min(lowest, (corners[side] @ m.rotation.T + m.translation)[:, 2].min())
        q[2] -= lowest
    return qs


def summarise(robot: Robot, traj: Trajectory, limited_frames: np.ndarray, fid: dict, elapsed: float,
              n_lead: int, relaxed: int, sole_drift: tuple[float, float] | None = None) -> dict[str, Any]:
    """The figures a user checks: drift, ZMP margin, limit events, fidelity, time.

    ``sole_drift`` (mm, deg): the largest sole displacement and rotation from the first frame, when
    already measured (:func:`convert` does, chunk by chunk); else measured here.
    """
    model = robot.model
    data = model.createData()
    q0 = np.concatenate([traj.base_position[0], traj.base_orientation[0], traj.joint_positions[0]])
    pin.framesForwardKinematics(model, data, q0)
    start = {s: data.oMf[f].copy() for s, f in robot.sole_frame_ids.items()}
    start_height = max(abs(m.translation[2]) for m in start.values())
    start_tilt = max(np.degrees(np.linalg.norm(pin.log3(m.rotation))) for m in start.values())
    if sole_drift is None:
        drift_mm, drift_deg = 0.0, 0.0
        for q in traj.configurations():
            pin.forwardKinematics(model, data, q)
            for s, f in robot.sole_frame_ids.items():
                m = pin.updateFramePlacement(model, data, f)
                drift_mm = max(drift_mm, 1e3 * float(np.linalg.norm(start[s].translation - m.translation)))
                drift_deg = max(drift_deg, float(np.degrees(np.linalg.norm(pin.log3(start[s].rotation.T @ m.rotation)))))
    else:
        drift_mm, drift_deg = sole_drift
    # per-frame figures in chunks (bounded temporaries on long clips)
    n = traj.n_frames
    centre = polygon_centre(traj.support_polygon)
    margin_min, margin_sum, inside = np.inf, 0.0, True
    dist_sum, dist_max = 0.0, -np.inf
    pos_viol = vel_viol = 0
    for a in range(0, n, CHUNK_FRAMES):
        b = min(n, a + CHUNK_FRAMES)
        margin = signed_distance(traj.zmp[a:b], traj.support_polygon)
        margin_min, margin_sum = min(margin_min, float(margin.min())), margin_sum + float(margin.sum())
        inside = inside and bool(np.all(margin > 0))
        dist_centre = np.linalg.norm(traj.zmp[a:b] - centre, axis=1)
        dist_sum, dist_max = dist_sum + float(dist_centre.sum()), max(dist_max, float(dist_centre.max()))
        q_j = traj.joint_positions[a:b]
        pos_viol += int(np.sum((q_j < robot.lower - 1e-9) | (q_j > robot.upper + 1e-9)))
        vel_viol += int(np.sum(np.abs(traj.joint_velocities[a:b]) > robot.velocity_limit + 1e-9))
    return {
        "frames": traj.n_frames, "duration_s": traj.n_frames / traj.fps, "lead_in_frames": n_lead,
        "compute_time_s": elapsed, "realtime_factor": (traj.n_frames / traj.fps) / max(elapsed, 1e-9),
        "sole_start_height_mm": 1e3 * start_height, "sole_start_tilt_deg": start_tilt,
        "sole_drift_mm": drift_mm, "sole_drift_deg": drift_deg,
        "zmp_margin_min_mm": 1e3 * margin_min, "zmp_margin_mean_mm": 1e3 * margin_sum / n,
        "zmp_inside_all_frames": inside,
        "zmp_centre_distance_mean_mm": 1e3 * dist_sum / n,
        "zmp_centre_distance_max_mm": 1e3 * dist_max,
        "position_limit_violations": pos_viol, "velocity_limit_violations": vel_viol,
        "limiter_frames": {n: int(c) for n, c in zip(robot.joint_names, limited_frames, strict=True) if c},
        "qp_relaxed_frames": relaxed,
        "fidelity": fid,
    }


# --- file to file in bounded memory ----------------------------------------------------------------

def streamable(path, options: dict[str, Any]) -> bool:
    """Whether :func:`convert_file` streams this input with these options (a BVH file, offline
    smoothing, no resampling); otherwise it loads the clip and calls :func:`convert`."""
    from retarget.readers import detect_format

    return (detect_format(path) == "bvh" and options.get("smoothing", "offline") == "offline"
            and options.get("output_fps") is None)


def convert_file(path, output, robot: str | Robot = "talos", urdf: str | None = None, profile: str | None = None,
                 overrides: dict[str, Any] | None = None, chunk_frames: int = CHUNK_FRAMES,
                 progress: Callable[[str, int, int], None] | None = None, **options: Any) -> dict[str, Any]:
    """Convert a capture file into a trajectory NPZ with memory that does not grow with the clip.

    A BVH file (offline smoothing, no ``output_fps``) is read in chunks
    (:func:`retarget.readers.bvh_stream.open_bvh`), mapped, smoothed, limited, balanced and
    evaluated chunk by chunk as :func:`convert` does, and written chunk by chunk
    (:class:`retarget.trajectory.TrajectoryWriter`): the working memory is O(chunk_frames), the
    per-frame figures behind the summary's medians and percentiles are spooled to temporary files.
    The trajectory equals ``convert(load_motion(path))`` (tests/test_long_conversion.py); the
    summary too, but for sums taken in another order (means to about 1e-15, relative). Other
    inputs are loaded whole and converted with :func:`convert`.

    Args:
        path: the capture file; output: the NPZ to write.
        overrides: reader options (``unit``, ``up``, ``mapping``, ``convention``, ``fps``).
        robot, urdf, profile, chunk_frames, progress, **options: as :func:`convert`.

    Returns:
        The summary (also in the file's metadata).
    """
    from retarget.readers import load_motion
    from retarget.readers.bvh_stream import open_bvh

    overrides = dict(overrides or {})
    try:
        opts = ConvertOptions(**options)
    except TypeError as exc:
        raise OptionError(str(exc)) from None
    opts.validate()
    chunk_frames = max(int(chunk_frames), 2)
    if not streamable(path, options):
        traj = convert(load_motion(path, **overrides), robot, progress=progress, urdf=urdf, profile=profile,
                       chunk_frames=chunk_frames, **options)
        traj.save(output, format="npz")
        return traj.metadata["summary"]
    with open_bvh(path, chunk=chunk_frames, **overrides) as stream:
        return _convert_stream(stream, output, robot, urdf, profile, opts, chunk_frames, progress)


def _clip_statistics(stream, ref: int, calibration) -> tuple[Any, float, int]:
    """The whole-clip figures the mapping needs before its first frame, in one pass over the
    stream: the foot motion (:func:`retarget.stepping.foot_motion`), the human leg length
    (:func:`_human_leg_length`) and the frames to drop (:func:`_leading_tpose`)."""
    from retarget.files import SpooledArray, spooled_median
    from retarget.stepping import HORIZONTAL_THRESHOLD, VERTICAL_THRESHOLD, FootMotion

    feet = {side: [s for s in (f"{side}_foot", f"{side}_toes") if s in stream.segments] for side in ("left", "right")}
    first: dict[str, np.ndarray] = {}
    h = {s: 0.0 for f in feet.values() for s in f}
    zmax = {s: -np.inf for s in h}
    zmin = {s: np.inf for s in h}
    legs = {side: SpooledArray() for side in ("left", "right")
            if all(f"{side}_{x}" in stream.segments for x in ("thigh", "shank", "foot"))}
    steps = SpooledArray()
    test_drop = False
    jump = 0.0
    previous = None
    for a, part in stream.chunks():
        if a == 0:
            test_drop = (calibration == "auto" and ref == 0 and stream.n_frames >= 3
                         and find_tpose_frame(part, max_frames=1) == 0)
            if test_drop:
                jump = np.max(np.linalg.norm(part.positions[1] - part.positions[0], axis=-1))
        for seg in h:
            p = part.positions[:, part.index(seg)]
            first.setdefault(seg, p[0])
            h[seg] = max(h[seg], float(np.max(np.linalg.norm(p[:, :2] - first[seg][:2], axis=1))))
            zmax[seg], zmin[seg] = max(zmax[seg], float(np.max(p[:, 2]))), min(zmin[seg], float(np.min(p[:, 2])))
        for side, col in legs.items():
            p = [part.position(f"{side}_{x}") for x in ("thigh", "shank", "foot")]
            col.append(np.linalg.norm(p[1] - p[0], axis=1) + np.linalg.norm(p[2] - p[1], axis=1))
        if test_drop:
            pos = part.positions if previous is None else np.concatenate([previous[None], part.positions])
            lo = 1 if a == 0 else 0                  # steps from frame 1 -> 2 on
            if pos.shape[0] - lo >= 2:
                steps.append(np.max(np.linalg.norm(pos[lo + 1:] - pos[lo:-1], axis=-1), axis=-1))
        previous = part.positions[-1]
    horizontal, vertical = {}, {}
    for side, segs in feet.items():
        if segs:
            horizontal[side] = max(h[s] for s in segs)
            vertical[side] = max(zmax[s] - zmin[s] for s in segs)
    stepping = any(d > HORIZONTAL_THRESHOLD for d in horizontal.values()) or any(
        d > VERTICAL_THRESHOLD for d in vertical.values())
    leg = float(np.mean([spooled_median([c]) for c in legs.values()])) if legs else 0.85
    drop = 0
    if test_drop:
        typical = spooled_median([steps])
        drop = 1 if jump > 10 * max(typical, 1e-4) else 0
    for col in [*legs.values(), steps]:
        col.close()
    return FootMotion(horizontal, vertical, stepping), leg, drop


class _ClipBuffer:
    """Mapped targets of the clip (after the dropped frames), kept for a window of frames:
    angles, valid (M, J), base rotation (M, 3, 3), base position (M, 3), human landmarks."""

    def __init__(self):
        self.start = 0
        self.parts: dict[str, np.ndarray] = {}

    @property
    def stop(self) -> int:
        return self.start + (self.parts["angles"].shape[0] if self.parts else 0)

    def add(self, **arrays: np.ndarray) -> None:
        self.parts = arrays if not self.parts else {k: np.concatenate([v, arrays[k]]) for k, v in self.parts.items()}

    def get(self, key: str, a: int, b: int) -> np.ndarray:
        return self.parts[key][a - self.start:b - self.start]

    def at(self, key: str, idx: np.ndarray) -> np.ndarray:
        return self.parts[key][idx - self.start]

    def drop_before(self, k: int) -> None:
        k = min(max(k, self.start), self.stop)
        self.parts = {key: v[k - self.start:] for key, v in self.parts.items()}
        self.start = k


def _convert_stream(stream, output, robot, urdf, profile, opts: ConvertOptions, chunk: int, progress) -> dict[str, Any]:
    """:func:`convert` over a :class:`retarget.readers.bvh_stream.BvhStream`, writing ``output``."""
    from retarget.smoothing import _block_start, _lookahead, _smooth_window
    from retarget.trajectory import TrajectoryWriter

    started = time.perf_counter()
    rob = robot if isinstance(robot, Robot) else load_robot(robot, urdf=urdf, profile=profile)
    clock = {"load_robot": time.perf_counter() - started, "read": 0.0, "map": 0.0, "smooth": 0.0, "limit": 0.0,
             "balance" if opts.stabilise else "kinematic": 0.0, "evaluate": 0.0, "write": 0.0}
    fps, n = stream.fps, stream.n_frames
    head = stream.frames(0, max(chunk, 2))
    if isinstance(opts.calibration, int) or opts.calibration not in ("auto", "first", "tpose"):
        ref = resolve_reference(_whole_view(head, n), opts.calibration)
        if ref >= head.n_frames:
            raise OptionError(f"calibration frame {ref} beyond the first {head.n_frames} frames: "
                              "convert it with retarget.pipeline.convert")
    else:
        ref = _reference_frame(head, opts.calibration)
    mark = time.perf_counter()
    feet, human_leg, drop = _clip_statistics(stream, ref, opts.calibration)
    clock["read"] += time.perf_counter() - mark
    # --- the mapping set-up of map_motion (frame ref lies in the first chunk)
    offsets = anatomical_offsets(head, ref)
    standing = rob.joint_positions(rob.q_standing)
    active, held, warnings = _active_chains(rob, offsets, feet.stepping)
    pelvis_base = "pelvis" in offsets and not feet.stepping
    r_base = _standing_base_rotation(rob)
    pelvis_ref = anatomical_rotations(head, ref, ref, ref + 1, offsets, ["pelvis"])["pelvis"][0] if pelvis_base else None
    needed = sorted({s for c in active for s in (c.spec.parent_segment, c.spec.child_segment)}
                    | ({"pelvis"} if pelvis_base else set()))
    scale = rob.leg_length() / human_leg
    pelvis_at_ref = head.position("pelvis")[ref].copy()
    human_idx = {lm: head.index(seg) for lm, seg in fidelity.HUMAN_LANDMARK_SEGMENT.items() if head.has(seg)}
    at_ref: dict[str, np.ndarray] = {}
    previous: dict[str, np.ndarray | None] = {c.name: None for c in active}

    def mapped(a: int, part: HumanMotion):
        """Frames [a, a + M) of the motion mapped (map_motion's arithmetic, chunk by chunk)."""
        m = part.n_frames
        angles = np.tile(standing, (m, 1))
        valid = np.ones((m, rob.n_joints), dtype=bool)
        anat = anatomical_rotations(part, ref, 0, m, offsets, needed)
        for chain in active:
            spec = chain.spec
            ok = part.valid[:, part.index(spec.parent_segment)] & part.valid[:, part.index(spec.child_segment)]
            valid[:, chain.joints] = ok[:, None]
            rel = np.swapaxes(anat[spec.parent_segment], -1, -2) @ anat[spec.child_segment]
            q = decompose(rel, chain, previous[chain.name])
            angles[:, chain.joints] = q
            previous[chain.name] = q[-1]
        base_rot = ((anat["pelvis"] @ pelvis_ref.T) @ r_base) if pelvis_base else np.tile(r_base, (m, 1, 1))
        for chain in active:
            if chain.spec.relative:
                if a == 0:
                    at_ref[chain.name] = angles[ref, chain.joints].copy()
                angles[:, chain.joints] = standing[chain.joints] + (angles[:, chain.joints] - at_ref[chain.name])
        base_pos = rob.q_standing[:3] + scale * (part.position("pelvis") - pelvis_at_ref)
        human = np.stack([part.positions[:, i] for i in human_idx.values()], axis=1) if human_idx else np.zeros((m, 0, 3))
        return dict(angles=angles, valid=valid, base_rotation=base_rot, base_position=base_pos, human=human)

    # --- the clip timeline: frames [drop, n) of the motion, mapped into a sliding buffer
    n_clip = n - drop
    n_lead = int(round(opts.lead_in * fps))
    n_out = int(round(opts.lead_out * fps))
    n_total = n_lead + n_clip + n_out
    buffer = _ClipBuffer()
    source = stream.chunks()

    filling = [0.0]                              # seconds spent in fill (read + map), for the smoothing's clock

    def fill(stop: int) -> None:
        """Map motion chunks until the buffer holds clip frames up to ``stop`` (or the clip's end)."""
        began = time.perf_counter()
        while buffer.stop < min(stop, n_clip):
            mark = time.perf_counter()
            a, part = next(source)
            clock["read"] += time.perf_counter() - mark
            mark = time.perf_counter()
            arrays = mapped(a, part)
            if a < drop:
                arrays = {k: v[drop - a:] for k, v in arrays.items()}
            buffer.add(**arrays)
            clock["map"] += time.perf_counter() - mark
        filling[0] += time.perf_counter() - began

    fill(1)
    if not buffer.get("valid", 0, 1).all():
        raise OptionError("streamed conversion needs every mapped joint measured at the first frame: "
                          "convert the clip with retarget.pipeline.convert")
    limits = JointLimits.from_model(rob.lower, rob.upper, rob.velocity_limit, opts.velocity_factor, opts.limit_margin)
    limiter = Limiter(np.clip(standing, limits.lower, limits.upper), fps, limits, opts.limit_zone)
    r0 = _standing_base_rotation(rob)
    s_lead = _smoothstep(n_lead)
    lead_rot = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([r0, buffer.get("base_rotation", 0, 1)[0]])))(s_lead).as_matrix()
    lead_pos = np.tile(rob.q_standing[:3], (n_lead, 1))

    def base_piece(arr_lead, key, a: int, b: int) -> np.ndarray:
        k = np.arange(a, b)
        out = buffer.at(key, np.clip(k - n_lead, 0, n_clip - 1))
        if a < n_lead:
            out[:n_lead - a] = arr_lead[a:min(b, n_lead)]
        return out

    def joint_path():
        """_joint_path (offline smoothing) over the buffer: (first output frame, piece)."""
        mark = time.perf_counter()
        filling[0] = 0.0
        first = buffer.get("angles", 0, 1)[0]
        f1, q1, x_prev, p_prev = _block_start(first, 1.0 / fps, opts.kalman_model, opts.measurement_std, None)
        r = opts.measurement_std**2
        lookahead = _lookahead(f1, q1, p_prev[0], r) if chunk < n_clip else 0
        start = 0
        while start < n_clip:
            stop = min(n_clip, start + chunk)
            end = stop
            if stop < n_clip:
                end = min(n_clip, stop + lookahead)
                while True:
                    fill(end)
                    unmeasured = int(np.sum(~buffer.get("valid", stop, end).all(axis=1)))
                    want = min(n_clip, stop + lookahead + unmeasured)
                    if want <= end:
                        break
                    end = want
            fill(end)
            states, x_prev, p_prev = _smooth_window(buffer.get("angles", start, end), buffer.get("valid", start, end),
                                                    stop - start, f1, q1, r, x_prev, p_prev, predict=start > 0)
            positions = states[..., 0]
            clock["smooth"] += time.perf_counter() - mark - filling[0]
            filling[0] = 0.0
            yield start, positions
            mark = time.perf_counter()
            start = stop
        clock["smooth"] += time.perf_counter() - mark - filling[0]

    writer = TrajectoryWriter(output, fps, rob.name, list(rob.joint_names))
    try:
        ev = _StreamEvaluation(rob, fps, n_total, n_lead, n_clip, chunk, writer, human_idx)
        balancer = _ChunkedBalance(rob, fps, _balance_options(opts), progress, n_total)
        stage = "balance" if opts.stabilise else "kinematic"
        for a, path in _framed(joint_path(), standing, n_lead, n_out):
            mark = time.perf_counter()
            b = a + path.shape[0]
            positions, velocities = _limit_chunk(limiter, path, a)
            rot = base_piece(lead_rot, "base_rotation", a, b)
            clock["limit"] += time.perf_counter() - mark
            mark = time.perf_counter()
            qs = np.empty((b - a, rob.model.nq))
            if opts.stabilise:
                qs[:] = balancer.run(a, positions, velocities, rot)
            else:
                qs[:] = _kinematic_configurations(rob, positions, base_piece(lead_pos, "base_position", a, b), rot)
            clock[stage] += time.perf_counter() - mark
            if a == 0:
                polygon = balancer.tracker.polygon if opts.stabilise else sole_polygon(rob, qs[0])
                ev.start(qs[0], polygon)
            mark = time.perf_counter()
            ev.add(qs, buffer)
            clock["evaluate"] += time.perf_counter() - mark
            # clip frames that neither the smoothing, the held end nor the evaluation still needs
            buffer.drop_before(min(ev.next_frame - n_lead, b - n_lead - 1, n_clip - 1))
        mark = time.perf_counter()
        ev.finish(buffer)
        clock["evaluate"] += time.perf_counter() - mark
        tracker = balancer.tracker
        relaxed, shortfalls = (tracker.relaxed_frames, tracker.margin_shortfalls) if opts.stabilise else (0, 0)
        fid = ev.fidelity_report()
        elapsed = time.perf_counter() - started
        summary = ev.summary(limiter.limited_frames.copy(), fid, elapsed, relaxed)
        summary["stage_seconds"] = clock
        summary["zmp_margin_shortfall_frames"] = shortfalls
        summary["warnings"] = warnings
        summary["held_chains"] = held
        summary["stepping"] = feet.stepping
        summary["dropped_leading_frames"] = drop
        metadata = {
            "source": stream.source, "tool": "humanoid-retarget", "tool_version": __version__,
            "options": asdict(opts), "lead_in_frames": n_lead, "lead_out_frames": n_out,
            "calibration_frame": ref, "summary": summary,
        }
        mark = time.perf_counter()
        writer.finish(ev.polygon, metadata)
        clock["write"] = time.perf_counter() - mark
        summary["compute_time_s"] = time.perf_counter() - started
    except BaseException:
        writer.close()
        raise
    return summary


def _whole_view(head: HumanMotion, n: int):
    """``head`` answering ``n_frames`` = n (the whole clip's), for resolve_reference's range check."""
    class _View:
        source, segments = head.source, head.segments
        n_frames = n

        def has(self, s):
            return head.has(s)

        def position(self, s):
            return head.position(s)
    return _View()


class _StreamEvaluation:
    """_evaluate and summarise, chunk by chunk over the configurations as they come."""

    def __init__(self, robot: Robot, fps: float, n: int, n_lead: int, n_clip: int, chunk: int, writer, human_idx):
        from retarget.files import SpooledArray

        self.robot, self.fps, self.n, self.n_lead, self.n_clip, self.writer = robot, fps, n, n_lead, n_clip, writer
        self.human_idx = human_idx
        bounds = list(range(0, n, chunk)) + [n]
        if len(bounds) > 2 and bounds[-1] - bounds[-2] < 2:
            del bounds[-2]
        self.bounds = list(zip(bounds[:-1], bounds[1:], strict=True))
        self.pending = np.zeros((0, robot.model.nq))      # configurations from frame self.q_start on
        self.q_start = 0
        model = robot.model
        self.landmark_ids = {lm: model.getJointId(j) for lm, j in robot.profile.landmarks.items()}
        self.soles = list(robot.sole_frame_ids.values())
        self.sole_frames = [(model.frames[f].parentJoint, model.frames[f].placement) for f in self.soles]
        self.drift_mm = self.drift_deg = 0.0
        self.errors: dict[str, SpooledArray] = {}
        self.error_sums: dict[str, float] = {}
        self.margin_min, self.margin_sum, self.inside = np.inf, 0.0, True
        self.dist_sum, self.dist_max = 0.0, -np.inf
        self.pos_viol = self.vel_viol = 0

    def start(self, q0: np.ndarray, polygon: np.ndarray) -> None:
        model, data = self.robot.model, self.robot.model.createData()
        self.polygon = polygon
        self.centre = polygon_centre(polygon)
        pin.framesForwardKinematics(model, data, q0)
        self.sole_start = [(data.oMf[f].rotation.copy(), data.oMf[f].translation.copy()) for f in self.soles]
        start = {s: data.oMf[f].copy() for s, f in self.robot.sole_frame_ids.items()}
        self.start_height = max(abs(m.translation[2]) for m in start.values())
        self.start_tilt = max(np.degrees(np.linalg.norm(pin.log3(m.rotation))) for m in start.values())

    def add(self, qs: np.ndarray, buffer) -> None:
        """Configurations of the next frames; evaluates every chunk whose frames (and one after) are in."""
        # as the in-memory result stores them: base, orientation and actuated joints (_Poses.get)
        q = np.tile(self.robot.q_standing, (qs.shape[0], 1))
        q[:, :7] = qs[:, :7]
        q[:, self.robot.idx_q] = qs[:, self.robot.idx_q]
        self.pending = np.concatenate([self.pending, q])
        self.flush(buffer, final=False)

    @property
    def next_frame(self) -> int:
        """The first frame not evaluated yet."""
        return self.bounds[0][0] if self.bounds else self.n

    def finish(self, buffer) -> None:
        self.flush(buffer, final=True)

    def flush(self, buffer, final: bool) -> None:
        have = self.q_start + self.pending.shape[0]
        while self.bounds and (final or have >= min(self.bounds[0][1] + 1, self.n)):
            a, b = self.bounds.pop(0)
            lo, hi = max(a - 1, 0), min(b + 1, self.n)
            self._chunk(a, b, self.pending[lo - self.q_start:hi - self.q_start], lo, buffer)
            keep = max(b - 1, 0)
            self.pending = self.pending[keep - self.q_start:]
            self.q_start = keep

    def _chunk(self, a: int, b: int, configurations: np.ndarray, lo: int, buffer) -> None:
        robot, model = self.robot, self.robot.model
        data = model.createData()
        v, _, zmp, com = trajectory_dynamics(model, configurations, self.fps)
        inner = configurations[a - lo:b - lo]
        zmp, com = zmp[a - lo:b - lo], com[a - lo:b - lo]
        joint_velocities = v[a - lo:b - lo][:, robot.idx_v]
        w = self.writer
        w.append("base_position", inner[:, :3])
        w.append("base_orientation", inner[:, 3:7])
        w.append("joint_positions", inner[:, robot.idx_q])
        w.append("joint_velocities", joint_velocities)
        w.append("com", com)
        w.append("zmp", zmp)
        n_lead, n_clip = self.n_lead, self.n_clip
        c_lo, c_hi = max(a, n_lead), min(b, n_lead + n_clip)
        points, d_mm, d_deg = _chunk_placements(model, data, inner, a, c_lo, c_hi, self.landmark_ids, self.soles,
                                                self.sole_frames, self.sole_start)
        self.drift_mm, self.drift_deg = max(self.drift_mm, d_mm), max(self.drift_deg, d_deg)
        if c_hi > c_lo:
            human_all = buffer.get("human", c_lo - n_lead, c_hi - n_lead)
            human = {lm: human_all[:, i] for i, lm in enumerate(self.human_idx)}
            for name, err in fidelity.errors(human, points).items():
                if name not in self.errors:
                    from retarget.files import SpooledArray
                    self.errors[name] = SpooledArray()
                    self.error_sums[name] = 0.0
                self.errors[name].append(err)
                self.error_sums[name] += float(np.sum(err))
        # summarise's per-frame figures
        margin = signed_distance(zmp, self.polygon)
        self.margin_min, self.margin_sum = min(self.margin_min, float(margin.min())), self.margin_sum + float(margin.sum())
        self.inside = self.inside and bool(np.all(margin > 0))
        dist_centre = np.linalg.norm(zmp - self.centre, axis=1)
        self.dist_sum, self.dist_max = self.dist_sum + float(dist_centre.sum()), max(self.dist_max, float(dist_centre.max()))
        q_j = inner[:, robot.idx_q]
        self.pos_viol += int(np.sum((q_j < robot.lower - 1e-9) | (q_j > robot.upper + 1e-9)))
        self.vel_viol += int(np.sum(np.abs(joint_velocities) > robot.velocity_limit + 1e-9))

    def fidelity_report(self) -> dict[str, dict[str, float]]:
        """fidelity.report of the spooled errors."""
        from retarget.files import spooled_percentile

        def stats(names):
            cols = [self.errors[k] for k in names]
            size = sum(c.n for c in cols)
            if size == 0:
                return {"mean": float("nan"), "p95": float("nan"), "frames": 0}
            return {"mean": sum(self.error_sums[k] for k in names) / size, "p95": spooled_percentile(cols, 95),
                    "frames": int(size)}

        out = {name: stats([name]) for name in sorted(self.errors)}
        out["arm"] = stats([k for k in fidelity.ARM_DESCRIPTORS if k in self.errors])
        out["overall"] = stats(list(self.errors))
        for col in self.errors.values():
            col.close()
        return out

    def summary(self, limited_frames: np.ndarray, fid: dict, elapsed: float, relaxed: int) -> dict[str, Any]:
        robot, n = self.robot, self.n
        return {
            "frames": n, "duration_s": n / self.fps, "lead_in_frames": self.n_lead,
            "compute_time_s": elapsed, "realtime_factor": (n / self.fps) / max(elapsed, 1e-9),
            "sole_start_height_mm": 1e3 * self.start_height, "sole_start_tilt_deg": self.start_tilt,
            "sole_drift_mm": self.drift_mm, "sole_drift_deg": self.drift_deg,
            "zmp_margin_min_mm": 1e3 * self.margin_min, "zmp_margin_mean_mm": 1e3 * self.margin_sum / n,
            "zmp_inside_all_frames": self.inside,
            "zmp_centre_distance_mean_mm": 1e3 * self.dist_sum / n,
            "zmp_centre_distance_max_mm": 1e3 * self.dist_max,
            "position_limit_violations": self.pos_viol, "velocity_limit_violations": self.vel_viol,
            "limiter_frames": {name: int(c) for name, c in zip(robot.joint_names, limited_frames, strict=True) if c},
            "qp_relaxed_frames": relaxed,
            "fidelity": fid,
        }
