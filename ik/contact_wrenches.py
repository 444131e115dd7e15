"""Inverse dynamics with the ground wrench split between the grounded soles.

For a frame's motion (q, v, a) of the floating-base model, the equations of motion are
``M(q) a + h(q, v) = S^T tau + sum_i J_i(q)^T w_i``: ``tau`` (J,) the joint torques (N m),
``w_i`` (6,) the wrench of sole i (force N, moment N m, at the sole frame's origin, in the sole
frame: :mod:`stabiliser.sole_contact`), ``J_i`` (6, nv) the sole frame's Jacobian in its own
(LOCAL) frame. With ``tau_id = rnea(q, v, a)``, the base rows fix the soles' total,
``sum_i J_i[:, :6]^T w_i = tau_id[:6]``, and the joint torques follow,
``tau = tau_id[6:] - sum_i J_i[:, 6:]^T w_i``.

Two soles on the ground leave the split between them open (an internal force): the split here is
the one a controller would want and the one that proves feasibility, the wrenches inside every
sole's contact wrench cone (CoP margin included) that minimise ``sum_j (tau_j / tau_max_j)^2``
(plus a small regularisation of the wrenches). Where the cones cannot supply the base wrench
(the ZMP outside the soles, too little friction), the margin is dropped, then the base rows
become a least-squares target inside the cones (the best the soles allow); :attr:`ContactSplit.feasible`
says which, and the base rows left over are the residual.

:meth:`ContactWrenchSplitter.split_frames` (and ``split_trajectory``) run the same steps compiled
(``split_contacts`` of :mod:`ik.native`, ik/native/contact_split.cpp) when the extension is built;
:meth:`ContactWrenchSplitter.split` is the Python reference. They agree to rounding wherever a cone set
holds (levels 2 and 1); at level 0 the closest split's QP may stop short (proxsuite's iteration limit),
where its last iterate depends on the last bits of its inputs and the two may differ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from proxsuite import proxqp

from ik.torque_limits import torque_limits
from stabiliser.sole_contact import SoleCone

__all__ = ["DEFAULT_COP_MARGIN", "DEFAULT_FRICTION", "ContactSplit", "ContactWrenchSplitter", "block_rows",
           "closest_split", "least_torque_split", "splitter_for"]

#: Coulomb friction the split assumes (as the balance step's default, below the floor's, for margin).
DEFAULT_FRICTION = 0.7
#: Distance (m) each sole's centre of pressure keeps from the sole's edges where a profile names none
#: (``balance: cop_margin``).
DEFAULT_COP_MARGIN = 0.005

#: Weight of the wrench regularisation relative to the normalised torques (per (N or N m)^2).
WRENCH_REGULARISATION = 1e-8


@dataclass(frozen=True)
class ContactSplit:
    """One frame's contact wrenches and joint torques.

    Attributes:
        wrenches: (S, 6) per sole [f, n] at its origin, sole frame (N, N m).
        torques: (J,) joint torques, N m (actuated joints, ``Robot.joint_names`` order).
        feasible: 2 the cones with their CoP margin hold; 1 only without the margin; 0 neither
            (the base wrench was matched in least squares).
        residual: (6,) the base rows of the inverse dynamics the wrenches do not produce (0 unless
            ``feasible`` is 0), base frame, N and N m.
    """

    wrenches: np.ndarray
    torques: np.ndarray
    feasible: int
    residual: np.ndarray


class ContactWrenchSplitter:
    """Splits each frame's ground wrench between the soles (see the module docstring).

    Args:
        model: the floating-base Pinocchio model. sole_frames: the S sole frame ids.
        cones: per sole its :class:`stabiliser.sole_contact.SoleCone` (with the CoP margin);
            loose: the same without the margin (the fallback).
        idx_v: (J,) velocity indices of the actuated joints. torque_limit: (J,) N m.
    """

    def __init__(self, model: pin.Model, sole_frames: list[int], cones: list[SoleCone], loose: list[SoleCone],
                 idx_v: np.ndarray, torque_limit: np.ndarray):
        self.model, self.data = model, model.createData()
        self.frames, self.cones, self.loose = list(sole_frames), cones, loose
        self.idx_v = np.asarray(idx_v)
        self.rows = (block_rows(cones), block_rows(loose))   # the cones' rows, with and without margin
        self._subset_rows: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}   # fewer soles
        self.torque_limit = np.asarray(torque_limit, dtype=float)
        self.scale = 1.0 / self.torque_limit**2

    def split(self, q: np.ndarray, v: np.ndarray, a: np.ndarray,
              grounded: np.ndarray | None = None) -> ContactSplit:
        """The contact wrenches and joint torques of one frame (q (nq,), v (nv,), a (nv,)); with
        ``grounded`` (S,) bool only those soles carry load (the others' wrenches are 0: a sole in
        swing; none grounded: flight, the base rows are all residual)."""
        model, data = self.model, self.data
        tau = pin.rnea(model, data, q, v, a)
        sel = np.arange(len(self.frames)) if grounded is None else np.flatnonzero(grounded)
        s = len(self.frames)
        if not len(sel):
            return ContactSplit(np.zeros((s, 6)), tau[self.idx_v].copy(), 0, tau[:6].copy())
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = np.hstack([pin.getFrameJacobian(model, data, self.frames[i], pin.ReferenceFrame.LOCAL).T
                         for i in sel])
        rows = self._rows_for(tuple(int(i) for i in sel))
        base, joints = jac[:6], jac[self.idx_v]                 # (6, 6S), (J, 6S): J_i^T stacked
        tau_j = tau[self.idx_v]
        hess = joints.T @ (self.scale[:, None] * joints) + WRENCH_REGULARISATION * np.eye(jac.shape[1])
        grad = -joints.T @ (self.scale * tau_j)
        if len(sel) == 1:
            # one sole on the ground: the base rows fix its wrench (no split to choose); only
            # whether it lies in the cone, with or without the margin, is left to find
            w, level = self._single(base, tau[:6], rows)
            if w is None:
                w = closest_split(hess, grad, base, tau[:6], rows[1])
        else:
            w, level = least_torque_split(hess, grad, base, tau[:6], rows[0], rows[1])
        wrenches = np.zeros((s, 6))
        wrenches[sel] = w.reshape(-1, 6)
        return ContactSplit(wrenches, tau_j - joints @ w, level, tau[:6] - base @ w)

    @staticmethod
    def _single(base: np.ndarray, target: np.ndarray, rows: tuple[np.ndarray, np.ndarray]):
        """The one sole's wrench (6,) that produces the base rows, and its level (2 inside the cone
        with the margin, 1 without it); (None, 0) when it lies outside both (or the rows are singular)."""
        try:
            w = np.linalg.solve(base, target)
        except np.linalg.LinAlgError:
            return None, 0
        scale = max(float(np.abs(target).max()), 1.0)
        for level, cone_rows in ((2, rows[0]), (1, rows[1])):
            if np.max(cone_rows @ w) <= 1e-6 * scale:
                return w, level
        return None, 0

    def _rows_for(self, sel: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """The cone rows (with, without the margin) of the soles ``sel``."""
        if sel == tuple(range(len(self.frames))):
            return self.rows
        if sel not in self._subset_rows:
            self._subset_rows[sel] = (block_rows([self.cones[i] for i in sel]),
                                      block_rows([self.loose[i] for i in sel]))
        return self._subset_rows[sel]

    def split_trajectory(self, configurations: np.ndarray, velocities: np.ndarray, accelerations: np.ndarray,
                         native: bool = True,
                         grounded: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every frame's split: wrenches (N, S, 6), torques (N, J), feasibility level (N,) (see
        :meth:`split_frames`); ``grounded`` (N, S) bool: the soles on the ground per frame (default
        all). Frames with a sole off the ground are split by :meth:`split` (Python)."""
        if grounded is None or np.all(grounded):
            return self.split_frames(configurations, velocities, accelerations, native)[:3]
        grounded = np.asarray(grounded, dtype=bool)
        full = grounded.all(axis=1)
        n, s, j = len(configurations), len(self.frames), len(self.idx_v)
        wrenches, torques, levels = np.zeros((n, s, 6)), np.zeros((n, j)), np.zeros(n, dtype=int)
        if full.any():
            wrenches[full], torques[full], levels[full] = self.split_frames(
                configurations[full], velocities[full], accelerations[full], native)[:3]
        for k in np.flatnonzero(~full):
            out = self.split(configurations[k], velocities[k], accelerations[k], grounded[k])
            wrenches[k], torques[k], levels[k] = out.wrenches, out.torques, out.feasible
        return wrenches, torques, levels

    def split_frames(self, configurations: np.ndarray, velocities: np.ndarray, accelerations: np.ndarray,
                     native: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every frame's split: wrenches (N, S, 6), torques (N, J), feasibility level (N,), residual (N, 6).

        With ``native`` (the default) the frames go through the compiled module's ``split_contacts``
        (the same steps and tolerances as :meth:`split`) when :func:`ik.native.balance_module` has it;
        else, or with ``native=False``, :meth:`split` frame by frame (the reference)."""
        n = len(configurations)
        if len(velocities) != n or len(accelerations) != n:
            raise ValueError("configurations, velocities and accelerations must have as many frames")
        module = _native_module() if native else None
        s, j = len(self.frames), len(self.idx_v)
        if module is not None:
            nq, nv = self.model.nq, self.model.nv
            wrenches, torques, levels, residual = module.split_contacts(
                self.model, np.asarray(configurations, dtype=float).reshape(n, nq),
                np.asarray(velocities, dtype=float).reshape(n, nv),
                np.asarray(accelerations, dtype=float).reshape(n, nv),
                np.asarray(self.frames, dtype=np.int32), np.asarray(self.idx_v, dtype=np.int32), self.scale,
                self.rows[0], self.rows[1], WRENCH_REGULARISATION)
            return (np.asarray(wrenches).reshape(n, s, 6), np.asarray(torques).reshape(n, j),
                    np.asarray(levels, dtype=int).reshape(n), np.asarray(residual).reshape(n, 6))
        out = [self.split(q, v, a) for q, v, a in zip(configurations, velocities, accelerations, strict=True)]
        return (np.array([x.wrenches for x in out]).reshape(n, s, 6),
                np.array([x.torques for x in out]).reshape(n, j),
                np.array([x.feasible for x in out], dtype=int).reshape(n),
                np.array([x.residual for x in out]).reshape(n, 6))


def least_torque_split(hess: np.ndarray, grad: np.ndarray, base: np.ndarray, target: np.ndarray,
                       cone_rows: np.ndarray, loose_rows: np.ndarray,
                       closest: bool = True) -> tuple[np.ndarray, int]:
    """The split of two or more soles: the wrenches w (6S,) (sole frames, N and N m) that minimise
    ``1/2 w^T hess w + grad^T w`` with ``base @ w = target`` (the base rows of the inverse dynamics)
    inside the cones (``cone_rows @ w <= 0``), else inside the cones without the margin
    (``loose_rows``), else the closest split inside those (``closest``; without it the optimum
    without the cones); and its level (2, 1, 0 as :attr:`ContactSplit.feasible`). hess (6S, 6S),
    grad (6S,), base (6, 6S), target (6,)."""
    free = _kkt_split(hess, grad, base, target)
    scale = max(float(np.abs(target).max()), 1.0)
    if free is not None and np.max(cone_rows @ free) <= -1e-9 * scale:
        return free, 2
    for level, rows in ((2, cone_rows), (1, loose_rows)):
        w = _split_inside(hess, grad, base, target, rows)
        if w is not None:
            return w, level
    if closest or free is None:
        return closest_split(hess, grad, base, target, loose_rows), 0
    return free, 0


def _split_inside(hess, grad, base, target, c: np.ndarray) -> np.ndarray | None:
    """The least-torque split inside the cones of rows ``c`` (None when they cannot supply the
    base rows)."""
    row = len(c)
    scale = max(float(np.abs(target).max()), 1.0)            # the QP in units of the base wrench
    res = proxqp.dense.solve(hess * scale, grad, base, target / scale, c, np.full(row, -1e20),
                             np.zeros(row),
                             eps_abs=1e-10, max_iter=2000)
    if res.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
        return None
    w = np.asarray(res.x) * scale
    if np.max(c @ w) > 1e-6 * scale or np.max(np.abs(base @ w - target)) > 1e-6 * scale:
        return None
    return w


def closest_split(hess, grad, base, target, c: np.ndarray) -> np.ndarray:
    """The base rows as a heavily weighted target inside the cones without margin (rows ``c``):
    the closest split the soles allow (the CoP on a sole's edge, friction at its limit)."""
    weight = 1e6
    scale = max(float(np.abs(target).max()), 1.0)
    row = len(c)
    lhs = (hess + weight * base.T @ base) * scale
    rhs = grad - weight * base.T @ target
    res = proxqp.dense.solve(lhs, rhs, None, None, c, np.full(row, -1e20), np.zeros(row), eps_abs=1e-10,
                             max_iter=4000)
    return np.asarray(res.x) * scale


def _native_module():
    """The compiled module when it is usable and has ``split_contacts`` (an older build may lack it),
    else None."""
    # imported here: ik.native imports ik.balance_parameters, which imports this module
    from ik.native import balance_module

    module = balance_module()
    return module if module is not None and hasattr(module, "split_contacts") else None


def _kkt_split(hess: np.ndarray, grad: np.ndarray, base: np.ndarray, target: np.ndarray) -> np.ndarray | None:
    """The least-torque split without the cones (KKT of the equality-constrained problem); None
    when the system is singular. (When it lies inside the cones it is the constrained optimum too.)"""
    n, m = hess.shape[0], base.shape[0]
    kkt = np.zeros((n + m, n + m))
    kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = hess, base.T, base
    try:
        return np.linalg.solve(kkt, np.concatenate([-grad, target]))[:n]
    except np.linalg.LinAlgError:
        return None


def block_rows(cones: list[SoleCone]) -> np.ndarray:
    """(sum M_i, 6S) the cones' face rows, block-diagonal over the soles' wrenches."""
    rows = np.zeros((sum(len(k.rows) for k in cones), 6 * len(cones)))
    at = 0
    for i, cone in enumerate(cones):
        rows[at:at + len(cone.rows), 6 * i:6 * i + 6] = cone.rows
        at += len(cone.rows)
    return rows


def splitter_for(robot, friction: float = DEFAULT_FRICTION,
                 cop_margin: float | None = None) -> ContactWrenchSplitter:
    """The splitter of an :class:`ik.robot.Robot` on both soles (``robot.sole_frame_ids`` order), its
    torque limits (:func:`ik.torque_limits.torque_limits`) and the profile's CoP margin
    (``balance: cop_margin``, else :data:`DEFAULT_COP_MARGIN`)."""
    margin = robot.profile.balance.get("cop_margin", DEFAULT_COP_MARGIN) if cop_margin is None else cop_margin
    soles = [robot.profile.soles[side] for side in robot.sole_frame_ids]
    cones = [SoleCone.of_rectangle(s.x, s.y, friction, margin) for s in soles]
    loose = [SoleCone.of_rectangle(s.x, s.y, friction, 0.0) for s in soles]
    return ContactWrenchSplitter(robot.model, list(robot.sole_frame_ids.values()), cones, loose, robot.idx_v,
                                 torque_limits(robot))
