"""The balanced configurations -> the trajectory's arrays and its figures, chunk by chunk.

Per evaluation chunk of frames [a, b): finite-difference velocities and accelerations, the
multibody ZMP and the CoM (:func:`ik.dynamics.trajectory_dynamics`, one pass) with one frame of
context on each side, so they equal the whole-trajectory ones (central differences; one-sided at
the trajectory's ends); the contact wrench of each sole and the joint torques of that motion
(:mod:`ik.contact_wrenches`); the fidelity landmarks and the sole frames from one batched forward
kinematics (:func:`retarget.fidelity.joint_placements`; Pinocchio frame by frame for models it
does not cover). The arrays go to a sink, the figures to a :class:`SummaryBuilder`.
"""

from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin

from ik.contact_wrenches import splitter_for
from ik.dynamics import trajectory_dynamics
from ik.joint_friction import friction_torque, joint_friction
from ik.robot import Robot
from ik.robot_cache import derived
from retarget import fidelity
from retarget.conversion.summary import SummaryBuilder, sole_drift
from retarget.conversion.timeline import ClipBuffer
from stabiliser.support import signed_distance, support_polygon

__all__ = ["TrajectoryEvaluation", "chunk_bounds", "grounded_margins"]


def chunk_bounds(n: int, chunk: int) -> list[tuple[int, int]]:
    """Consecutive [a, b) chunks of n frames (no one-frame chunk at the end: its differences need two)."""
    bounds = list(range(0, n, chunk)) + [n]
    if len(bounds) > 2 and bounds[-1] - bounds[-2] < 2:
        del bounds[-2]
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def landmarks_and_soles(model: pin.Model, configurations: np.ndarray, landmark_ids: dict[str, int],
                        soles: list[int]) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Landmark joint positions and sole placements of M configurations (world, m).

    Returns:
        landmark -> (M, 3); sole rotations (S, M, 3, 3) and positions (S, M, 3).
    """
    m = len(configurations)
    frames = [(model.frames[f].parentJoint, model.frames[f].placement) for f in soles]
    rotations, positions = np.empty((len(soles), m, 3, 3)), np.empty((len(soles), m, 3))
    placed = fidelity.joint_placements(model, configurations,
                                       list(landmark_ids.values()) + [j for j, _ in frames])
    if placed is not None:
        rots, trans = placed
        points = {lm: trans[jid] for lm, jid in landmark_ids.items()}
        for i, (jid, frame) in enumerate(frames):
            rotations[i] = rots[jid] @ frame.rotation
            positions[i] = trans[jid] + rots[jid] @ frame.translation
        return points, rotations, positions
    data = model.createData()
    points = {lm: np.empty((m, 3)) for lm in landmark_ids}
    for k, q in enumerate(configurations):
        pin.forwardKinematics(model, data, q)
        for lm, jid in landmark_ids.items():
            points[lm][k] = data.oMi[jid].translation
        for i, f in enumerate(soles):
            placement = pin.updateFramePlacement(model, data, f)
            rotations[i, k], positions[i, k] = placement.rotation, placement.translation
    return points, rotations, positions


def grounded_margins(zmp: np.ndarray, rotations: np.ndarray, positions: np.ndarray, corners: list[np.ndarray],
                     grounded: np.ndarray) -> np.ndarray:
    """(M,) each frame's ZMP distance inside the support polygon of its grounded soles, m (NaN where
    no sole is on the ground).

    Args:
        zmp: (M, 2) m. rotations, positions: (S, M, 3, 3), (S, M, 3) the soles (world).
        corners: per sole its (4, 3) rectangle corners in the sole frame. grounded: (M, S) bool.
    """
    out = np.full(len(zmp), np.nan)
    for k in range(len(zmp)):
        soles = [corners[i] @ rotations[i, k].T + positions[i, k] for i in np.flatnonzero(grounded[k])]
        if soles:
            out[k] = signed_distance(zmp[k:k + 1], support_polygon(soles))[0]
    return out


class TrajectoryEvaluation:
    """Evaluates configurations as they come (:meth:`add`), chunk by chunk, into a sink.

    Args:
        robot: the robot. fps: frames per second. n: the output frames. n_lead, n_clip: lead-in and
            captured frames (fidelity is measured on the captured ones). chunk: frames per chunk.
        sink: gets the per-frame arrays. landmarks: the human landmarks the buffer's ``human``
            array holds, in order. errors: the store of fidelity errors (see :class:`SummaryBuilder`).
    """

    def __init__(self, robot: Robot, fps: float, n: int, n_lead: int, n_clip: int, chunk: int, sink,
                 landmarks: list[str], errors, contacts: np.ndarray | None = None,
                 human_contacts: np.ndarray | None = None, track_soles: bool = False):
        self.robot, self.fps, self.n, self.n_lead, self.n_clip, self.sink = (
            robot, fps, n, n_lead, n_clip, sink)
        self.contacts = np.ones((n, len(robot.sole_frame_ids)), dtype=bool) if contacts is None else contacts
        self.human_contacts = human_contacts
        # per chunk: sole corners (M, S, 4, 3), base xy (M, 2) (world, m)
        self.sole_track: list[tuple[np.ndarray, ...]] | None = [] if track_soles else None
        self.corners = [robot.profile.soles[side].corners() for side in robot.sole_frame_ids]
        self.landmarks, self.errors = landmarks, errors
        self.bounds = chunk_bounds(n, chunk)
        self.pending = np.zeros((0, robot.model.nq))      # configurations from frame q_start on
        self.q_start = 0
        model = robot.model
        self.landmark_ids = {lm: model.getJointId(j) for lm, j in robot.profile.landmarks.items()}
        self.soles = list(robot.sole_frame_ids.values())
        # built once per robot and thread (the splitter keeps a Pinocchio Data as scratch)
        self.splitter = derived(robot, ("splitter", threading.get_ident()), lambda: splitter_for(robot))
        damping, dry = derived(robot, "joint_friction", lambda: joint_friction(robot.model))
        self.joint_damping, self.joint_friction = damping[robot.idx_v], dry[robot.idx_v]
        self.builder: SummaryBuilder | None = None

    def start(self, q0: np.ndarray, polygon: np.ndarray) -> None:
        """The first configuration (nq,) and the support polygon (K, 2), world, m."""
        self.polygon = polygon
        self.builder = SummaryBuilder(self.robot, self.fps, polygon, q0, self.errors, self.splitter)

    @property
    def next_frame(self) -> int:
        """The first frame not evaluated yet."""
        return self.bounds[0][0] if self.bounds else self.n

    def add(self, qs: np.ndarray, buffer: ClipBuffer, final: bool = False) -> None:
        """The next configurations (M, nq); evaluates every chunk whose frames (and one after) are in."""
        # as the trajectory stores them: base, orientation and actuated joints
        q = np.tile(self.robot.q_standing, (qs.shape[0], 1))
        q[:, :7] = qs[:, :7]
        q[:, self.robot.idx_q] = qs[:, self.robot.idx_q]
        self.pending = np.concatenate([self.pending, q])
        have = self.q_start + self.pending.shape[0]
        while self.bounds and (final or have >= min(self.bounds[0][1] + 1, self.n)):
            a, b = self.bounds.pop(0)
            lo, hi = max(a - 1, 0), min(b + 1, self.n)
            self._chunk(a, b, self.pending[lo - self.q_start:hi - self.q_start], lo, buffer)
            keep = max(b - 1, 0)
            self.pending = self.pending[keep - self.q_start:]
            self.q_start = keep

    def _chunk(self, a: int, b: int, configurations: np.ndarray, lo: int, buffer: ClipBuffer) -> None:
        robot = self.robot
        v, acc, zmp, com = trajectory_dynamics(robot.model, configurations, self.fps)
        inner = configurations[a - lo:b - lo]
        zmp, com = zmp[a - lo:b - lo], com[a - lo:b - lo]
        joint_velocities = v[a - lo:b - lo][:, robot.idx_v]
        grounded = self.contacts[a:b]
        wrenches, torques, levels = self.splitter.split_trajectory(inner, v[a - lo:b - lo],
                                                                   acc[a - lo:b - lo], grounded=grounded)
        for name, rows in (("base_position", inner[:, :3]), ("base_orientation", inner[:, 3:7]),
                           ("joint_positions", inner[:, robot.idx_q]), ("joint_velocities", joint_velocities),
                           ("com", com), ("zmp", zmp), ("contact_wrenches", wrenches),
                           ("joint_torques", torques), ("contacts", grounded)):
            self.sink.append(name, rows)
        if self.human_contacts is not None:
            self.sink.append("human_contacts", self.human_contacts[a:b])
        points, rotations, positions = landmarks_and_soles(robot.model, inner, self.landmark_ids, self.soles)
        if self.sole_track is not None:
            # every corner in the world: R c + origin, (M, S, 4, 3)
            corners = np.stack([np.einsum("mij,kj->mki", rotations[i], c) + positions[i][:, None]
                                for i, c in enumerate(self.corners)], axis=1)
            self.sole_track.append((corners, inner[:, :2].copy()))
        c_lo, c_hi = max(a, self.n_lead), min(b, self.n_lead + self.n_clip)
        errors = None
        if c_hi > c_lo:
            human_all = buffer.get("human", c_lo - self.n_lead, c_hi - self.n_lead)
            human = {lm: human_all[:, i] for i, lm in enumerate(self.landmarks)}
            points = {lm: p[c_lo - a:c_hi - a] for lm, p in points.items()}
            errors = fidelity.errors(human, points)
        margins = None
        if self.sole_track is not None:
            margins = grounded_margins(zmp, rotations, positions, self.corners, grounded)
        self.builder.add(zmp, inner[:, robot.idx_q], joint_velocities,
                         sole_drift(self.builder.sole_start, rotations, positions), errors, margins)
        # the torque use counts what the motors spend on the joints' own friction too
        motor = torques + friction_torque(joint_velocities, self.joint_damping, self.joint_friction)
        self.builder.add_contacts(wrenches, motor, levels)
