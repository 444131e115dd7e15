"""Every number the balance step needs, declared once: :class:`BalanceParameters`.

Both implementations of the step read this one object: the Python engine (:mod:`ik.balance_step`)
directly, the compiled one (:mod:`ik.native.balance_step`) through the C++ struct
``BalanceParameters`` that is bound field by field (ik/native/balance_parameters.hpp lists the same
names in the same order, with their C++ types; ``ik.native`` refuses a compiled module whose list
differs). :func:`balance_parameters` computes them from the robot, the frame rate, the start
configuration and the user's :class:`~ik.balance_options.BalanceOptions`.

World frame, z up, ground z = 0; v (nv,) is the free flyer's linear and angular velocity in the
base frame, then the joint rates; lengths m, angles rad, times s.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import pinocchio as pin

from ik.balance_options import BalanceOptions
from ik.contact_wrenches import DEFAULT_COP_MARGIN, WRENCH_REGULARISATION, block_rows, splitter_for
from ik.joint_friction import FRICTION_SPEED, joint_friction
from ik.robot import Robot
from ik.solvers import PseudoInverseSolver, QPSolver, make_solver
from ik.tasks import Configuration
from ik.torque_limits import torque_limits
from stabiliser.errors import OptionError
from stabiliser.sole_contact import SoleCone
from stabiliser.support import halfplanes, polygon_centre, support_polygon
from stabiliser.wrench_cone import feet_wrench_cone
from stabiliser.zmp import friction_rows


@dataclass(frozen=True)
class BalanceParameters:
    """The fixed numbers of one balanced tracking (a clip, or a stream). J: actuated joints.

    Attributes:
        fps: frame rate, Hz (the step is ``1 / fps`` s).
        sole_frames: (2,) int32 Pinocchio frame ids of the left and right soles.
        sole_target_0, sole_target_1: (4, 4) homogeneous placements (world) the soles are held at.
        sole_gain: sole placement error feedback, 1/s.
        com_height_gain: CoM height feedback, 1/s. com_height: the CoM height held, m.
        posture_gain: imitation posture feedback, 1/s. base_gain: base orientation feedback, 1/s.
        idx_q, idx_v: (J,) int32 the actuated joints' indices in q and v.
        lower, upper: (J,) joint position limits, rad. vmax: (J,) joint velocity limits used, rad/s.
        weights: (nv,) imitation objective weights of v.
        normals, offsets: (K, 2), (K,) the support polygon's half-planes ``normals @ p <= offsets`` (m).
        share_normals, share_offsets: (L, 2), (L,) the load-sharing half-planes (L = 0: none).
        friction_rows: (M, 6) the friction cone ``R w <= 0`` of the ground wrench (M = 0: none).
        twist_rows: (M', 6) the friction cone with the small twist lever, tried first (0 rows: none).
        torque_joints: (T,) int32 velocity indices of the joints whose torque the QP bounds (T = 0:
            none); torque_limits: (T,) their bounds, N m.
        joint_damping, joint_friction: (nv,) each joint's viscous damping (N m s/rad) and dry
            friction (N m) (:mod:`ik.joint_friction`; 0 on the base): the motor torques the torque
            rows bound are the rigid-body torques plus ``d v + f tanh(v / friction_speed)``.
        friction_speed: rad/s over which the dry friction's sign is smoothed.
        contact_joints: (C,) int32 velocity indices of the joints on the chains to the soles whose
            torque the QP bounds with the soles' wrenches as variables (:mod:`ik.contact_torque_limit`;
            C = 0: none); contact_torque_limits: (C,) their bounds, N m.
        sole_cone_rows: (M, 12) the two soles' block contact wrench cones the QP keeps each sole's
            wrench in (sole frames; the CoP margin plus the step's tolerance).
        split_rows, split_loose: (M', 12) the cones of the split that judges a step (the trajectory
            file's, :mod:`ik.contact_wrenches`), with and without the CoP margin.
        split_scale: (J,) 1 / tau_max^2 of the actuated joints (the split's objective), 1/(N m)^2.
        split_regularisation: the split's weight on the wrenches.
        internal_wrench_scale: N (N m) per unit of the QP's internal-wrench variables (the robot's
            weight); internal_wrench_weight: their weight in the QP's objective.
        zmp_margin: ZMP distance kept inside the polygon, m (0: no ZMP constraint).
        zmp_iterations: at most this many sequential-QP linearisations per frame.
        use_qp: the QP solver (False: the damped pseudo-inverse).
        sole_projection: one Gauss-Newton correction of the soles after each step.
        centre: (2,) the support polygon centre (the stabiliser's target), m.
        gamma: ZMP integral gain, 1/s. k_xi: DCM gain, 1/s. integral_limit: integral clamp, m.
        variable_height: the LIPM's omega from the current CoM height. z_ground: ground height, m.
        regularisation: QP Tikhonov term on v. relax_weight: QP weight of rows made soft.
        pinv_damping: pseudo-inverse damping. qp_preconditioner: proxsuite's Ruiz equilibration.
    """

    fps: float
    sole_frames: np.ndarray
    sole_target_0: np.ndarray
    sole_target_1: np.ndarray
    sole_gain: float
    com_height_gain: float
    com_height: float
    posture_gain: float
    base_gain: float
    idx_q: np.ndarray
    idx_v: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    vmax: np.ndarray
    weights: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    share_normals: np.ndarray
    share_offsets: np.ndarray
    friction_rows: np.ndarray
    twist_rows: np.ndarray
    torque_joints: np.ndarray
    torque_limits: np.ndarray
    joint_damping: np.ndarray
    joint_friction: np.ndarray
    friction_speed: float
    contact_joints: np.ndarray
    contact_torque_limits: np.ndarray
    sole_cone_rows: np.ndarray
    split_rows: np.ndarray
    split_loose: np.ndarray
    split_scale: np.ndarray
    split_regularisation: float
    internal_wrench_scale: float
    internal_wrench_weight: float
    zmp_margin: float
    zmp_iterations: int
    use_qp: bool
    sole_projection: bool
    centre: np.ndarray
    gamma: float
    k_xi: float
    integral_limit: float
    variable_height: bool
    z_ground: float
    regularisation: float
    relax_weight: float
    pinv_damping: float
    qp_preconditioner: bool


#: Extra shrink (m) of the soles in the QP's contact wrench cone, for the step's acceptance tolerance.
COP_TOLERANCE = 0.002

#: Weight of the balance QP's internal-wrench variables (units of the robot's weight) against the
#: imitation's (rad/s)^2: small, so the legs' torque rows choose the split, large enough to keep the
#: QP well conditioned.
INTERNAL_WRENCH_WEIGHT = 1e-1

#: the field names, in order: the compiled struct exposes exactly these
FIELD_NAMES = tuple(f.name for f in fields(BalanceParameters))


def sole_polygon(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Support polygon (K, 2) (world, m, counter-clockwise) of both soles at configuration q (nq,)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    corners = []
    for side, fid in robot.sole_frame_ids.items():
        placement = data.oMf[fid]
        local = robot.profile.soles[side].corners()
        corners.append(local @ placement.rotation.T + placement.translation)
    return support_polygon(corners)


def balance_parameters(robot: Robot, fps: float, start: Configuration, polygon: np.ndarray,
                       options: BalanceOptions) -> BalanceParameters:
    """The parameters of a tracking that starts at ``start`` (both soles flat on the ground) with
    support polygon ``polygon`` (K, 2) (:func:`sole_polygon`), at ``fps`` Hz.

    Raises:
        OptionError: an unknown solver or an impossible twist radius.
    """
    opts, model = options, robot.model
    solver = make_solver(opts.solver)
    qp = solver if isinstance(solver, QPSolver) else QPSolver()
    pinv = solver if isinstance(solver, PseudoInverseSolver) else PseudoInverseSolver()
    sole_ids = list(robot.sole_frame_ids.values())
    centre = polygon_centre(polygon)
    normals, offsets = halfplanes(polygon)
    sole_xy = [start.frame_placement(fid).translation[:2] for fid in sole_ids]
    yaw_radius = 0.5 * float(np.linalg.norm(sole_xy[0] - sole_xy[1]))
    share_normals, share_offsets = _load_share_halfplanes(sole_xy, yaw_radius, opts.load_share)
    friction = _friction_cone(robot, start, centre, yaw_radius, opts)
    twist = _twist_cone(robot, centre, yaw_radius, opts)
    if twist is not None and friction is not None and opts.friction_model == "feet":
        twist = np.vstack([friction, twist])       # the small twist lever on top of the soles' cone
    torque_joints, torque_bounds = _torque_bounds(robot, opts)
    contact = _contact_torque_bounds(robot, opts)
    damping, dry_friction = joint_friction(model)
    lipm = opts.lipm
    return BalanceParameters(
        fps=float(fps),
        sole_frames=np.array(sole_ids, dtype=np.int32),
        sole_target_0=start.frame_placement(sole_ids[0]).homogeneous,
        sole_target_1=start.frame_placement(sole_ids[1]).homogeneous,
        sole_gain=float(opts.sole_gain * fps), com_height_gain=float(opts.com_height_gain),
        com_height=float(start.com[2]), posture_gain=float(opts.posture_gain),
        base_gain=float(opts.base_gain),
        idx_q=robot.idx_q.astype(np.int32), idx_v=robot.idx_v.astype(np.int32),
        lower=robot.lower.astype(float), upper=robot.upper.astype(float),
        vmax=(opts.velocity_margin * robot.velocity_limit).astype(float),
        weights=_imitation_weights(robot, model.nv, opts.base_weight),
        normals=np.asarray(normals, dtype=float), offsets=np.asarray(offsets, dtype=float),
        share_normals=share_normals, share_offsets=share_offsets,
        friction_rows=np.zeros((0, 6)) if friction is None else np.asarray(friction, dtype=float),
        twist_rows=np.zeros((0, 6)) if twist is None else np.asarray(twist, dtype=float),
        torque_joints=torque_joints, torque_limits=torque_bounds,
        joint_damping=damping, joint_friction=dry_friction, friction_speed=float(FRICTION_SPEED),
        **contact,
        zmp_margin=float(opts.zmp_margin), zmp_iterations=int(opts.zmp_iterations),
        use_qp=opts.solver == "qp", sole_projection=bool(opts.sole_projection),
        centre=np.asarray(centre, dtype=float), gamma=float(lipm.gamma), k_xi=float(lipm.k_xi),
        integral_limit=float(lipm.integral_limit), variable_height=bool(lipm.variable_height), z_ground=0.0,
        regularisation=float(qp.regularisation), relax_weight=float(qp.relax_weight),
        pinv_damping=float(pinv.damping), qp_preconditioner=bool(qp.preconditioner),
    )


def _load_share_halfplanes(sole_xy: list[np.ndarray], yaw_radius: float,
                           load_share: float) -> tuple[np.ndarray, np.ndarray]:
    """(2, 2) normals and (2,) offsets of the band across the line between the sole centres (m) that
    keeps each foot loaded by at least ``load_share`` of the weight; (0, 2), (0,) when off."""
    if not load_share > 0:
        return np.zeros((0, 2)), np.zeros(0)
    across = (sole_xy[0] - sole_xy[1]) / max(2.0 * yaw_radius, 1e-9)
    mid = 0.5 * (sole_xy[0] + sole_xy[1])
    reach = (1.0 - 2.0 * load_share) * yaw_radius
    return np.stack([across, -across]), np.array([across @ mid + reach, -across @ mid + reach])


def _friction_cone(robot: Robot, start: Configuration, centre: np.ndarray, yaw_radius: float,
                   opts: BalanceOptions) -> np.ndarray | None:
    """Rows (M, 6) of the friction cone of the ground wrench, or None without friction."""
    if not opts.friction > 0:
        return None
    if opts.friction_model == "feet":
        # the step accepts a wrench up to ACCEPT_TOLERANCE (per newton) outside its cone: about a
        # millimetre of centre of pressure, so the soles are shrunk by that much more
        margin = cop_margin(robot, opts) + COP_TOLERANCE
        placements, corners = [], []
        for side, fid in robot.sole_frame_ids.items():
            m = start.frame_placement(fid)
            placements.append((m.rotation.copy(), m.translation.copy()))
            corners.append(robot.profile.soles[side].corners(margin))
        return feet_wrench_cone(placements, corners, opts.friction)
    if opts.friction_model != "total":
        raise OptionError(f"unknown friction model {opts.friction_model!r} (use feet or total)")
    return friction_rows(centre, opts.friction, yaw_radius)


def cop_margin(robot: Robot, opts: BalanceOptions) -> float:
    """The CoP margin (m) of the options: a number, or the profile's ``balance: cop_margin``."""
    if opts.cop_margin == "profile":
        return float(robot.profile.balance.get("cop_margin", DEFAULT_COP_MARGIN))
    if isinstance(opts.cop_margin, str) or not opts.cop_margin >= 0:
        raise OptionError(f"CoP margin must be a number of metres >= 0 or 'profile', got {opts.cop_margin!r}")
    return float(opts.cop_margin)


def _twist_cone(robot: Robot, centre: np.ndarray, yaw_radius: float,
                opts: BalanceOptions) -> np.ndarray | None:
    """Rows (6, 6) of the friction cone with the small twist lever (tried first), or None."""
    twist = robot.profile.balance.get("twist_radius") if opts.twist_radius == "profile" else opts.twist_radius
    if isinstance(twist, str) or (twist is not None and not twist > 0):
        raise OptionError("twist radius must be a positive number of metres, None or 'profile', "
                          f"got {twist!r}")
    if opts.friction > 0 and twist is not None and twist < yaw_radius:
        return friction_rows(centre, opts.friction, float(twist))
    return None


def contact_free_joints(robot: Robot) -> np.ndarray:
    """(T,) indices (into ``robot.joint_names``) of the actuated joints on no chain from the base to a
    sole: their torques do not depend on how the ground wrench is split between the soles."""
    model = robot.model
    loaded = set()
    for fid in robot.sole_frame_ids.values():
        loaded.update(model.supports[model.frames[fid].parentJoint])
    idx_v = list(robot.idx_v)
    ids = [model.getJointId(name) for name in robot.joint_names]
    return np.array([i for i, jid in enumerate(ids) if jid not in loaded and idx_v[i] >= 6], dtype=int)


def _torque_bounds(robot: Robot, opts: BalanceOptions) -> tuple[np.ndarray, np.ndarray]:
    """The QP's torque rows: (T,) int32 velocity indices and (T,) limits x margin, N m."""
    if not opts.torque_limits:
        return np.zeros(0, dtype=np.int32), np.zeros(0)
    if not 0 < opts.torque_margin <= 1:
        raise OptionError(f"torque margin must be in (0, 1], got {opts.torque_margin}")
    joints = contact_free_joints(robot)
    limits = torque_limits(robot)[joints] * opts.torque_margin
    return robot.idx_v[joints].astype(np.int32), limits.astype(float)


def _contact_torque_bounds(robot: Robot, opts: BalanceOptions) -> dict[str, np.ndarray | float]:
    """The fields of the loaded joints' torque rows (:mod:`ik.contact_torque_limit`): the joints on
    the chains to the soles with their limits x margin, the soles' cones (CoP margin plus
    :data:`COP_TOLERANCE`) and the judging split's; none without torque limits or without the
    per-sole friction model."""
    splitter = splitter_for(robot)          # the split the trajectory file reports
    free = set(contact_free_joints(robot).tolist())
    loaded = np.array([i for i in range(robot.n_joints) if i not in free and robot.idx_v[i] >= 6], dtype=int)
    on = (opts.torque_limits and opts.leg_torque_limits and opts.friction_model == "feet"
          and opts.friction > 0 and len(loaded) > 0)
    margin = cop_margin(robot, opts) + COP_TOLERANCE
    soles = [robot.profile.soles[side] for side in robot.sole_frame_ids]
    cones = [SoleCone.of_rectangle(s.x, s.y, opts.friction, margin) for s in soles] if on else []
    limits = splitter.torque_limit
    return {
        "contact_joints": robot.idx_v[loaded].astype(np.int32) if on else np.zeros(0, dtype=np.int32),
        "contact_torque_limits": (limits[loaded] * opts.torque_margin).astype(float) if on else np.zeros(0),
        "sole_cone_rows": block_rows(cones) if on else np.zeros((0, 12)),
        "split_rows": splitter.rows[0], "split_loose": splitter.rows[1],
        "split_scale": np.asarray(splitter.scale, dtype=float),
        "split_regularisation": float(WRENCH_REGULARISATION),
        "internal_wrench_scale": float(pin.computeTotalMass(robot.model) * 9.81),
        "internal_wrench_weight": INTERNAL_WRENCH_WEIGHT,
    }


def _imitation_weights(robot: Robot, nv: int, base_weight: float) -> np.ndarray:
    """(nv,) weights of the imitation objective: joints 1, base rotation ``base_weight``, base
    translation 1e-3 (the primary task fixes it)."""
    weights = np.zeros(nv)
    weights[robot.idx_v] = 1.0
    weights[3:6] = base_weight
    weights[0:3] = 1e-3
    return weights
