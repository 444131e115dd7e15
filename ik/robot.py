"""Robot model and profile: a floating-base Pinocchio model plus what the pipeline needs to know.

A *profile* (YAML, ``data/robots/<name>.yaml``; read and checked by :mod:`ik.profile`, every key in
:mod:`ik.profile_schema`) names the sole frames and sole rectangles, the anatomical neutral and
standing configurations, the joint groups, which human segment pair drives which joint chain, the
landmark joints for the fidelity measure, how the URDF root link is turned from the convention, and
limits that replace the URDF's. Any URDF works with a profile; a profile naming frames or joints that
the URDF lacks is rejected with the list of bad names and the line of the first.

The model's floating base is the convention frame (x forward, z up): where the profile turns the
root link (``base:``), :func:`ik.frame_conventions.turn_root_body` re-expresses the root body in it,
so every engine and check sees a base that faces +x.

Configuration vectors follow Pinocchio: ``q`` (nq,) = [base position (3), base quaternion x,y,z,w
(4), joint angles]; ``v`` (nv,) = [base linear (3), base angular (3) in the base frame, joint
velocities]. Actuated joints are the model's 1-DoF joints, in model order; :attr:`Robot.joint_names`.
"""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize_scalar

from ik.errors import ProfileError, ProfileWarning
from ik.frame_conventions import describe_turn, turn_root_body
from ik.models import bundled_profile
from ik.profile import ChainSpec, RobotProfile, SoleSpec, load_profile
from ik.robot_cache import cached_build, derived, file_digest

__all__ = ["PLACEHOLDER_VELOCITY", "ChainSpec", "Robot", "RobotProfile", "SoleSpec", "load_profile",
           "load_robot", "sole_from_contact_spheres"]

#: A URDF velocity limit at least this large on every joint (rad/s) is taken for a placeholder.
PLACEHOLDER_VELOCITY = 50.0


class Robot:
    """A floating-base robot model with its profile.

    Attributes:
        model: the Pinocchio model (root joint: free flyer), with sole frames added where the
            profile defines them on a parent link.
        profile: the :class:`RobotProfile`.
        joint_names: (J,) actuated joint names in model order.
        lower, upper: (J,) joint position limits, rad.
        velocity_limit: (J,) joint velocity limits, rad/s.
        q_standing: (nq,) standing configuration, soles flat on z = 0, centred on the origin.
        q_neutral: (nq,) anatomical neutral configuration (same base as standing).
    """

    def __init__(self, profile: RobotProfile):
        self.profile = profile
        self.name = profile.name
        if not Path(profile.urdf).is_file():
            raise ProfileError(f"URDF not found: {profile.urdf}")
        try:
            self.model = pin.buildModelFromUrdf(str(profile.urdf), pin.JointModelFreeFlyer())
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError with multi-line text
            raise ProfileError(f"{profile.urdf}: cannot build a model ({str(exc).splitlines()[0]})") from None
        turn_root_body(self.model, profile.base_rotation)
        self._add_sole_frames()
        self._validate()
        m = self.model
        self.joint_ids = [j for j in range(2, m.njoints) if m.joints[j].nq == 1]
        self.joint_names = [m.names[j] for j in self.joint_ids]
        self.idx_q = np.array([m.joints[j].idx_q for j in self.joint_ids])
        self.idx_v = np.array([m.joints[j].idx_v for j in self.joint_ids])
        self._override_limits()
        self.lower = m.lowerPositionLimit[self.idx_q].copy()
        self.upper = m.upperPositionLimit[self.idx_q].copy()
        self.velocity_limit = m.velocityLimit[self.idx_v].copy()
        self.sole_frame_ids = {side: m.getFrameId(s.frame) for side, s in profile.soles.items()}
        self.q_neutral = self._straighten_hinges(self._configuration_from(profile.neutral))
        self.q_standing = self._place_on_ground(self._configuration_from(profile.standing))
        self.q_neutral[:7] = self.q_standing[:7]

    # ----------------------------------------------------------------------------------------------
    def _add_sole_frames(self) -> None:
        m = self.model
        for sole in self.profile.soles.values():
            if m.existFrame(sole.frame) or sole.parent is None:
                continue
            if not m.existFrame(sole.parent):
                continue  # reported by _validate
            parent_frame = m.frames[m.getFrameId(sole.parent)]
            rotation = np.eye(3) if sole.rotation is None else np.array(sole.rotation)
            placement = parent_frame.placement * pin.SE3(rotation, np.asarray(sole.offset))
            m.addFrame(pin.Frame(sole.frame, parent_frame.parentJoint, m.getFrameId(sole.parent),
                                 placement, pin.FrameType.OP_FRAME))

    def _validate(self) -> None:
        m, p = self.model, self.profile
        joint_names = set(m.names)
        bad_frames = [(f"soles.{s.side}.frame", s.frame) for s in p.soles.values()
                      if not m.existFrame(s.frame)]
        bad_frames += [(f"soles.{s.side}.parent", s.parent) for s in p.soles.values()
                       if s.parent and not m.existFrame(s.parent)]
        named = [(f"neutral.{n}", n) for n in p.neutral] + [(f"standing.{n}", n) for n in p.standing]
        named += [(f"landmarks.{k}", n) for k, n in p.landmarks.items()]
        named += [(f"groups.{g}", n) for g, group in p.groups.items() for n in group]
        named += [(f"chains.{c.name}", n) for c in p.chains for n in c.joints]
        named += [(f"limits.velocity.{n}", n) for n in p.velocity_limits]
        named += [(f"limits.torque.{n}", n) for n in p.torque_limits]
        named += [(f"dynamics.armature.{n}", n) for n in p.armature]
        bad_joints = [(key, n) for key, n in named if n not in joint_names]
        if bad_frames or bad_joints:
            parts = []
            if bad_frames:
                parts.append(f"frames {sorted({n for _, n in bad_frames})}")
            if bad_joints:
                parts.append(f"joints {sorted({n for _, n in bad_joints})}")
            first = min(bad_frames + bad_joints, key=lambda item: p.lines.get(item[0], 0))
            raise ProfileError(f"{p.where(first[0])}: {first[0]}: profile names {' and '.join(parts)} "
                               f"that {p.urdf.name} lacks")
        for chain in p.chains:
            for name in chain.joints:
                if m.joints[m.getJointId(name)].nv != 1:
                    raise ProfileError(f"{p.where(f'chains.{chain.name}')}: chains.{chain.name}: {name} "
                                       "is not a 1-DoF revolute joint")

    def _override_limits(self) -> None:
        """The profile's velocity and torque limits replace the URDF's in the model, and its motors'
        armature enters the model (so every engine and check sees them: Pinocchio adds the armature to
        the mass matrix and the inverse dynamics); a warning where every remaining URDF velocity limit
        looks like a placeholder."""
        m, p = self.model, self.profile
        for table, limits in ((p.velocity_limits, m.velocityLimit), (p.torque_limits, m.effortLimit),
                              (p.armature, m.armature)):
            for name, value in table.items():
                limits[m.joints[m.getJointId(name)].idx_v] = value
        own = [i for i, n in zip(self.idx_v, self.joint_names, strict=True) if n not in p.velocity_limits]
        if own and np.all(m.velocityLimit[own] >= PLACEHOLDER_VELOCITY):
            low = float(np.min(m.velocityLimit[own]))
            warnings.warn(ProfileWarning(
                f"{p.source}: {len(own)} joints have URDF velocity limits >= {low:g} rad/s, which look like "
                f"placeholders (the limiter keeps 0.8 of them, so it would never act); give the real ones "
                f"under limits: velocity:"), stacklevel=3)

    def _configuration_from(self, values: dict[str, float]) -> np.ndarray:
        q = pin.neutral(self.model)
        for name, value in values.items():
            q[self.model.joints[self.model.getJointId(name)].idx_q] = value
        return q

    def _straighten_hinges(self, q: np.ndarray) -> np.ndarray:
        """Set elbow and knee joints the profile's ``neutral`` leaves out to where the limb is straight.

        A limb is straight when its three landmarks (shoulder, elbow, wrist; hip, knee, ankle) are
        collinear; link offsets make that differ from zero (TALOS: about +8.5 degrees at the elbow,
        outside its range, which is fine for a reference geometry).
        """
        lm = self.profile.landmarks
        m = self.model
        data = m.createData()
        for side in ("left", "right"):
            for a, b, c in (("shoulder", "elbow", "wrist"), ("hip", "knee", "ankle")):
                names = [lm.get(f"{side}_{x}") for x in (a, b, c)]
                if None in names or names[1] in self.profile.neutral:
                    continue
                jid = m.getJointId(names[1])
                iq = m.joints[jid].idx_q
                ids = [m.getJointId(n) for n in names]

                def bend(angle: float, iq: int = iq, ids: list[int] = ids) -> float:
                    qq = q.copy()
                    qq[iq] = angle
                    pin.forwardKinematics(m, data, qq)
                    p0, p1, p2 = (data.oMi[i].translation for i in ids)
                    u, v = p1 - p0, p2 - p1
                    return -float(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)))

                res = minimize_scalar(bend, bounds=(q[iq] - np.pi / 2, q[iq] + np.pi / 2), method="bounded",
                                      options={"xatol": 1e-10})
                q[iq] = res.x
        return q

    def _place_on_ground(self, q: np.ndarray) -> np.ndarray:
        """Put the base so both soles are on z = 0 and centred on the world origin."""
        q = q.copy()
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        soles = [data.oMf[fid] for fid in self.sole_frame_ids.values()]
        mid = 0.5 * (soles[0].translation + soles[1].translation)
        q[:3] -= mid
        tilt = max(np.linalg.norm(s.rotation - np.eye(3)) for s in soles)
        if tilt > 1e-3:
            side, sole = max(zip(self.sole_frame_ids, soles, strict=True),
                             key=lambda item: np.linalg.norm(item[1].rotation - np.eye(3)))
            base_R_sole = data.oMi[1].rotation.T @ sole.rotation
            frame = f"the {side} sole frame {self.profile.soles[side].frame}"
            raise ProfileError(f"{self.profile.where('standing')}: the standing configuration does not put "
                               f"the soles flat: {describe_turn(sole.rotation, frame, base_R_sole)}")
        if abs(soles[0].translation[2] - soles[1].translation[2]) > 1e-6:
            raise ProfileError(f"{self.profile.source}: the standing configuration puts the soles "
                               "at different heights")
        return q

    # ----------------------------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def joint_index(self, name: str) -> int:
        """Index of an actuated joint in :attr:`joint_names`."""
        return self.joint_names.index(name)

    def joints_of(self, names) -> np.ndarray:
        """Indices (into :attr:`joint_names`) of the given joint names."""
        return np.array([self.joint_names.index(n) for n in names], dtype=int)

    def configuration(self, joint_positions: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """(nq,) configuration from (J,) joint angles and an optional (7,) base pose [xyz, quat xyzw]."""
        q = self.q_standing.copy()
        if base is not None:
            q[:7] = base
        q[self.idx_q] = joint_positions
        return q

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """(J,) actuated joint angles of a configuration (nq,) or (N, nq)."""
        return q[..., self.idx_q]

    def leg_length(self) -> float:
        """Hip-to-ankle distance at the anatomical neutral (m), mean of both legs (computed once)."""
        return derived(self, "leg_length", self._leg_length)

    def _leg_length(self) -> float:
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, self.q_neutral)
        lengths = []
        for side in ("left", "right"):
            hip = self.profile.landmarks.get(f"{side}_hip")
            ankle = self.profile.landmarks.get(f"{side}_ankle")
            if hip and ankle:
                a = data.oMi[self.model.getJointId(hip)].translation
                b = data.oMi[self.model.getJointId(ankle)].translation
                lengths.append(np.linalg.norm(a - b))
        if not lengths:
            raise ProfileError(f"{self.profile.source}: landmarks left_hip/left_ankle are needed "
                               "for the leg length")
        return float(np.mean(lengths))


def load_robot(robot: str = "talos", urdf: str | Path | None = None,
               profile: str | Path | None = None) -> Robot:
    """Load a bundled robot by name, or any URDF with a profile.

    Args:
        robot: bundled profile name (``talos``, ``g1``); ignored when ``profile`` is given.
        urdf: a URDF path that replaces the profile's.
        profile: a profile YAML path.

    A process builds each robot once (:mod:`ik.robot_cache`: keyed by the profile's and the URDF's
    contents); the returned Robot is shared, so callers must not modify it.
    """
    path = Path(profile) if profile is not None else bundled_profile(robot)
    # one build per set of inputs in a process (the files' contents, and where the model folder is)
    key = (file_digest(path), file_digest(urdf), os.environ.get("EXAMPLE_ROBOT_DATA_MODEL_DIR"))
    return cached_build(key, lambda: Robot(load_profile(path, urdf=urdf)),
                        lambda built, seen: file_digest(built.profile.urdf) == seen[0],
                        lambda built: (file_digest(built.profile.urdf),))


def sole_from_contact_spheres(urdf: str | Path,
                              link: str) -> tuple[float, tuple[float, float], tuple[float, float]]:
    """Sole plane height and rectangle of a link whose collision geometry is contact spheres.

    Returns:
        (z, (x_min, x_max), (y_min, y_max)) in the link frame (m): z is the lowest sphere bottom;
        x spans the sphere centres; y is the narrowest half-width over the front and back pairs
        (the largest rectangle inside the contact hull).
    """
    root = ET.parse(str(urdf)).getroot()
    for node in root.iter("link"):
        if node.get("name") != link:
            continue
        centres, radii = [], []
        for col in node.iter("collision"):
            sphere = col.find("geometry/sphere")
            origin = col.find("origin")
            if sphere is None or origin is None:
                continue
            centres.append([float(v) for v in origin.get("xyz", "0 0 0").split()])
            radii.append(float(sphere.get("radius")))
        if not centres:
            break
        c = np.array(centres)
        z = float(np.min(c[:, 2] - np.array(radii)))
        x = (float(c[:, 0].min()), float(c[:, 0].max()))
        back = c[np.isclose(c[:, 0], x[0])][:, 1]
        front = c[np.isclose(c[:, 0], x[1])][:, 1]
        half = min(np.abs(back).min(), np.abs(front).min())
        return z, x, (-float(half), float(half))
    raise ProfileError(f"{urdf}: link {link} has no collision spheres")
