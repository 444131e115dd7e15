"""Put a trajectory through MuJoCo: does the robot stay up on its own feet?

The robot starts at the trajectory's first frame with its soles on the floor, its floating base
free (never actuated or welded). The joint servos (:mod:`retarget.physics.controller`) track the reference
with the inverse-dynamics feed-forward of :mod:`retarget.physics.feedforward`; physics runs at 1 kHz. Phases
(times relative to the trajectory's first frame, s)::

    [-settle, 0)   hold frame 0 (static feed-forward) while the contacts settle
    [0, T]         play the trajectory, the reference interpolated between frames
    (T, T + hold]  hold the last frame

:func:`simulate` returns a :class:`SimulationReport`: fell or not (and when, and why), foot slip
while in contact, the centre of pressure from the contact forces and its margin to the support
polygon of the soles in contact, joint tracking error, torque use against the limits, simulated
and wall time. Everything after a fall is left out of the figures.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ik.robot import Robot, load_robot
from retarget.physics import metrics
from retarget.physics.controller import Reference, ServoGains, command, configure_actuators, servo_torque
from retarget.physics.feedforward import feedforward
from retarget.physics.model import PhysicsModel, PhysicsOptions, from_mjcf, from_urdf
from retarget.errors import OptionError, ProfileError
from retarget.trajectory import Trajectory
from stabiliser.support import signed_distance

GRAVITY = 9.81
#: Normal force (N) above which a sole counts towards the support polygon.
LOADED = 1.0


@dataclass(frozen=True)
class SimulationOptions:
    """How the check runs and what counts as a failure.

    Attributes:
        settle: seconds holding frame 0 before playing.
        hold: seconds holding the last frame after playing.
        physics: time step, friction, sole geometry (:class:`retarget.physics.model.PhysicsOptions`).
        gains: servo stiffness (:class:`retarget.physics.controller.ServoGains`).
        fall_height_ratio: fallen when the base is below this fraction of its reference height.
        fall_tilt_deg: fallen when the base z axis is this far (deg) from the reference's.
        contact_fraction: a sole is in contact (for slip) when it carries this fraction of the robot's
            weight; a foot that unloads and reloads is anchored anew.
        slip_limit_mm: a run with more foot slip than this does not pass.
        cop_block: samples averaged into one centre-of-pressure reading (10 ms at 1 kHz).
        after_fall: seconds simulated past a fall when recording a video (the figures stop at the fall).
    """

    settle: float = 0.5
    hold: float = 1.0
    physics: PhysicsOptions = field(default_factory=PhysicsOptions)
    gains: ServoGains = field(default_factory=ServoGains)
    fall_height_ratio: float = 0.7
    fall_tilt_deg: float = 30.0
    contact_fraction: float = 0.05
    slip_limit_mm: float = 5.0
    cop_block: int = 10
    after_fall: float = 1.0


@dataclass
class SimulationReport:
    """What happened in the physics engine (JSON-able: :meth:`to_dict`, :meth:`to_json`).

    Times are seconds from the trajectory's first frame. Lengths in mm, angles in degrees,
    torque use as a fraction of the joint's limit.
    """

    robot: str
    model: str
    frames: int
    duration_s: float
    passed: bool
    fell: bool
    fall_time_s: float | None
    fall_reason: str | None
    slip_mm: float
    slip_left_mm: float
    slip_right_mm: float
    cop_margin_min_mm: float | None
    cop_margin_mean_mm: float | None
    reference_zmp_margin_min_mm: float | None
    tracking_rms_deg: float
    tracking_max_deg: float
    tracking_worst_joint: str
    torque_use_max: float
    torque_demand_max: float
    torque_worst_joint: str
    torque_saturated_fraction: float
    feedforward_residual_max: float
    simulated_s: float
    wall_s: float
    timestep_s: float
    settle_s: float
    hold_s: float
    slip_limit_mm: float
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self, **kwargs) -> str:
        return json.dumps(self.to_dict(), **kwargs)


def resolve_robot(trajectory: Trajectory, robot: str | Robot | None) -> Robot:
    """The robot a trajectory is for: a Robot as given, a bundled name, or the trajectory's own name."""
    if isinstance(robot, Robot):
        return robot
    name = robot or trajectory.robot
    if not name:
        raise OptionError("the trajectory names no robot: pass robot= (or --robot)")
    return load_robot(name)


def build_model(robot: Robot, mjcf: str | Path | None = None, options: PhysicsOptions | None = None) -> PhysicsModel:
    """The MuJoCo model: the robot's URDF, or a user's MJCF."""
    return from_mjcf(mjcf, robot, options) if mjcf is not None else from_urdf(robot, options)


def _reordered(trajectory: Trajectory, robot: Robot) -> np.ndarray:
    """(N, 7 + J) configurations with the joints in the robot's order."""
    names = list(trajectory.joint_names)
    missing = [n for n in robot.joint_names if n not in names]
    if missing:
        raise ProfileError(f"the trajectory lacks joints {missing[:6]} of {robot.name} (is it for another robot?)")
    order = [names.index(n) for n in robot.joint_names]
    return np.hstack([trajectory.base_position, trajectory.base_orientation, trajectory.joint_positions[:, order]])


def _rotation_z_axes(quaternions: np.ndarray) -> np.ndarray:
    """Third column (N, 3) of the rotation matrices of quaternions (N, 4) x, y, z, w."""
    x, y, z, w = quaternions.T
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)


@dataclass
class Recording:
    """The run, sample by sample (T physics steps up to where the simulation stopped).

    Attributes:
        t: (T,) s from the trajectory's first frame. q, q_ref: (T, J) rad. applied, demanded: (T, J)
        N m (limited and unlimited servo torque). base: (T, 3) base position, m. sole_position: (T, S, 3)
        m. sole_force: (T, S) vertical force on each sole, N. wrench: (T, 6) total foot-floor wrench
        at the world origin, N and N m. joint_names: (J,). sole_force_world: (T, S, 3) floor-on-sole
        force (world), N; sole_yaw_moment: (T, S) its vertical moment about the sole site, N m.
    """

    t: np.ndarray
    q: np.ndarray
    q_ref: np.ndarray
    applied: np.ndarray
    demanded: np.ndarray
    base: np.ndarray
    sole_position: np.ndarray
    sole_force: np.ndarray
    wrench: np.ndarray
    joint_names: list[str]
    sole_force_world: np.ndarray | None = None
    sole_yaw_moment: np.ndarray | None = None


def simulate(trajectory: Trajectory, robot: str | Robot | None = None, mjcf: str | Path | None = None,
             options: SimulationOptions | None = None, video: str | Path | None = None,
             physics_model: PhysicsModel | None = None) -> SimulationReport:
    """Simulate a trajectory in MuJoCo and judge it (:func:`simulate_recorded` also returns the samples)."""
    return simulate_recorded(trajectory, robot, mjcf, options, video, physics_model)[0]


def simulate_recorded(trajectory: Trajectory, robot: str | Robot | None = None, mjcf: str | Path | None = None,
                      options: SimulationOptions | None = None, video: str | Path | None = None,
                      physics_model: PhysicsModel | None = None) -> tuple[SimulationReport, Recording]:
    """Simulate a trajectory in MuJoCo and judge it.

    Args:
        trajectory: the reference (any robot the project knows).
        robot: ``"talos"``, ``"g1"``, a :class:`ik.robot.Robot`, or None for ``trajectory.robot``.
        mjcf: a MuJoCo model of the same robot to use instead of the URDF (joint names must match).
        options: :class:`SimulationOptions`.
        video: write an MP4 of the run here (needs an offscreen OpenGL backend; :mod:`retarget.physics.video`).
        physics_model: a model already built by :func:`build_model` (reused across runs).

    Raises:
        ProfileError: the trajectory's joints are not the robot's, or the model is unusable.
        RetargetError: no offscreen OpenGL for ``video``.
    """
    options = options or SimulationOptions()
    start_wall = time.perf_counter()
    robot_model = physics_model.robot if physics_model is not None else resolve_robot(trajectory, robot)
    pm = physics_model or build_model(robot_model, mjcf, options.physics)
    model = pm.model
    robot_model = pm.robot
    configurations = _reordered(trajectory, robot_model)
    recorder = None
    if video is not None:
        from retarget.physics.video import VideoRecorder

        recorder = VideoRecorder(pm, video)

    kp, kd = options.gains.gains(pm.effort_limit)
    configure_actuators(model, pm.actuator_index, kp, kd)
    damping = model.dof_damping[pm.dof_index].copy()
    tau_ff, _, residual = feedforward(robot_model, configurations, trajectory.fps, damping=damping)
    joint_q = configurations[:, 7:]
    joint_v = np.gradient(joint_q, 1.0 / trajectory.fps, axis=0) if len(joint_q) > 1 else np.zeros_like(joint_q)
    reference = Reference(trajectory.fps, joint_q, joint_v, tau_ff)
    static_first, _, _ = feedforward(robot_model, configurations[:1], trajectory.fps)
    static_last, _, _ = feedforward(robot_model, configurations[-1:], trajectory.fps)
    ref_up = _rotation_z_axes(configurations[:, 3:7])
    ref_height = configurations[:, 2]

    data = mujoco.MjData(model)
    data.qpos[:] = pm.qpos(configurations[0])
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)

    dt = model.opt.timestep
    n_settle = int(round(options.settle / dt))
    n_play = int(round(reference.duration / dt))
    n_hold = int(round(options.hold / dt))
    n_total = n_settle + n_play + n_hold + 1
    weight = float(model.body_subtreemass[pm.base_body]) * GRAVITY
    sides = list(pm.sole_site)
    corners_local = np.stack([robot_model.profile.soles[s].corners() for s in sides])  # (S, 4, 3)
    foot_geoms = {g: i for i, s in enumerate(sides) for g in pm.sole_geoms[s]}
    fall_tilt = np.radians(options.fall_tilt_deg)

    rec_t = np.empty(n_total)
    rec_q = np.empty((n_total, len(pm.joint_names)))
    rec_qref = np.empty_like(rec_q)
    rec_applied = np.empty_like(rec_q)
    rec_demand = np.empty_like(rec_q)
    rec_base = np.empty((n_total, 3))
    rec_up = np.empty((n_total, 3))
    rec_sole_pos = np.empty((n_total, len(sides), 3))
    rec_sole_rot = np.empty((n_total, len(sides), 3, 3))
    rec_sole_fz = np.zeros((n_total, len(sides)))
    rec_sole_f = np.zeros((n_total, len(sides), 3))     # floor-on-sole force, world, N
    rec_sole_mz = np.zeros((n_total, len(sides)))       # its vertical moment about the sole site, N m
    rec_wrench = np.zeros((n_total, 6))
    rec_other = np.zeros(n_total, dtype=bool)
    rec_ref_height = np.empty(n_total)
    rec_ref_up = np.empty((n_total, 3))
    force6 = np.zeros(6)
    fall_step = None
    steps = 0
    video_period = 1.0 / recorder.fps if recorder is not None else None
    next_frame_time = -options.settle

    try:
        for step in range(n_total):
            t = (step - n_settle) * dt
            if t < 0:
                q_ref, v_ref, ff = joint_q[0], np.zeros_like(joint_q[0]), static_first[0]
            elif step <= n_settle + n_play:
                q_ref, v_ref, ff = reference.at(t)
            else:
                q_ref, v_ref, ff = joint_q[-1], np.zeros_like(joint_q[-1]), static_last[0]
            data.ctrl[pm.actuator_index] = command(q_ref, v_ref, ff, kp, kd)
            frame = min(max(int(round(t * trajectory.fps)), 0), len(joint_q) - 1)

            # record the state the command acts on
            q = data.qpos[pm.qpos_index]
            v = data.qvel[pm.dof_index]
            rec_t[step] = t
            rec_q[step] = q
            rec_qref[step] = q_ref
            rec_demand[step] = servo_torque(q, v, q_ref, v_ref, ff, kp, kd)
            rec_base[step] = data.xpos[pm.base_body]
            rec_up[step] = data.xmat[pm.base_body].reshape(3, 3)[:, 2]
            rec_ref_height[step] = ref_height[frame]
            rec_ref_up[step] = ref_up[frame]
            for i, s in enumerate(sides):
                rec_sole_pos[step, i] = data.site_xpos[pm.sole_site[s]]
                rec_sole_rot[step, i] = data.site_xmat[pm.sole_site[s]].reshape(3, 3)
            wrench = rec_wrench[step]
            for c in range(data.ncon):
                contact = data.contact[c]
                g1, g2 = int(contact.geom1), int(contact.geom2)
                if pm.floor_geom not in (g1, g2):
                    continue
                other = g2 if g1 == pm.floor_geom else g1
                side = foot_geoms.get(other)
                if side is None:
                    rec_other[step] = True
                    continue
                mujoco.mj_contactForce(model, data, c, force6)
                frame_rows = contact.frame.reshape(3, 3)
                f_world = frame_rows.T @ force6[:3]
                if other == g1:  # the force acts on geom2 from geom1; we want the floor on the foot
                    f_world = -f_world
                wrench[:3] += f_world
                wrench[3:] += np.cross(contact.pos, f_world)
                rec_sole_fz[step, side] += f_world[2]
                rec_sole_f[step, side] += f_world
                arm = contact.pos - rec_sole_pos[step, side]
                rec_sole_mz[step, side] += arm[0] * f_world[1] - arm[1] * f_world[0]

            if recorder is not None and t >= next_frame_time - 1e-9:
                recorder.capture(data)
                next_frame_time += video_period

            mujoco.mj_step(model, data)
            rec_applied[step] = data.actuator_force[pm.actuator_index]
            steps = step + 1

            if fall_step is None and step % 10 == 0:
                tilt = metrics.tilt_between(rec_up[step:step + 1], rec_ref_up[step:step + 1])[0]
                if (rec_base[step, 2] < options.fall_height_ratio * rec_ref_height[step] or tilt > fall_tilt
                        or rec_other[max(0, step - 9):step + 1].any()):
                    fall_step = step
            if fall_step is not None:
                if recorder is None or step - fall_step >= options.after_fall / dt:
                    break
    except BaseException:
        if recorder is not None:
            recorder.abort()
        raise
    if recorder is not None:
        recorder.close()

    n = steps
    sl = slice(0, n)
    fall, reason = metrics.fall_index(rec_base[sl, 2], rec_ref_height[sl],
                                      metrics.tilt_between(rec_up[sl], rec_ref_up[sl]), rec_other[sl],
                                      options.fall_height_ratio, fall_tilt)
    end = fall if fall is not None else n
    judged = slice(0, end)
    in_contact = rec_sole_fz[judged] > options.contact_fraction * weight
    playing = rec_t[judged] >= 0.0
    slips = [metrics.slip(rec_sole_pos[judged, i], in_contact[:, i] & playing) for i in range(len(sides))]

    # centre of pressure, averaged over blocks of cop_block steps, during play and hold
    play_idx = np.flatnonzero(playing)
    cop_min = cop_mean = None
    if len(play_idx):
        block = options.cop_block
        w = metrics.block_mean(rec_wrench[play_idx], block)
        # the polygon: every sole that carries any load in the block (the CoP is then inside it
        # whenever physics holds; its margin says how near the robot is to tipping)
        loaded = rec_sole_fz[judged][play_idx] > LOADED
        contact_b = metrics.block_mean(loaded.astype(float), block) > 0.0
        pos_b = metrics.block_mean(rec_sole_pos[play_idx], block)
        rot_b = rec_sole_rot[play_idx][::block]
        corners = np.einsum("bsij,skj->bski", rot_b, corners_local) + pos_b[:, :, None, :]
        _, margin = metrics.cop_margins(w, corners, contact_b, min_force=options.contact_fraction * weight)
        if np.isfinite(margin).any():
            cop_min = 1000 * float(np.nanmin(margin))
            cop_mean = 1000 * float(np.nanmean(margin))
    rms, worst_err, worst_joint = metrics.tracking_error(rec_q[judged][playing], rec_qref[judged][playing])
    torque = metrics.torque_use(rec_applied[judged], rec_demand[judged], pm.effort_limit)
    ref_margin = None
    if len(trajectory.support_polygon) >= 3:
        ref_margin = 1000 * float(signed_distance(trajectory.zmp, trajectory.support_polygon).min())
    fell = fall is not None
    slip_mm = 1000 * max(slips)
    notes = []
    if torque["saturated_fraction"] > 0:
        notes.append(f"{pm.joint_names[torque['worst_joint']]} asked for {torque['demanded_max']:.2f}"
                     f" x its {pm.effort_limit[torque['worst_joint']]:.3g} N m limit")
    if float(np.abs(residual).max()) > 0.05 * weight:
        notes.append("the reference needs more than the feet can give (its ZMP leaves the soles or friction "
                     "is exceeded): the feed-forward is the best the contacts allow")
    recording = Recording(t=rec_t[sl], q=rec_q[sl], q_ref=rec_qref[sl], applied=rec_applied[sl],
                          demanded=rec_demand[sl], base=rec_base[sl], sole_position=rec_sole_pos[sl],
                          sole_force=rec_sole_fz[sl], wrench=rec_wrench[sl], joint_names=list(pm.joint_names),
                          sole_force_world=rec_sole_f[sl], sole_yaw_moment=rec_sole_mz[sl])
    report = SimulationReport(
        robot=robot_model.name, model=pm.source, frames=len(configurations), duration_s=reference.duration,
        passed=not fell and slip_mm <= options.slip_limit_mm, fell=fell,
        fall_time_s=float(rec_t[fall]) if fell else None, fall_reason=reason,
        slip_mm=slip_mm, slip_left_mm=1000 * slips[sides.index("left")] if "left" in sides else 0.0,
        slip_right_mm=1000 * slips[sides.index("right")] if "right" in sides else 0.0,
        cop_margin_min_mm=cop_min, cop_margin_mean_mm=cop_mean, reference_zmp_margin_min_mm=ref_margin,
        tracking_rms_deg=float(np.degrees(rms)), tracking_max_deg=float(np.degrees(worst_err)),
        tracking_worst_joint=pm.joint_names[worst_joint], torque_use_max=torque["applied_max"],
        torque_demand_max=torque["demanded_max"], torque_worst_joint=pm.joint_names[torque["worst_joint"]],
        torque_saturated_fraction=torque["saturated_fraction"],
        feedforward_residual_max=float(np.abs(residual).max()),
        simulated_s=float(n * dt), wall_s=time.perf_counter() - start_wall, timestep_s=float(dt),
        settle_s=options.settle, hold_s=options.hold, slip_limit_mm=options.slip_limit_mm, notes=notes)
    return report, recording
