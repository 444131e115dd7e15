"""The per-chunk stages of a conversion between mapping and evaluation: smoothing over the clip
buffer, the safety limiter, the balance tracker carried across chunks, the kinematic result."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from ik.balance import BalanceTracker
from ik.robot import Robot
from retarget import fidelity
from retarget.conversion.options import ConvertOptions, balance_options
from retarget.conversion.timeline import ClipBuffer
from retarget.smoothing import CausalJointFilter, first_valid, smooth_offline_windows

__all__ = ["ChunkedBalance", "joint_path", "kinematic_configurations", "limit_chunk"]


def joint_path(buffer: ClipBuffer, fill: Callable[[int], None], n_clip: int, fps: float, opts: ConvertOptions,
               chunk: int, clock: dict[str, float]) -> Iterator[tuple[int, np.ndarray]]:
    """The smoothed clip, chunk by chunk: (first clip frame, angles (M, J) rad).

    Offline: the Kalman filter and RTS smoother over windows of the buffer
    (:func:`retarget.smoothing.smooth_offline_windows`, a lookahead past each chunk); causal: the
    live filter frame by frame (:class:`retarget.smoothing.CausalJointFilter`). ``fill(stop)`` maps
    clip frames into the buffer up to ``stop``; the buffer must hold, at the start, the frames up
    to every joint's first measured one. Smoothing time goes to ``clock["smooth"]``.
    """
    def window(a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
        fill(b)
        return buffer.get("angles", a, b), buffer.get("valid", a, b)

    if opts.smoothing == "offline":
        first = first_valid(buffer.get("angles", 0, buffer.stop), buffer.get("valid", 0, buffer.stop))
        pieces = ((a, states[..., 0]) for a, _, states in smooth_offline_windows(
            n_clip, first, fps, window, opts.kalman_model, opts.measurement_std, chunk=chunk))
    else:
        pieces = _causal(window, n_clip, fps, opts, chunk)
    while True:
        mark = time.perf_counter()
        before = clock["read"] + clock["map"]
        item = next(pieces, None)
        clock["smooth"] += time.perf_counter() - mark - (clock["read"] + clock["map"] - before)
        if item is None:
            return
        yield item


def _causal(window, n_clip: int, fps: float, opts: ConvertOptions,
            chunk: int) -> Iterator[tuple[int, np.ndarray]]:
    """The causal filter over the clip, chunk by chunk (what a live stream would have seen)."""
    filt = None
    for a in range(0, n_clip, chunk):
        angles, valid = window(a, min(n_clip, a + chunk))
        if filt is None:
            filt = CausalJointFilter(angles[0], fps, opts.kalman_model, opts.measurement_std)
        out = np.empty_like(angles)
        for k in range(len(angles)):
            out[k] = filt.step(angles[k], valid[k])[0]
        yield a, out


def limit_chunk(limiter, path: np.ndarray, a: int) -> tuple[np.ndarray, np.ndarray]:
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


class ChunkedBalance:
    """:func:`ik.balance.track` across chunks: step k imitates the limited posture of frame k-1 with
    the velocity that leads into frame k; the tracker is created on frame 0 (standing legs, the
    first limited posture) and runs each chunk as one block (:meth:`ik.balance.BalanceTracker.run`)."""

    def __init__(self, robot: Robot, fps: float, options: ConvertOptions, progress, n_total: int,
                 engine: str = "auto"):
        self.robot, self.fps, self.progress, self.n_total = robot, fps, progress, n_total
        self.options = balance_options(options, engine)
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
            report = (None if self.progress is None
                      else (lambda k: self.progress("balance", done + k, self.n_total)))
            qs, _, _ = self.tracker.run(targets, vel, rots, report)
            out[first:] = qs[1:]
        self.previous = positions[-1]
        return out


def kinematic_configurations(robot: Robot, joints: np.ndarray, base_pos: np.ndarray,
                             base_rot: np.ndarray) -> np.ndarray:
    """Configurations with the base on the scaled pelvis path, lifted so the lower sole is on z = 0."""
    model = robot.model
    data = model.createData()
    qs = np.tile(robot.q_standing, (len(joints), 1))
    qs[:, :3] = base_pos
    qs[:, 3:7] = Rotation.from_matrix(base_rot).as_quat() if len(joints) else np.zeros((0, 4))
    qs[:, robot.idx_q] = joints
    corners = {side: robot.profile.soles[side].corners() for side in robot.sole_frame_ids}
    frames = {side: (model.frames[f].parentJoint, model.frames[f].placement)
              for side, f in robot.sole_frame_ids.items()}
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
