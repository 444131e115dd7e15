"""The kinematic stepping stage of a conversion: the person's contact phases -> robot footsteps ->
whole-body IK with the soles on them (:class:`ik.stepping.SteppingTracker`), chunk by chunk.

Used when the clip steps and the balance stage is off (``stabilise=False``, ``stepping="auto"``):
the legs are imitated, every stance sole is flat on z = 0 and fixed for its whole stance, the
swinging sole follows its swing path (:mod:`retarget.footsteps`), and the joint limits hold by
construction. The plan is made once from the clip's foot tracks (:class:`ClipStatistics.tracks`)
and laid on the output timeline: during the lead-in the soles stand where the robot stands, during
the held end on their last footsteps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ik.robot import Robot
from ik.stepping import SteppingTracker, sole_placement
from retarget.contacts import ContactPhases, detect_contacts
from retarget.conversion.options import CHUNK_FRAMES
from retarget.conversion.sources import InMemorySource
from retarget.conversion.statistics import ClipStatistics, clip_statistics, reference_frame
from retarget.conversion.stepping_figures import path_length, stepping_figures
from retarget.footsteps import FootstepPlan, StepLimits, plan_footsteps
from retarget.gait_timing import TimingLimits

__all__ = ["NO_CONTACT_MESSAGE", "ChunkedStepping", "SteppingPlan", "motion_plan", "plan_stepping",
           "step_limits"]

NO_CONTACT_MESSAGE = ("stepping: the person's feet never rest on the detected ground (both feet need a "
                      "stance phase); feet held fixed instead, lower-body motion not imitated")

#: Smallest swing height of a robot sole, m.
MIN_CLEARANCE = 0.04
#: Share of the straight-leg reach a footstep may use.
REACH_SHARE = 0.9
#: A landing sole this close to its footstep (m, rad) lands on it; farther, the footstep moves.
LANDING_TOLERANCE = 1e-4
#: A sole still higher than 10 x LANDING_TOLERANCE (m) or tilted more than this (rad) when it should
#: land keeps descending (flat, at LANDING_SPEED m/s) and lands when it reaches the floor.
LANDING_TILT = 0.01
LANDING_SPEED = 0.5
#: The hip height (share of the standing one) the reach is measured at: a long step lowers the base.
CROUCH = 0.92


@dataclass(frozen=True)
class SteppingPlan:
    """The footstep plan on the output timeline (N = lead-in + clip + held end frames).

    Attributes:
        sole_positions: (N, 2, 3) sole origins (left, right), world, m. sole_yaws: (N, 2) rad.
        contacts: (N, 2) bool, the robot's soles in stance. human_contacts: (N, 2) bool, the person's
            feet (the lead-in and held end: as at the clip's first and last frame).
        base_xy: (N, 2) the base reference, world, m.
        fade: (N, 2) the share of the latest footstep in each sole's placement
            (:attr:`retarget.footsteps.FootstepPlan.fade`).
        footsteps: (K, 9) :data:`retarget.footsteps.FOOTSTEP_COLUMNS`, frames of the output timeline.
        phases: the person's contact phases (clip frames). plan: the clip's footstep plan.
        scale: the robot/person leg-length ratio.
    """

    sole_positions: np.ndarray
    sole_yaws: np.ndarray
    contacts: np.ndarray
    human_contacts: np.ndarray
    base_xy: np.ndarray
    fade: np.ndarray
    footsteps: np.ndarray
    phases: ContactPhases
    plan: FootstepPlan
    scale: float


def standing_soles(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The soles of the standing configuration: origins (2, 3) m and yaws (2,) rad (left, right)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_standing)
    placements = [data.oMf[robot.sole_frame_ids[side]] for side in ("left", "right")]
    return (np.array([m.translation for m in placements]),
            np.array([np.arctan2(m.rotation[1, 0], m.rotation[0, 0]) for m in placements]))


def step_limits(robot: Robot) -> StepLimits:
    """A robot's :class:`retarget.footsteps.StepLimits` from its model and profile: the reach from
    the straight leg (hip to sole at the anatomical neutral) with the hip at :data:`CROUCH` times
    its standing height."""
    model, data = robot.model, robot.model.createData()
    reach = []
    for q in (robot.q_neutral, robot.q_standing):
        pin.framesForwardKinematics(model, data, q)
        hip = data.oMi[model.getJointId(robot.profile.landmarks["left_hip"])].translation
        sole = data.oMf[robot.sole_frame_ids["left"]].translation
        reach.append(hip - sole)
    straight, standing = float(np.linalg.norm(reach[0])), CROUCH * float(reach[1][2])
    per_leg = np.sqrt(max(straight**2 - standing**2, 0.0))
    x0 = min(s.x[0] for s in robot.profile.soles.values())
    x1 = max(s.x[1] for s in robot.profile.soles.values())
    half = max(max(abs(s.y[0]), abs(s.y[1])) for s in robot.profile.soles.values())
    return StepLimits(reach=REACH_SHARE * 2.0 * per_leg, separation=2.0 * half + 0.02,
                      clearance=MIN_CLEARANCE,
                      sole=(x0, x1, -half, half))


def plan_stepping(robot: Robot, stats: ClipStatistics, scale: float, fps: float, n_lead: int, n_clip: int,
                  n_out: int, timing: TimingLimits | None = None) -> SteppingPlan | None:
    """The clip's stepping plan on the output timeline, or None when the person's feet are never
    both found on the ground (:data:`NO_CONTACT_MESSAGE`: the conversion holds the feet instead).

    The plan covers the lead-in and the held end too: a foot the person has in the air at the first
    captured frame lifts during the lead-in (so its first swing lasts as long as the person's
    typical swing), and one still in the air at the last lands during the held end, below where the
    person's foot is at the end (when the held end is long enough). ``timing``: adapt the schedule
    to what the robot can follow (:func:`retarget.gait_timing.adapt_timing`); None keeps the person's."""
    tracks = stats.tracks
    if tracks is None or not tracks.valid[:, :, 0].any(axis=0).all():
        return None
    phases = detect_contacts(tracks.heel, tracks.toe, tracks.valid, fps)
    if not phases.stance.any(axis=0).all():
        return None

    def framed(clip):
        return np.concatenate([np.repeat(clip[:1], n_lead, axis=0), clip,
                               np.repeat(clip[-1:], n_out, axis=0)])

    stance = framed(phases.stance)
    swing = _typical_swing(phases)
    for side in (0, 1):
        if not phases.stance[0, side]:
            first = phases.intervals(side)[0][0]
            early = min(n_lead, max(swing - first, 0))
            stance[:n_lead - early, side], stance[n_lead - early:n_lead, side] = True, False
        if not phases.stance[-1, side] and n_out:
            last = phases.intervals(side)[-1][1]
            late = min(n_out - 1, max(swing - (n_clip - 1 - last), 0))
            end = n_lead + n_clip
            stance[end:end + late, side], stance[end + late:, side] = False, True
    timeline = ContactPhases(phases.fps, stance, phases.ground)
    soles, yaws = standing_soles(robot)
    plan = plan_footsteps(timeline, framed(tracks.heel), framed(tracks.toe), framed(tracks.valid),
                          framed(tracks.pelvis), scale, soles, yaws, robot.q_standing[:3], step_limits(robot),
                          captured=(n_lead, n_lead + n_clip), timing=timing)
    return SteppingPlan(sole_positions=plan.positions, sole_yaws=plan.yaws, contacts=plan.contacts,
                        human_contacts=framed(phases.stance), base_xy=plan.base_xy, fade=plan.fade,
                        footsteps=plan.footsteps, phases=phases, plan=plan, scale=scale)


def motion_plan(robot: Robot, motion, timing: TimingLimits | None = None, lead_in: float = 1.0,
                lead_out: float = 0.5) -> SteppingPlan | None:
    """The stepping plan a conversion of ``motion`` (:class:`retarget.motion.HumanMotion`) with these
    lead-in and held-end durations (s) and default calibration makes (:func:`plan_stepping`)."""
    source = InMemorySource(motion, CHUNK_FRAMES)
    ref = reference_frame(source, "auto")
    stats = clip_statistics(source, ref, "auto")
    fps = source.fps
    n_clip = source.n_frames - stats.dropped_frames
    n_lead, n_out = int(round(lead_in * fps)), int(round(lead_out * fps))
    return plan_stepping(robot, stats, robot.leg_length() / stats.leg_length, fps, n_lead, n_clip,
                         n_out, timing)


def _typical_swing(phases: ContactPhases) -> int:
    """The median swing of the clip (frames between a foot's stances), or 0.4 s without one."""
    gaps = [b2 - a1 - 1 for side in (0, 1)
            for (_, a1), (b2, _) in zip(phases.intervals(side)[:-1], phases.intervals(side)[1:], strict=True)]
    return int(np.median(gaps)) if gaps else int(round(0.4 * phases.fps))


class ChunkedStepping:
    """:class:`ik.stepping.SteppingTracker` across chunks: output frame k from its limited posture,
    base reference and the plan's sole placements; frame 0 is stepped from the standing base.

    A swing sole that could not follow its path (a joint bound stopped it) lands where it is: at
    touch-down the footstep moves to the sole's placement (flat, on z = 0), so the stance starts
    without a jump and stays fixed; the shift fades out over the next swing. :attr:`footsteps` are
    the plan's footsteps with those shifts (:attr:`shifted`: how many)."""

    def __init__(self, robot: Robot, fps: float, plan: SteppingPlan):
        self.robot, self.fps, self.plan = robot, fps, plan
        self.tracker: SteppingTracker | None = None
        self.offsets = np.zeros((2, 3))                 # per sole: x, y (m), yaw (rad) shift
        self.targets = np.zeros((2, 3))                 # per sole: the latest target x, y, yaw
        self.footsteps = plan.footsteps.copy()
        self.contacts = plan.contacts.copy()            # the stance the soles had (landings end late)
        self.shifted = 0
        self.late_frames = 0

    def run(self, a: int, positions: np.ndarray, base_positions: np.ndarray,
            rotations: np.ndarray) -> np.ndarray:
        """Configurations (n, nq) of output frames a .. a+n-1 from their limited joint positions
        (n, J) rad, base references (n, 3) m (only z is used: x, y come from the plan) and base
        orientations (n, 3, 3)."""
        robot, plan = self.robot, self.plan
        if self.tracker is None:
            q = robot.q_standing.copy()
            q[robot.idx_q] = positions[0]
            q[:3] = robot.q_standing[:3]
            self.tracker = SteppingTracker(robot, self.fps, q)
        out = np.empty((len(positions), robot.model.nq))
        for i in range(len(positions)):
            k = a + i
            base = np.array([plan.base_xy[k, 0], plan.base_xy[k, 1], base_positions[i, 2]])
            soles = [self._sole_target(k, side) for side in (0, 1)]
            landing = [side for side in (0, 1)
                       if k > 0 and self.contacts[k, side] and not self.contacts[k - 1, side]]
            before = self.tracker.state()
            out[i] = self.tracker.step(positions[i], base, rotations[i], soles, list(self.contacts[k]))
            if landing and self.tracker.relaxed_frames > before[1]:
                # the soles cannot both stand yet (a joint bound): the landing one keeps descending
                self.tracker.restore(before)
                self.contacts[k, landing] = False
                self.late_frames += len(landing)
                out[i] = self.tracker.step(positions[i], base, rotations[i], soles, list(self.contacts[k]))
        return out

    def _sole_target(self, k: int, side: int):
        """The placement sole ``side`` is asked for at frame k (and its stance flag, set in
        :attr:`contacts`): the plan's, shifted by the footstep's shift; a sole that should have
        landed but is still above the floor (or tilted) descends at :data:`LANDING_SPEED` first."""
        plan = self.plan
        height = 0.0
        if k > 0 and plan.contacts[k, side] and not self.contacts[k - 1, side]:
            placement = self.tracker.config.frame_placement(self.tracker.frames[side])
            tilt = float(np.arccos(np.clip(placement.rotation[2, 2], -1.0, 1.0)))
            if placement.translation[2] > LANDING_TOLERANCE * 10 or tilt > LANDING_TILT:
                self.contacts[k, side] = False
                self.late_frames += 1
                height = max(float(placement.translation[2]) - LANDING_SPEED / self.fps, 0.0)
            else:
                self._touch_down(k, side)
        shift = self.offsets[side] * plan.fade[k, side]
        position = plan.sole_positions[k, side] + np.array([shift[0], shift[1], height])
        yaw = plan.sole_yaws[k, side] + shift[2]
        self.targets[side] = (position[0], position[1], yaw)
        return sole_placement(position, yaw)

    def _touch_down(self, k: int, side: int) -> None:
        """Sole ``side`` lands at frame k: its footstep moves to where the sole is (if it is off)."""
        config = self.tracker.config
        placement = config.frame_placement(self.tracker.frames[side])
        yaw = float(np.arctan2(placement.rotation[1, 0], placement.rotation[0, 0]))
        # the lag behind the previous frame's target becomes the footstep's shift
        shift = np.array([*placement.translation[:2], yaw]) - self.targets[side]
        shift[2] = (shift[2] + np.pi) % (2 * np.pi) - np.pi
        if np.max(np.abs(shift)) < LANDING_TOLERANCE:
            shift[:] = 0.0
        else:
            self.shifted += 1
        self.offsets[side] = self.offsets[side] * self.plan.fade[k - 1, side] + shift
        rows = np.flatnonzero((self.footsteps[:, 0] == side) & (self.footsteps[:, 4] <= k)
                              & (self.footsteps[:, 5] >= k))
        self.footsteps[rows, 1:4] = (*(self.plan.sole_positions[k, side, :2] + self.offsets[side, :2]),
                                     self.plan.sole_yaws[k, side] + self.offsets[side, 2])
        self.footsteps[rows, 4] = k


def plan_figures(plan: SteppingPlan, evaluation, stats: ClipStatistics, fps: float, n_lead: int,
                 n_clip: int, stepper: ChunkedStepping | None = None) -> dict:
    """The stepping figures (:func:`retarget.conversion.stepping_figures.stepping_figures`) of a
    conversion from its plan and the soles and base its evaluation tracked
    (:attr:`retarget.conversion.evaluation.TrajectoryEvaluation.sole_track`)."""
    corners, base = (np.concatenate([t[i] for t in evaluation.sole_track]) for i in range(2))
    person = plan.scale * path_length(stats.tracks.pelvis[:, :2], fps)
    figures = stepping_figures(corners, evaluation.contacts, plan.human_contacts, base, person, fps,
                               slice(n_lead, n_lead + n_clip))
    figures["footsteps_adjusted"] = plan.plan.adjusted
    figures["footsteps_shifted_at_landing"] = 0 if stepper is None else stepper.shifted
    figures["late_landing_frames"] = 0 if stepper is None else stepper.late_frames
    return figures
