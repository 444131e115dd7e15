"""Kinematic mapping: human segment-pair rotations -> robot joint-chain angles.

For each joint chain of the robot profile, the rotation of the human child segment relative to its
parent segment (both anatomical frames, :mod:`retarget.calibration`) is decomposed into the angles of
the chain's revolute joints, in chain order, about the joint axes read from the URDF.

Frames. Anatomical frames are x forward, y left, z up when the person stands in the neutral posture
(arms hanging, palms to the thighs). The robot's links are given the same convention at the
profile's ``neutral`` configuration, so a chain's rotation is the product
``R(w_1, d_1) R(w_2, d_2) R(w_3, d_3)`` of rotations about the joint axes ``w_i`` expressed in the
parent's anatomical frame at neutral, with ``d_i = q_i - q_neutral_i``. Nothing is robot specific:
a new robot needs a profile, not code.

Decomposition:
* one joint: the twist angle about its axis (swing-twist decomposition);
* two joints: the best-fitting pair (closed-form start, then Gauss-Newton on the geodesic error);
* three joints: closed-form generalised Euler (Davenport) angles; of the two solutions the one
  nearest the previous frame (the first frame: the one inside the joint limits, nearest neutral).
Axes that cannot represent the rotation (consecutive parallel axes) are a :class:`ProfileError`
naming the chain.

Speed: :func:`decompose` is batched over frames, the frame-to-frame branch choice included
(:func:`_continuous`); a live stream decomposes one frame at a time with
:class:`FrameDecomposer`, the same steps in scalar arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ik.robot import ChainSpec, Robot
from ik.robot_cache import derived
from retarget.errors import ProfileError
from retarget.rotations import (
    angle_about,
    axis_angle_matrix,
    cross,
    log3,
    matrix_to_quat,
    rotate_about,
    unit,
    wrap_near,
)


@dataclass(frozen=True)
class ChainModel:
    """A joint chain ready for decomposition.

    Attributes:
        spec: the profile entry.
        joints: (k,) indices into ``Robot.joint_names``.
        axes: (k, 3) unit joint axes in the parent's anatomical frame (= world at neutral).
        neutral: (k,) joint angles at the anatomical neutral, rad.
        lower, upper: (k,) position limits, rad.
    """

    spec: ChainSpec
    joints: np.ndarray
    axes: np.ndarray
    neutral: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def name(self) -> str:
        return self.spec.name

    def rotation(self, angles: np.ndarray) -> np.ndarray:
        """Chain rotations (N, 3, 3) for absolute joint angles (N, k)."""
        delta = np.atleast_2d(angles) - self.neutral
        out = np.broadcast_to(np.eye(3), (delta.shape[0], 3, 3)).copy()
        for i, axis in enumerate(self.axes):
            out = out @ axis_angle_matrix(axis, delta[:, i])
        return out


_AXIS_INDEX = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def _joint_axis_local(joint_model) -> np.ndarray:
    short = joint_model.shortname()
    if short in _AXIS_INDEX:
        axis = np.zeros(3)
        axis[_AXIS_INDEX[short]] = 1.0
        return axis
    if short == "JointModelRevoluteUnaligned":
        return np.asarray(joint_model.extract().axis, dtype=float)
    raise ProfileError(f"joint type {short} is not a revolute joint")


def chain_models(robot: Robot) -> list[ChainModel]:
    """Every chain of the robot's profile, with axes read from the model at neutral (built once per
    robot, :func:`ik.robot_cache.derived`: a new list of the shared, read-only models)."""
    return list(derived(robot, "chain_models", lambda: _build_chain_models(robot)))


def _build_chain_models(robot: Robot) -> list[ChainModel]:
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.q_neutral)
    base_rot = data.oMi[1].rotation
    chains = []
    for spec in robot.profile.chains:
        axes, idx = [], []
        for name in spec.joints:
            jid = model.getJointId(name)
            try:
                local = _joint_axis_local(model.joints[jid])
            except ProfileError as exc:
                raise ProfileError(f"chain {spec.name}: {name}: {exc}") from None
            axes.append(base_rot.T @ data.oMi[jid].rotation @ local)
            idx.append(robot.joint_index(name))
        axes = unit(np.array(axes))
        for i in range(len(axes) - 1):
            if abs(axes[i] @ axes[i + 1]) > 0.99:
                raise ProfileError(
                    f"chain {spec.name}: joints {spec.joints[i]} and {spec.joints[i + 1]} "
                    "have parallel axes; "
                    "the chain cannot be decomposed into independent angles")
        idx = np.array(idx)
        chains.append(ChainModel(spec, idx, axes, robot.joint_positions(robot.q_neutral)[idx],
                                 robot.lower[idx], robot.upper[idx]))
    return chains


# ---------------------------------------------------------------------------------------------
# Decomposition
# ---------------------------------------------------------------------------------------------
def twist_angle(rotations: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Twist angle (N,) of rotations (N, 3, 3) about a unit axis (swing-twist decomposition)."""
    quat = matrix_to_quat(rotations)  # x, y, z, w
    return 2.0 * np.arctan2(quat[:, :3] @ axis, quat[:, 3])


def davenport_angles(rotations: np.ndarray, n1: np.ndarray, n2: np.ndarray, n3: np.ndarray) -> np.ndarray:
    """Both solutions of R = R(n1, a) R(n2, b) R(n3, c).

    Args:
        rotations: (N, 3, 3).
        n1, n2, n3: (3,) unit axes, consecutive ones not parallel.

    Returns:
        (2, N, 3) angles (a, b, c) of the two solution branches, rad.
    """
    c = np.einsum("i,nij,j->n", n1, rotations, n3)
    a_coef = n1 @ n3 - (n1 @ n2) * (n2 @ n3)
    b_coef = n1 @ cross(n2, n3)
    d_coef = (n1 @ n2) * (n2 @ n3)
    radius = np.hypot(a_coef, b_coef)
    if radius < 1e-9:
        raise ProfileError("axes unsuitable for a three-angle decomposition")
    phi = np.arctan2(b_coef, a_coef)
    spread = np.arccos(np.clip((c - d_coef) / radius, -1.0, 1.0))
    out = np.empty((2, rotations.shape[0], 3))
    u = rotations @ n3                                  # R n3
    s = np.einsum("nji,j->ni", rotations, n1)           # R^T n1
    for branch, sign in enumerate((1.0, -1.0)):
        b = phi + sign * spread
        v = rotate_about(n2, b, np.broadcast_to(n3, u.shape))
        a = angle_about(n1, v, u)
        t = rotate_about(n2, -b, np.broadcast_to(n1, s.shape))
        cc = angle_about(n3, s, t)
        out[branch] = np.stack([a, b, cc], axis=-1)
    return out


def _refine(rotations: np.ndarray, axes: np.ndarray, delta: np.ndarray, iterations: int = 3) -> np.ndarray:
    """Gauss-Newton on the geodesic error ||log(R(delta)^T R)|| (delta: (N, k) relative angles)."""
    delta = delta.copy()
    k = len(axes)
    if k == 2:
        return _refine_pair(rotations, axes, delta, iterations)
    for _ in range(iterations):
        mats = [axis_angle_matrix(axes[i], delta[:, i]) for i in range(k)]
        current = np.broadcast_to(np.eye(3), rotations.shape).copy()
        for m in mats:
            current = current @ m
        residual = log3(np.swapaxes(current, -1, -2) @ rotations)   # in the chain's end frame
        # d(end frame)/d(delta_i) in the end frame: (R_{i+1} ... R_k)^T axis_i
        jac = np.empty(rotations.shape[:1] + (3, k))
        tail = np.broadcast_to(np.eye(3), rotations.shape).copy()
        for i in reversed(range(k)):
            jac[:, :, i] = np.einsum("nji,j->ni", tail, axes[i])
            tail = mats[i] @ tail
        # normal equations of the (3 x k) least-squares step, k <= 2 here
        jtj = np.einsum("nik,nil->nkl", jac, jac) + 1e-12 * np.eye(k)
        step = np.linalg.solve(jtj, np.einsum("nik,ni->nk", jac, residual)[..., None])[..., 0]
        delta += step
        if np.max(np.abs(step)) < 1e-9:
            break
    return delta


def _refine_pair(rotations: np.ndarray, axes: np.ndarray, delta: np.ndarray, iterations: int) -> np.ndarray:
    """:func:`_refine` for two joints: the same Gauss-Newton steps, the 2 x 2 normal equations
    solved in closed form (the Jacobian columns: ``R_2^T axis_1`` and ``axis_2``)."""
    a0, a1 = axes
    g11 = a1 @ a1 + 1e-12
    for _ in range(iterations):
        m0 = axis_angle_matrix(a0, delta[:, 0])
        m1 = axis_angle_matrix(a1, delta[:, 1])
        residual = log3(np.swapaxes(m0 @ m1, -1, -2) @ rotations)
        j0 = np.einsum("nji,j->ni", m1, a0)
        g00 = np.sum(j0 * j0, axis=-1) + 1e-12
        g01 = j0 @ a1
        r0 = np.sum(j0 * residual, axis=-1)
        r1 = residual @ a1
        det = g00 * g11 - g01 * g01
        step = np.stack([(g11 * r0 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det], axis=-1)
        delta += step
        if np.max(np.abs(step)) < 1e-9:
            break
    return delta


def decompose(rotations: np.ndarray, chain: ChainModel, previous: np.ndarray | None = None) -> np.ndarray:
    """Absolute joint angles (N, k) of a chain whose rotations (N, 3, 3) are given.

    Angles are continuous over frames (unwrapped), the first frame chosen inside the limits where
    one solution is, or nearest ``previous`` (k,) absolute angles when given (a live stream decodes
    one frame at a time and keeps continuity this way).
    """
    rotations = np.asarray(rotations, dtype=float)
    axes = chain.axes
    k = len(axes)
    if k == 1:
        delta = twist_angle(rotations, axes[0])[:, None]
    elif k == 2:
        n3 = unit(cross(axes[0], axes[1]))
        start = davenport_angles(rotations, axes[0], axes[1], n3)
        # the branch with the smaller residual third angle is the better start
        third = np.abs(wrap_near(start[..., 2], 0.0))
        pick = third[1] < third[0]
        delta = np.where(pick[:, None], start[1][:, :2], start[0][:, :2])
        delta = _refine(rotations, axes, delta)
        delta = wrap_near(delta, 0.0)
        return _continuous(delta[None], chain, previous)
    else:
        try:
            branches = davenport_angles(rotations, axes[0], axes[1], axes[2])
        except ProfileError as exc:
            raise ProfileError(f"chain {chain.name}: {exc}") from None
        return _continuous(branches, chain, previous)
    return _continuous(delta[None], chain, previous)


def _continuous(branches: np.ndarray, chain: ChainModel, previous: np.ndarray | None = None) -> np.ndarray:
    """Pick, frame by frame, the branch (B, N, k) nearest the previous frame; unwrap; absolutise.

    Each candidate is shifted by multiples of 2 pi to lie near the previous frame (the first frame:
    near the middle of the limits); a candidate outside the joint limits costs more than any
    distance, so a solution inside the limits wins when there is one.

    The recursion is sequential (each frame's pick depends on the previous pick); it is run batched
    over frames. Each branch, relabelled to follow its solution continuously
    (:func:`_track_branches`), is unwrapped from the first frame with integer 2 pi turn counts
    (cumulative sums); one vectorised pick (:func:`_pick`) gives, for every frame, what it would
    pick were its predecessor on that continuation (computed once per continuation and turn count
    met). While the result is on a continuation, those picks are the result, up to and including
    the frame whose pick leaves it (a branch switch), found by a binary search; off every
    continuation, a window is swept from a guess and confirmed up to its first mismatch. Python
    work is per branch switch, not per frame. The result equals the frame-by-frame loop
    (a frame-by-frame reference loop in tests/test_mapping.py) to rounding (1e-15 rad).
    """
    n_branch, n, k = branches.shape
    lo = chain.lower - chain.neutral
    hi = chain.upper - chain.neutral
    mid = 0.5 * (lo + hi)
    out = np.empty((n, k))
    if n == 0:
        return out + chain.neutral
    have_prev = previous is not None
    prev = np.asarray(previous, dtype=float) - chain.neutral if have_prev else np.zeros(k)
    out[0] = _pick(branches[:, :1], (prev if have_prev else mid)[None], prev[None], lo, hi,
                   anchored=have_prev)[0]
    two_pi = 2.0 * np.pi
    # each tracked branch followed continuously from the first frame (integer turn counts)
    tracked = _track_branches(branches)
    turns = np.round((out[0] - tracked[:, 0]) / two_pi)
    steps = np.round((tracked[:, :-1] - tracked[:, 1:]) / two_pi)
    follow = tracked + two_pi * np.concatenate([turns[:, None], turns[:, None] + np.cumsum(steps, axis=1)],
                                               axis=1)
    # continuation (branch, extra turns) -> (first frame, what every later frame would pick were
    # its predecessor on that continuation, the frames whose pick leaves it)
    known: dict[tuple, tuple[int, np.ndarray, np.ndarray]] = {}
    t0, window = 0, 64
    while t0 < n - 1:
        extra = np.round((out[t0] - follow[:, t0]) / two_pi)
        on = np.flatnonzero(np.all(np.abs(follow[:, t0] + two_pi * extra - out[t0]) <= 1e-9, axis=-1))
        key = (int(on[0]), tuple(extra[on[0]].astype(int))) if on.size else None
        if key is not None and (key in known or len(known) < 8):
            if key not in known:
                f = follow[key[0], t0:] + two_pi * extra[key[0]]
                p = _pick(branches[:, t0 + 1:], f[:-1], f[:-1], lo, hi)
                known[key] = (t0, p, np.flatnonzero(np.any(np.abs(p - f[1:]) > 1e-9, axis=-1)) + 1 + t0)
            first, p, leaves = known[key]
            # on a continuation: its picks hold up to and including the frame that leaves it
            j = np.searchsorted(leaves, t0 + 1)
            end = int(leaves[j]) if j < leaves.size else n - 1
            out[t0 + 1:end + 1] = p[t0 - first:end - first]
            t0 = end
            continue
        # off every continuation (branches too close to tell apart, or too many turn counts):
        # sweep a window from a guess that follows the nearest branch from out[t0]
        stop = min(n, t0 + 1 + window)
        branch = int(np.argmin(_gap(tracked[:, t0], out[t0])))
        x = tracked[branch, t0:stop]
        start = np.round((out[t0] - x[0]) / two_pi)
        guess = x[1:] + two_pi * (start + np.cumsum(np.round((x[:-1] - x[1:]) / two_pi), axis=0))
        anchors = np.concatenate([out[t0:t0 + 1], guess[:-1]])
        picked = _pick(branches[:, t0 + 1:stop], anchors, anchors, lo, hi)
        bad = np.flatnonzero(np.any(np.abs(picked - guess) > 1e-9, axis=-1))
        m = int(bad[0]) if bad.size else picked.shape[0] - 1
        out[t0 + 1:t0 + 2 + m] = picked[:m + 1]              # right up to the first mismatch
        t0 += 1 + m
        window = 64 if bad.size else min(2 * window, 16384)
    return out + chain.neutral


def _gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """L1 distance (...,) between angle vectors (..., k), each component taken modulo 2 pi."""
    return np.sum(np.abs(np.mod(a - b + np.pi, 2.0 * np.pi) - np.pi), axis=-1)


def _track_branches(branches: np.ndarray) -> np.ndarray:
    """Branches relabelled to follow each solution continuously (a guess for :func:`_continuous`).

    The two Davenport branches swap labels where a smooth path crosses their meeting point (the
    middle angle crossing ``phi``); a label swap between frames is assumed where the crossed
    pairing is nearer (angles compared modulo 2 pi) than the straight one.

    Returns:
        (B, N, k) the branches, relabelled frame by frame (B = 1: unchanged).
    """
    if branches.shape[0] != 2 or branches.shape[1] < 2:
        return branches
    x0, x1 = branches[0], branches[1]
    straight = _gap(x0[1:], x0[:-1]) + _gap(x1[1:], x1[:-1])
    crossed = _gap(x0[1:], x1[:-1]) + _gap(x1[1:], x0[:-1])
    flip = (np.concatenate([[0], np.cumsum(crossed < straight)]) % 2).astype(bool)[:, None]
    return np.stack([np.where(flip, x1, x0), np.where(flip, x0, x1)])


def _pick(branches: np.ndarray, anchor: np.ndarray, prev: np.ndarray, lo: np.ndarray,
          hi: np.ndarray, anchored: bool = True) -> np.ndarray:
    """The continuity pick for T frames at once, each given its own predecessor.

    Args:
        branches: (B, T, k) candidate relative angles; anchor: (T, k) where each frame's candidates
            are wrapped to; prev: (T, k) the predecessor the distance is measured from.
        lo, hi: (k,) relative limits.
        anchored: the anchor is the predecessor (every frame but an unprimed first one).

    Returns:
        (T, k) the picked angles.

    When anchored, the candidates one turn away are scored only on frames where no unshifted
    candidate is inside the limits: wrapped within pi of the predecessor, an unshifted candidate
    is nearer than any shifted one (at least pi away per joint), so only the limits can make a
    shifted one win.
    """
    cands = wrap_near(branches, anchor[None])                                  # (B, T, k)
    violation = np.sum(np.maximum(np.maximum(cands - hi, lo - cands), 0.0), axis=-1)
    cost = 1e3 * violation + np.sum(np.abs(cands - prev[None]), axis=-1)      # (B, T)
    best = np.argmin(cost, axis=0)
    picked = np.take_along_axis(cands, best[None, :, None], axis=0)[0]
    outside = np.flatnonzero(np.take_along_axis(violation, best[None], axis=0)[0] > 0.0) if anchored \
        else np.arange(cands.shape[1])
    if outside.size:
        c = cands[:, outside]
        shifted = np.concatenate([c, c + 2 * np.pi, c - 2 * np.pi])          # (3B, M, k)
        v = np.sum(np.maximum(np.maximum(shifted - hi, lo - shifted), 0.0), axis=-1)
        full = 1e3 * v + np.sum(np.abs(shifted - prev[None, outside]), axis=-1)
        picked[outside] = np.take_along_axis(shifted, np.argmin(full, axis=0)[None, :, None], axis=0)[0]
    return picked
