"""Human frames -> robot joint targets and base references, chunk by chunk.

For each chain of the profile (parent segment -> child segment -> robot joints), the child's
anatomical orientation relative to its parent (:mod:`retarget.calibration`) is decomposed into the
chain's joint angles about the robot's own axes (:mod:`retarget.mapping`), kept continuous across
chunks. Chains marked relative follow the person relative to the calibration frame, from the
robot's standing posture. The base references are the pelvis orientation relative to the
calibration frame (world) and the pelvis path scaled by the robot/person leg-length ratio (m).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ik.robot import Robot
from retarget import fidelity
from retarget.calibration import anatomical_offsets, anatomical_rotations
from retarget.conversion.options import CHUNK_FRAMES
from retarget.conversion.sources import InMemorySource, MotionSource
from retarget.conversion.statistics import ClipStatistics, clip_statistics, reference_frame
from retarget.mapping import chain_models, decompose
from retarget.motion import HumanMotion

__all__ = ["STEPPING_MESSAGE", "JointTargets", "TargetMapper", "map_motion", "standing_base_rotation"]

STEPPING_MESSAGE = "stepping detected: feet held fixed, lower-body motion not imitated"


def standing_base_rotation(robot: Robot) -> np.ndarray:
    """(3, 3) the base orientation of the standing configuration (world)."""
    return pin.Quaternion(robot.q_standing[6], *robot.q_standing[3:6]).toRotationMatrix()


def active_chains(robot: Robot, offsets: dict, stepping: bool) -> tuple[list, dict[str, str], list[str]]:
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
            warnings.append(f"chain {name} ({', '.join(joints_of[name])}) held at the standing posture: "
                            f"{reason}")
    return active, held, warnings


class TargetMapper:
    """Maps consecutive chunks of a source to joint targets (:meth:`map`).

    Args:
        robot: the robot. source: the clip. ref: the calibration frame.
        statistics: the clip's :class:`ClipStatistics` (stepping holds the legs; the leg length
            scales the pelvis path).
        imitate_legs: a stepping clip's legs are imitated (kinematic stepping) instead of held.

    Attributes:
        held: chain name -> why it holds the standing posture. warnings: lines to report.
        stepping: whether the clip steps. landmarks: the human fidelity landmarks the clip has.
    """

    def __init__(self, robot: Robot, source: MotionSource, ref: int, statistics: ClipStatistics,
                 imitate_legs: bool = False):
        calib = source.frames(ref, ref + 1)             # the calibration frame, as frame 0
        self.robot, self.ref = robot, ref
        self.offsets = anatomical_offsets(calib, 0)
        self.standing = robot.joint_positions(robot.q_standing)
        self.stepping = statistics.feet.stepping
        hold_legs = self.stepping and not imitate_legs
        self.active, self.held, self.warnings = active_chains(robot, self.offsets, hold_legs)
        self.pelvis_base = "pelvis" in self.offsets and not hold_legs
        self.r_base = standing_base_rotation(robot)
        self.pelvis_ref = (anatomical_rotations(calib, 0, 0, 1, self.offsets, ["pelvis"])["pelvis"][0]
                           if self.pelvis_base else None)
        self.needed = sorted({s for c in self.active for s in (c.spec.parent_segment, c.spec.child_segment)}
                             | ({"pelvis"} if self.pelvis_base else set()))
        self.scale = robot.leg_length() / statistics.leg_length
        self.pelvis_at_ref = calib.position("pelvis")[0].copy()
        self.landmarks = {lm: calib.index(seg)
                          for lm, seg in fidelity.HUMAN_LANDMARK_SEGMENT.items() if calib.has(seg)}
        self.previous: dict[str, np.ndarray | None] = {c.name: None for c in self.active}
        self.at_ref: dict[str, np.ndarray] = {}
        if any(c.spec.relative for c in self.active) and ref >= source.chunk:
            self._calibrate(source)

    def _calibrate(self, source: MotionSource) -> None:
        """The relative chains' angles at the calibration frame when it lies beyond the first chunk:
        the chunks up to it mapped once (continuity as in the real pass), then the state reset."""
        for a, part in source.chunks():
            if a + part.n_frames > self.ref:
                angles = self._raw(part)[0]
                self.at_ref = {c.name: angles[self.ref - a, c.joints].copy()
                               for c in self.active if c.spec.relative}
                break
            self._raw(part)
        self.previous = {c.name: None for c in self.active}

    def _raw(self, part: HumanMotion) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """The part's joint angles (M, J) rad before the relative chains' offset, valid (M, J), and the
        anatomical orientations (M, 3, 3) of the segments needed; carries each chain's continuity."""
        m = part.n_frames
        angles = np.tile(self.standing, (m, 1))
        valid = np.ones((m, self.robot.n_joints), dtype=bool)
        anat = anatomical_rotations(part, 0, 0, m, self.offsets, self.needed)
        for chain in self.active:
            spec = chain.spec
            ok = (part.valid[:, part.index(spec.parent_segment)]
                  & part.valid[:, part.index(spec.child_segment)])
            valid[:, chain.joints] = ok[:, None]
            rel = np.swapaxes(anat[spec.parent_segment], -1, -2) @ anat[spec.child_segment]
            q = decompose(rel, chain, self.previous[chain.name])
            angles[:, chain.joints] = q
            self.previous[chain.name] = q[-1]
        return angles, valid, anat

    def map(self, a: int, part: HumanMotion) -> dict[str, np.ndarray]:
        """Frames [a, a + M) of the clip mapped (chunks in order, from frame 0).

        Returns:
            angles (M, J) rad (standing values for joints no chain drives), valid (M, J) bool
            (False: not measured), base_rotation (M, 3, 3) world, base_position (M, 3) m,
            human (M, L, 3) the fidelity landmarks (world, m).
        """
        m = part.n_frames
        angles, valid, anat = self._raw(part)
        if self.pelvis_base:
            base_rot = (anat["pelvis"] @ self.pelvis_ref.T) @ self.r_base
        else:
            base_rot = np.tile(self.r_base, (m, 1, 1))
        for chain in self.active:
            if chain.spec.relative:
                if a <= self.ref < a + m and chain.name not in self.at_ref:
                    self.at_ref[chain.name] = angles[self.ref - a, chain.joints].copy()
                angles[:, chain.joints] = (self.standing[chain.joints]
                                           + (angles[:, chain.joints] - self.at_ref[chain.name]))
        base_pos = self.robot.q_standing[:3] + self.scale * (part.position("pelvis") - self.pelvis_at_ref)
        human = (np.stack([part.positions[:, i] for i in self.landmarks.values()], axis=1) if self.landmarks
                 else np.zeros((m, 0, 3)))
        return {"angles": angles, "valid": valid, "base_rotation": base_rot, "base_position": base_pos,
                "human": human}


@dataclass
class JointTargets:
    """Mapped robot joint targets of a whole clip (:func:`map_motion`).

    Attributes:
        angles: (N, J) rad (standing values for joints no chain drives).
        valid: (N, J) bool, measured (False: predicted/held).
        held: chain name -> reason, for chains that hold the standing posture.
        reference_frame: the calibration frame.
        base_rotation: (N, 3, 3) base orientation reference (world).
        base_position: (N, 3) scaled pelvis trajectory (the base reference), m.
        stepping: whether the clip steps (legs then held).
        foot_displacement: the largest horizontal foot displacement, m.
        warnings: lines to report.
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


def map_motion(motion: HumanMotion, robot: Robot, calibration: str | int = "auto",
               chunk: int = CHUNK_FRAMES) -> JointTargets:
    """Calibrate and map a whole clip to robot joint targets (no smoothing or limiting), as the
    conversion does chunk by chunk (:class:`TargetMapper`)."""
    source = InMemorySource(motion, chunk)
    ref = reference_frame(source, calibration)
    stats = clip_statistics(source, ref, calibration)
    mapper = TargetMapper(robot, source, ref, stats)
    parts = [mapper.map(a, part) for a, part in source.chunks()]
    whole = {key: np.concatenate([p[key] for p in parts]) for key in ("angles", "valid", "base_rotation",
                                                                       "base_position")}
    return JointTargets(whole["angles"], whole["valid"], mapper.held, ref, whole["base_rotation"],
                        whole["base_position"], mapper.stepping, stats.feet.max_displacement, mapper.warnings)
