"""Live retargeting: body-tracker frames in, balanced robot commands out, one frame at a time.

The same stages as file conversion, each in its causal form: calibration on the first frame,
chain decomposition with continuity from the previous frame, the causal Kalman filter
(:class:`retarget.smoothing.CausalJointFilter`), a lead-in blend from the standing configuration,
the safety limiter (:class:`retarget.limiter.Limiter`) and the balanced two-task IK
(:class:`ik.balance.BalanceTracker`). Every command respects the joint limits and keeps both feet
where they started.

Frames: world z up, metres (the generic segment-pose format, ``retarget/readers/segments.py``).
Segments a frame lacks, or marks invalid, are predicted by the filter.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from ik.balance import BalanceOptions, BalanceTracker
from ik.robot import Robot, load_robot
from retarget.calibration import reference_frames
from retarget.errors import InputError, OptionError
from retarget.frame_decomposer import FrameDecomposer
from retarget.limiter import DEFAULT_VELOCITY_FACTOR, DEFAULT_ZONE, JointLimits, Limiter
from retarget.mapping import chain_models
from retarget.smoothing import DEFAULT_MEASUREMENT_STD, CausalJointFilter


def _quat_basis() -> np.ndarray:
    """(16, 9): row-major rotation matrix entries as linear combinations of the products q_a q_b."""
    x, y, z, w = range(4)
    terms = [
        [(x, x, 1), (y, y, -1), (z, z, -1), (w, w, 1)], [(x, y, 2), (z, w, -2)], [(x, z, 2), (y, w, 2)],
        [(x, y, 2), (z, w, 2)], [(x, x, -1), (y, y, 1), (z, z, -1), (w, w, 1)], [(y, z, 2), (x, w, -2)],
        [(x, z, 2), (y, w, -2)], [(y, z, 2), (x, w, 2)], [(x, x, -1), (y, y, -1), (z, z, 1), (w, w, 1)],
    ]
    basis = np.zeros((16, 9))
    for entry, combo in enumerate(terms):
        for a, b, c in combo:
            basis[4 * a + b, entry] += c
    return basis


_QUAT_BASIS = _quat_basis()


def _quat_matrices(quats: np.ndarray) -> np.ndarray:
    """Rotation matrices (S, 3, 3) of quaternions (S, 4) x, y, z, w (normalised here): what
    ``scipy.spatial.transform.Rotation.from_quat(q).as_matrix()`` gives (to rounding), in three
    numpy calls (the entries are fixed combinations of the products q_a q_b)."""
    q = quats / np.sqrt(np.sum(quats * quats, axis=-1, keepdims=True))
    return ((q[:, :, None] * q[:, None, :]).reshape(-1, 16) @ _QUAT_BASIS).reshape(-1, 3, 3)


@dataclass
class TrackerFrame:
    """One body-tracker frame.

    Attributes:
        time: seconds (any origin, increasing).
        poses: segment name -> (position (3,) m, quaternion (4,) x,y,z,w, valid).
    """

    time: float
    poses: dict[str, tuple[np.ndarray, np.ndarray, bool]]


@dataclass
class RobotCommand:
    """What the session sends for one frame.

    Attributes:
        time: the tracker frame's time, s.  frame: index of the command.
        joint_positions, joint_velocities: (J,) rad, rad/s, in ``joint_names`` order.
        base_position (3,) m, base_orientation (4,) x,y,z,w: the floating base (world).
        com (3,) m.  predicted: segments that were predicted, not measured, at this frame.
    """

    time: float
    frame: int
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    base_position: np.ndarray
    base_orientation: np.ndarray
    com: np.ndarray
    predicted: list[str] = field(default_factory=list)

    def as_dict(self, joint_names: list[str] | None = None) -> dict:
        out = {"t": self.time, "frame": self.frame, "q": self.joint_positions.tolist(),
               "qd": self.joint_velocities.tolist(),
               "base": {"p": self.base_position.tolist(), "q": self.base_orientation.tolist()},
               "com": self.com.tolist()}
        if joint_names is not None:
            out["joint_names"] = joint_names
        return out


@dataclass
class StreamStats:
    """Counters of a session: frames done, frames predicted for gaps, frames skipped and why."""

    frames: int = 0
    gap_frames: int = 0
    out_of_order: int = 0
    malformed: int = 0
    missing_segments: int = 0


class StreamingRetargeter:
    """Takes tracker frames one at a time and returns robot commands.

    Args:
        robot: a bundled robot name or a :class:`Robot`.
        fps: the tracker's frame rate, Hz (frames further apart are a dropout: the missing frames
            are predicted).
        lead_in: seconds of blend from the standing configuration.
        solver: ``"qp"`` or ``"pinv"``.
        max_gap: at most this many missing frames are predicted for one gap.
    """

    def __init__(self, robot: str | Robot = "talos", fps: float = 30.0, lead_in: float = 1.0,
                 solver: str = "qp", measurement_std: float = DEFAULT_MEASUREMENT_STD,
                 velocity_factor: float = DEFAULT_VELOCITY_FACTOR, max_gap: int = 10):
        if not fps > 0:
            raise OptionError(f"fps must be > 0, got {fps}")
        if lead_in < 0:
            raise OptionError(f"lead-in must be >= 0 s, got {lead_in}")
        self.robot = robot if isinstance(robot, Robot) else load_robot(robot)
        self.fps = float(fps)
        self.lead_frames = int(round(lead_in * fps))
        self.solver = solver
        self.measurement_std = measurement_std
        self.velocity_factor = velocity_factor
        self.max_gap = max_gap
        self.chains = chain_models(self.robot)
        self._solvers = [FrameDecomposer(chain) for chain in self.chains]
        self._driven = np.zeros(self.robot.n_joints, dtype=bool)
        for chain in self.chains:
            self._driven[chain.joints] = True
        self.stats = StreamStats()
        self._offsets: dict[str, np.ndarray] | None = None
        self._plans: dict[tuple[str, ...], tuple] = {}
        self._last_time: float | None = None
        self._prepare()

    def _prepare(self) -> None:
        """What does not depend on the first frame, built before it arrives (the first command then
        costs about what every other one does): the limiter at the clamped standing posture and the
        balance tracker standing on it."""
        robot = self.robot
        self._standing = robot.joint_positions(robot.q_standing)
        limits = JointLimits.from_model(robot.lower, robot.upper, robot.velocity_limit, self.velocity_factor)
        self._limiter = Limiter(np.clip(self._standing, limits.lower, limits.upper), self.fps, limits,
                                DEFAULT_ZONE)
        q0 = robot.q_standing.copy()
        q0[robot.idx_q] = self._limiter.position
        # the legs' torque rows (the soles' wrenches as QP variables) are left out live: at 120 Hz on
        # G1 they made the step slower than the frame period (docs/speed.md)
        self._tracker = BalanceTracker(robot, self.fps, q0,
                                       BalanceOptions(solver=self.solver, leg_torque_limits=False))
        self._base_start = self._tracker.config.data.oMi[1].rotation.copy()
        self._q_previous = self._tracker.q.copy()

    @property
    def joint_names(self) -> list[str]:
        return list(self.robot.joint_names)

    # ------------------------------------------------------------------------------------------
    def _start(self, frame: TrackerFrame) -> None:
        positions = {s: np.asarray(p, float) for s, (p, _, ok) in frame.poses.items() if ok}
        if "pelvis" not in positions or "chest" not in positions:
            raise InputError(None, "first frame", "a stream must start with valid pelvis and chest segments")
        frames = reference_frames(positions)
        self._offsets = {}
        for seg, a_ref in frames.items():
            r_src = Rotation.from_quat(frame.poses[seg][1]).as_matrix()
            self._offsets[seg] = r_src.T @ a_ref
        self._pelvis_ref = frames["pelvis"]
        self._angles = self._standing.copy()
        self._reference: dict[str, np.ndarray] = {}
        first = self._map(frame)[0]
        for chain in self.chains:
            if chain.spec.relative:
                self._reference[chain.name] = first[chain.joints].copy()
        rel = [chain.joints for chain in self.chains if chain.name in self._reference]
        self._relative_idx = np.concatenate(rel) if rel else np.zeros(0, dtype=int)
        self._relative_ref = (np.concatenate([self._reference[c.name] for c in self.chains
                                              if c.name in self._reference])
                              if rel else np.zeros(0))
        self._filter = CausalJointFilter(self._relative(first), self.fps,
                                         measurement_std=self.measurement_std)
        self._frame_index = 0
        self._prev_target = self._limiter.position.copy()

    def _map(self, frame: TrackerFrame) -> tuple[np.ndarray, np.ndarray]:
        """Absolute chain angles (J,) and a per-joint measured mask (J,) for one frame.

        One batched quaternion-to-matrix conversion for the frame's segments and one batched
        product for the chains' relative rotations (the index arrays cached per set of segments);
        each chain is then decomposed in scalar arithmetic (:class:`retarget.mapping.FrameDecomposer`:
        numpy's per-call overhead would dominate).
        """
        segs = tuple(seg for seg, (_, _, ok) in frame.poses.items() if ok and seg in self._offsets)
        plan = self._plans.get(segs)
        if plan is None:
            plan = self._plans[segs] = self._plan(segs)
        offsets, parents, children, work = plan
        angles = self._angles.tolist()
        measured = [False] * self.robot.n_joints
        rot = None
        if segs:
            rot = _quat_matrices(np.array([frame.poses[seg][1] for seg in segs], dtype=float)) @ offsets
        if work:
            rel = (np.swapaxes(rot[parents], -1, -2) @ rot[children]).reshape(len(work), 9).tolist()
            previous = angles.copy()
            for (solver, idx, span), r in zip(work, rel, strict=True):
                if span is not None:                      # contiguous joints: slices
                    angles[span] = solver.solve(r, previous[span])
                    measured[span] = [True] * len(idx)
                    continue
                for i, v in zip(idx, solver.solve(r, [previous[i] for i in idx]), strict=True):
                    angles[i] = v
                    measured[i] = True
        self._angles = np.array(angles)
        self._pelvis = rot[segs.index("pelvis")] if rot is not None and "pelvis" in segs else None
        return self._angles, np.array(measured)

    def _plan(self, segs: tuple[str, ...]):
        """For a set of measured segments: their stacked offsets (S, 3, 3), the parent and child
        rows of every chain they cover, and those chains' solvers and joint indices."""
        offsets = np.stack([self._offsets[seg] for seg in segs]) if segs else np.zeros((0, 3, 3))
        parents, children, work = [], [], []
        for chain, solver in zip(self.chains, self._solvers, strict=True):
            p, c = chain.spec.parent_segment, chain.spec.child_segment
            if p in segs and c in segs:
                parents.append(segs.index(p))
                children.append(segs.index(c))
                idx = [int(i) for i in chain.joints]
                span = slice(idx[0], idx[-1] + 1) if idx == list(range(idx[0], idx[-1] + 1)) else None
                work.append((solver, idx, span))
        return offsets, np.array(parents, dtype=int), np.array(children, dtype=int), work

    def _relative(self, angles: np.ndarray) -> np.ndarray:
        """Relative chains' angles: standing + (angles - their first-frame angles)."""
        out = angles.copy()
        if not hasattr(self, "_relative_idx"):            # during _start: no reference yet
            return out
        idx = self._relative_idx
        out[idx] = self._standing[idx] + angles[idx] - self._relative_ref
        return out

    # ------------------------------------------------------------------------------------------
    def push(self, frame: TrackerFrame) -> RobotCommand | None:
        """Process one tracker frame; returns the command, or None when the frame is skipped."""
        if self._last_time is not None and frame.time <= self._last_time:
            self.stats.out_of_order += 1
            return None
        if self._offsets is None:
            self._start(frame)
        else:
            gap = int(round((frame.time - self._last_time) * self.fps)) - 1
            for _ in range(min(max(gap, 0), self.max_gap)):
                self._advance(None, None)
                self.stats.gap_frames += 1
        self._last_time = frame.time
        angles, measured = self._map(frame)
        predicted = [s for s, (_, _, ok) in frame.poses.items() if not ok]
        if not measured[self._driven].all():
            self.stats.missing_segments += 1
        q = self._advance(self._relative(angles), measured)
        self.stats.frames += 1
        tracker = self._tracker
        velocity = self._last_velocity
        return RobotCommand(frame.time, self._frame_index, self.robot.joint_positions(q).copy(), velocity,
                            q[:3].copy(), q[3:7].copy(), tracker.com.copy(), predicted)

    def _advance(self, angles: np.ndarray | None, measured: np.ndarray | None) -> np.ndarray:
        """Filter, blend, limit and balance one frame (angles None: a predicted frame)."""
        if angles is None:
            smoothed, _ = self._filter.step(self._angles, np.zeros(self.robot.n_joints, dtype=bool))
        else:
            smoothed, _ = self._filter.step(angles, measured)
        k = self._frame_index
        if self.lead_frames and k < self.lead_frames:
            s = k / self.lead_frames
            blend = s**3 * (10 - 15 * s + 6 * s**2)
            smoothed = self._standing + blend * (smoothed - self._standing)
        target, velocity = self._limiter.step(smoothed)
        base = None
        if self._pelvis is not None and angles is not None:
            base = (self._pelvis @ self._pelvis_ref.T) @ self._base_start
        q = self._tracker.step(self._prev_target, velocity, base)
        self._prev_target = target
        # the configuration before this step (the tracker's history[-2], kept here: reading the
        # compiled core's history copies three configurations a frame)
        joints = self.robot.joint_positions
        self._last_velocity = (joints(q) - joints(self._q_previous)) * self.fps
        self._q_previous = q.copy()
        self._frame_index += 1
        return q
