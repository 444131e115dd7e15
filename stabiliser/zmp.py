"""Zero-moment point: from the LIPM relation, and exactly from full multibody dynamics.

World frame, z up, ground at ``z_ground`` (m). ZMPs are (x, y) in metres.

Multibody ZMP: Pinocchio's recursive Newton-Euler algorithm on the floating-base model gives, in
its first six entries, the spatial force that must act on the free-flyer joint for the motion
(q, v, a) to happen; with no other external forces this is the wrench the ground must supply. Moved
to the world origin, (f, n), the ZMP on the ground plane is
``p_x = (z_g f_x - n_y) / f_z``, ``p_y = (n_x + z_g f_y) / f_z``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

GRAVITY = 9.81


class LinearisedWrench(NamedTuple):
    """The ground wrench [f, n] (6,) (world origin, world frame; N, N m) as an affine function of the
    model velocity v (nv,): ``slope @ v + constant``; slope (6, nv), constant (6,). With joints asked
    for, their torques (N m) too: ``torque_slope @ v + torque_constant``, (T, nv) and (T,)."""

    slope: np.ndarray
    constant: np.ndarray
    torque_slope: np.ndarray | None = None
    torque_constant: np.ndarray | None = None


def lipm_zmp(com: np.ndarray, com_acc: np.ndarray, z_ground: float = 0.0, variable_height: bool = False,
             gravity: float = GRAVITY) -> np.ndarray:
    """ZMP (N, 2) from the linear inverted pendulum: p = x_com - x_com'' / w2.

    Args:
        com: (N, 3) centre of mass, m.
        com_acc: (N, 3) its acceleration, m/s^2.
        variable_height: w2 = (z'' + g) / (z - z_ground) instead of g / (z - z_ground).
    """
    com = np.atleast_2d(com)
    com_acc = np.atleast_2d(com_acc)
    height = com[:, 2] - z_ground
    w2 = (com_acc[:, 2] + gravity) / height if variable_height else gravity / height
    return com[:, :2] - com_acc[:, :2] / w2[:, None]


def contact_wrench(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray,
                   a: np.ndarray) -> np.ndarray:
    """Ground wrench (6,) [f, n] at the world origin, world frame (N, N m), for motion (q, v, a)."""
    tau = pin.rnea(model, data, q, v, a)
    world = data.liMi[1].act(pin.Force(tau[:6]))  # root joint: liMi is its world placement
    return np.concatenate([world.linear, world.angular])


def zmp_from_wrench(wrench: np.ndarray, z_ground: float = 0.0) -> np.ndarray:
    """ZMP (..., 2) of wrenches (..., 6) [f, n] expressed at the world origin."""
    f, n = wrench[..., :3], wrench[..., 3:]
    px = (z_ground * f[..., 0] - n[..., 1]) / f[..., 2]
    py = (n[..., 0] + z_ground * f[..., 1]) / f[..., 2]
    return np.stack([px, py], axis=-1)


def multibody_zmp(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray,
                  z_ground: float = 0.0) -> np.ndarray:
    """Multibody ZMP (2,) of one frame."""
    return zmp_from_wrench(contact_wrench(model, data, q, v, a), z_ground)


def linearised_wrench(model: pin.Model, data: pin.Data, q: np.ndarray, v_prev: np.ndarray, dt: float,
                      v_guess: np.ndarray | None = None,
                      torque_joints: np.ndarray | None = None) -> LinearisedWrench:
    """The ground wrench of frame k as an affine function of the velocity chosen there: ``W v + w0``.

    The velocity ``v`` (nv,) chosen at configuration ``q`` (frame k) sets that frame's central
    velocity ``(v_prev + v) / 2`` and acceleration ``(v - v_prev) / dt`` (the differences the
    reported ZMP uses: central differences on the configuration manifold); the base rows of RNEA are
    linearised in ``v`` about ``v_guess`` (default ``v_prev``; mass matrix and RNEA velocity
    derivatives), then moved to the world origin. Re-linearising about the solution (sequential QP)
    makes it exact.

    The inverse dynamics rows of ``torque_joints`` (velocity indices of joints outside every chain
    from the base to a sole, whose torque the contact wrenches do not enter) are linearised the same
    way: their torques in the motion ``tau = M a + h``.

    Args:
        q: (nq,) configuration of frame k. v_prev: (nv,) the velocity that led into it. dt: frame period, s.
        torque_joints: (T,) velocity indices, or None.
    """
    v_g = v_prev if v_guess is None else v_guess
    v_c = 0.5 * (v_prev + v_g)
    a_g = (v_g - v_prev) / dt
    pin.computeRNEADerivatives(model, data, q, v_c, a_g)
    mass = np.triu(data.M) + np.triu(data.M, 1).T
    slope = (0.5 * data.dtau_dv + mass / dt)[:6]
    tau_all = pin.rnea(model, data, q, v_c, a_g)
    tau_g = tau_all[:6]
    rot = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    pos = q[:3]
    skew = np.array([[0.0, -pos[2], pos[1]], [pos[2], 0.0, -pos[0]], [-pos[1], pos[0], 0.0]])
    to_world = np.zeros((6, 6))
    to_world[:3, :3] = rot
    to_world[3:, 3:] = rot
    to_world[3:, :3] = skew @ rot
    w = to_world @ slope
    if torque_joints is None or not len(torque_joints):
        return LinearisedWrench(w, to_world @ (tau_g - slope @ v_g))
    joints = np.asarray(torque_joints)
    torque_slope = 0.5 * data.dtau_dv[joints] + mass[joints] / dt
    return LinearisedWrench(w, to_world @ (tau_g - slope @ v_g), torque_slope,
                            tau_all[joints] - torque_slope @ v_g)


def halfplane_rows(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Rows R (K, 6) with ``R w <= 0`` iff the ZMP p of wrench w satisfies ``normals @ p <= offsets``.

    ``n . p_zmp <= d`` is ``n_y n_x - n_x n_y - d f_z <= 0`` in the wrench [f, n] (ground at z = 0,
    f_z > 0), with ``p_x = -n_y / f_z`` and ``p_y = n_x / f_z``.
    """
    rows = np.zeros((len(normals), 6))
    rows[:, 2] = -np.asarray(offsets, dtype=float)
    rows[:, 3] = normals[:, 1]
    rows[:, 4] = -normals[:, 0]
    return rows


def friction_rows(centre: np.ndarray, friction: float, yaw_radius: float) -> np.ndarray:
    """Rows R (6, 6) with ``R w <= 0`` iff the wrench's tangential force and its vertical moment about
    the polygon centre stay inside a friction pyramid: ``|f_x|, |f_y| <= mu f_z / sqrt(2)`` and
    ``|n_z - (c x f)_z| <= mu r f_z``.

    Args:
        centre: (2,) point the vertical moment is taken about (the polygon centre), m.
        friction: mu, the sole-floor friction coefficient assumed.
        yaw_radius: r (m): the lever the feet resist a twist with (half the distance between the
            sole centres for two feet).
    """
    cx, cy = centre
    mu_t = friction / np.sqrt(2.0)
    rows = np.zeros((6, 6))
    rows[0, [0, 2]] = [1.0, -mu_t]
    rows[1, [0, 2]] = [-1.0, -mu_t]
    rows[2, [1, 2]] = [1.0, -mu_t]
    rows[3, [1, 2]] = [-1.0, -mu_t]
    # n_z about c: n_z - (c_x f_y - c_y f_x)
    yaw = np.array([cy, -cx, -friction * yaw_radius, 0.0, 0.0, 1.0])
    rows[4] = yaw
    rows[5] = np.array([-cy, cx, -friction * yaw_radius, 0.0, 0.0, -1.0])
    return rows
