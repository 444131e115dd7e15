"""Synthetic reference trajectories with a known answer, to check the physics check itself.

* :func:`standing` holds the standing configuration: a balanced robot must stay up.
* :func:`leaning` tips the whole body forward about the ankles, soles flat on the floor, until the
  centre of mass is a given distance in front of where it stood: beyond the toes the robot must fall.

Both return a :class:`retarget.trajectory.Trajectory` like ``retarget convert`` writes (world frame,
z up, soles on z = 0), with the CoM, the multibody ZMP and the support polygon filled in.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ik.dynamics import trajectory_zmp
from ik.robot import Robot
from retarget.trajectory import Trajectory
from stabiliser.support import support_polygon


def _trajectory(robot: Robot, configurations: np.ndarray, fps: float, source: str) -> Trajectory:
    model = robot.model
    data = model.createData()
    com = np.array([pin.centerOfMass(model, data, q) for q in configurations])
    pin.framesForwardKinematics(model, data, configurations[0])
    corners = []
    for side, sole in robot.profile.soles.items():
        placement = data.oMf[robot.sole_frame_ids[side]]
        corners.append((placement.rotation @ sole.corners().T).T + placement.translation)
    joints = configurations[:, 7:]
    velocities = np.gradient(joints, 1.0 / fps, axis=0) if len(joints) > 1 else np.zeros_like(joints)
    return Trajectory(fps=fps, robot=robot.name, joint_names=list(robot.joint_names),
                      base_position=configurations[:, :3].copy(),
                      base_orientation=configurations[:, 3:7].copy(),
                      joint_positions=joints.copy(), joint_velocities=velocities, com=com,
                      zmp=trajectory_zmp(model, configurations, fps),
                      support_polygon=support_polygon(corners), metadata={"source": source})


def standing(robot: Robot, seconds: float = 3.0, fps: float = 30.0) -> Trajectory:
    """The standing configuration held for ``seconds``."""
    n = int(round(seconds * fps)) + 1
    return _trajectory(robot, np.tile(robot.q_standing, (n, 1)), fps, "synthetic: standing")


def _ankle_pitch_joints(robot: Robot) -> list[int]:
    """Indices (into the configuration) of the ankle pitch joints: the profile's ankle landmarks."""
    out = []
    for side in ("left", "right"):
        name = robot.profile.landmarks.get(f"{side}_ankle")
        if name is None:
            raise ValueError(f"{robot.name}: the profile has no {side}_ankle landmark")
        out.append(robot.model.joints[robot.model.getJointId(name)].idx_q)
    return out


def lean(robot: Robot, angle: float) -> np.ndarray:
    """Standing configuration (nq,) tipped forward by ``angle`` (rad) about the ankles, soles fixed.

    The ankle pitch joints turn by ``angle`` and the base moves so the left sole keeps its standing
    placement; the legs being symmetric, the right sole does too.
    """
    model = robot.model
    data = model.createData()
    q0 = robot.q_standing
    pin.framesForwardKinematics(model, data, q0)
    sole_id = robot.sole_frame_ids["left"]
    sole_world = data.oMf[sole_id].copy()
    ankles = _ankle_pitch_joints(robot)
    # sign: the one that moves the centre of mass forward (+x)
    best = None
    for sign in (1.0, -1.0):
        trial = q0.copy()
        trial[ankles] += sign * angle
        trial = _base_keeping_sole(model, data, trial, sole_id, sole_world)
        x = pin.centerOfMass(model, data, trial)[0]
        if best is None or x > best[0]:
            best = (x, trial)
    return best[1]


def _base_keeping_sole(model, data, q, sole_id, sole_world) -> np.ndarray:
    """q with its base moved so that frame ``sole_id`` is at ``sole_world``."""
    pin.framesForwardKinematics(model, data, q)
    base = pin.XYZQUATToSE3(q[:7])
    sole = data.oMf[sole_id]
    new_base = sole_world * sole.inverse() * base
    out = q.copy()
    out[:7] = pin.SE3ToXYZQUAT(new_base)
    return out


def leaning(robot: Robot, com_shift: float = 0.3, ramp: float = 2.0, hold: float = 1.0,
            fps: float = 30.0) -> Trajectory:
    """Tip forward about the ankles until the CoM is ``com_shift`` (m) ahead of standing, then hold.

    The lean follows a smooth (cosine) ramp over ``ramp`` seconds, then holds for ``hold`` seconds.
    """
    model = robot.model
    data = model.createData()
    x0 = pin.centerOfMass(model, data, robot.q_standing)[0]
    lo, hi = 0.0, 1.2
    for _ in range(40):  # bisection on the lean angle for the CoM shift
        mid = 0.5 * (lo + hi)
        if pin.centerOfMass(model, data, lean(robot, mid))[0] - x0 < com_shift:
            lo = mid
        else:
            hi = mid
    angle = 0.5 * (lo + hi)
    n_ramp = int(round(ramp * fps))
    n_hold = int(round(hold * fps))
    s = 0.5 - 0.5 * np.cos(np.pi * np.arange(n_ramp + 1) / n_ramp)
    angles = np.concatenate([angle * s, np.full(n_hold, angle)])
    configurations = np.array([lean(robot, a) for a in angles])
    return _trajectory(robot, configurations, fps, f"synthetic: leaning {com_shift:.2f} m forward")
