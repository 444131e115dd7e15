"""ZMP preview control (Kajita et al., ICRA 2003): the CoM path that realises a reference ZMP on the
cart-table model, with the future reference known.

Per horizontal axis (x and y are independent), state ``x_k = [c, c', c'']`` (m, m/s, m/s^2), input the
CoM jerk ``u_k`` (m/s^3), sample period T (s), CoM height z_c (m), g = 9.81 m/s^2:

    x_{k+1} = A x_k + B u_k,   A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],   B = [T^3/6, T^2/2, T]
    p_k = C x_k,               C = [1, 0, -z_c / g]                          (the cart-table ZMP, m)

The controller minimises ``sum Q_e e_k^2 + R du_k^2`` over the increments (e_k = p_k - p_ref_k): with
the augmented system ``At = [[1, C A], [0, A]]``, ``Bt = [C B; B]``, ``Qt = diag(Q_e, 0, 0, 0)`` and P the
solution of the discrete algebraic Riccati equation (``scipy.linalg.solve_discrete_are``),

    u_k = -G_i sum_{i<=k} e_i - G_x (x_k - x_0) - sum_{j=1..N} G_p(j) (p_ref_{k+j} - p_ref_{j-1})
    G_i = S Bt^T P I1,   G_x = S Bt^T P [C A; A],   S = (R + Bt^T P Bt)^-1,   I1 = [1, 0, 0, 0]^T
    G_p(1) = -G_i,   X_1 = -Ac^T P I1,   G_p(j) = S Bt^T X_{j-1},   X_j = Ac^T X_{j-1},
    Ac = At - Bt S Bt^T P At.

(the increments' law summed from rest at x_0 before frame 0, when the controller already saw the
first N reference samples: the form without x_0 and p_ref_{j-1} assumes the reference was constant for
a whole preview before frame 0, and makes the ZMP jump when it was not).

Shapes: references and results (N, 2) per frame (world x, y), m; the reference is held at its last value
beyond the clip for the preview.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from stabiliser.zmp import GRAVITY

__all__ = ["PreviewGains", "PreviewResult", "preview_com", "preview_gains", "zmp_reference"]


@dataclass(frozen=True)
class PreviewGains:
    """The preview controller of one sample period and CoM height.

    Attributes:
        dt: sample period, s. com_height: z_c, m. integral: G_i (1/m s^3 per m of summed error).
        state: G_x (3,). preview: G_p (N,) for the next N reference samples.
        a, b, c: the cart-table model (3, 3), (3,), (3,).
    """

    dt: float
    com_height: float
    integral: float
    state: np.ndarray
    preview: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray


def preview_gains(dt: float, com_height: float, preview_time: float = 1.6, q_error: float = 1.0,
                  r_input: float | None = None) -> PreviewGains:
    """The gains for period ``dt`` (s), CoM height (m), a preview of ``preview_time`` (s).

    ``r_input`` defaults to 1e-6 at 5 ms, scaled by (dt / 5 ms)^2 so the trade-off between ZMP error and
    jerk stays about the same at other rates (the jerk integrates over dt^2 into the ZMP)."""
    if not (dt > 0 and com_height > 0 and preview_time >= dt):
        raise ValueError(f"need dt > 0, com_height > 0 and preview_time >= dt, got {dt}, {com_height}, "
                         f"{preview_time}")
    r = 1e-6 * (dt / 0.005) ** 2 if r_input is None else r_input
    a = np.array([[1.0, dt, dt**2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([dt**3 / 6, dt**2 / 2, dt])
    c = np.array([1.0, 0.0, -com_height / GRAVITY])
    at = np.zeros((4, 4))
    at[0, 0], at[0, 1:], at[1:, 1:] = 1.0, c @ a, a
    bt = np.concatenate([[c @ b], b])[:, None]
    qt = np.diag([q_error, 0.0, 0.0, 0.0])
    p = solve_discrete_are(at, bt, qt, np.array([[r]]))
    s = 1.0 / (r + float((bt.T @ p @ bt)[0, 0]))
    i1 = np.array([1.0, 0.0, 0.0, 0.0])
    integral = s * float((bt.T @ p @ i1)[0])
    state = s * (bt.T @ p @ np.vstack([c @ a, a])).ravel()
    ac = at - bt @ (s * bt.T @ p @ at)
    n = int(round(preview_time / dt))
    preview = np.empty(n)
    preview[0] = -integral
    x = -ac.T @ p @ i1
    for j in range(1, n):
        preview[j] = s * float((bt.T @ x)[0])
        x = ac.T @ x
    return PreviewGains(dt, com_height, integral, state, preview, a, b, c)


@dataclass(frozen=True)
class PreviewResult:
    """The planned CoM and its cart-table ZMP, per frame (world x, y).

    Attributes:
        com: (N, 2) m. velocity: (N, 2) m/s. acceleration: (N, 2) m/s^2. zmp: (N, 2) m (C x_k).
    """

    com: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    zmp: np.ndarray


def preview_com(zmp_ref: np.ndarray, gains: PreviewGains,
                com_start: np.ndarray | None = None) -> PreviewResult:
    """The CoM path whose cart-table ZMP follows ``zmp_ref`` (N, 2) m, from rest at ``com_start`` (2,)
    (default the first reference): the preview controller of :func:`preview_gains`, run forward."""
    ref = np.asarray(zmp_ref, dtype=float)
    n, horizon = len(ref), len(gains.preview)
    padded = np.concatenate([ref, np.repeat(ref[-1:], horizon, axis=0)])
    x = np.zeros((3, 2))
    x[0] = ref[0] if com_start is None else np.asarray(com_start, dtype=float)
    x_rest, seen = x.copy(), padded[:horizon]           # at rest before frame 0, seeing ref[0 .. N-1]
    summed = np.zeros(2)
    out = np.empty((n, 3, 2))
    zmp = np.empty((n, 2))
    for k in range(n):
        out[k], zmp[k] = x, gains.c @ x
        summed += zmp[k] - ref[k]
        u = (-gains.integral * summed - gains.state @ (x - x_rest)
             - gains.preview @ (padded[k + 1:k + 1 + horizon] - seen))
        x = gains.a @ x + np.outer(gains.b, u)
    return PreviewResult(out[:, 0], out[:, 1], out[:, 2], zmp)


def zmp_reference(contacts: np.ndarray, sole_centres: np.ndarray, fps: float,
                  transfer_s: float | None = None) -> np.ndarray:
    """The reference ZMP (N, 2) m of a contact schedule: at the stance sole's centre in single support;
    in double support moving from where it was (the sole that stood before, or the midpoint of the soles
    at the start) to where it must be next (the sole that stands after, or the midpoint at the end), a
    quintic over the double support or over its last ``transfer_s`` seconds (over the second half of
    a double support that starts the clip and the first half of one that ends it: the CoM starts and
    ends at rest); in flight held at its last value.

    Args:
        contacts: (N, 2) bool, the soles (left, right) on the ground. sole_centres: (N, 2, 2) each sole's
            centre on the ground, world x, y, m. fps: frames per second.
    """
    contacts = np.asarray(contacts, dtype=bool)
    n = len(contacts)
    ref = np.empty((n, 2))
    single = contacts[:, 0] ^ contacts[:, 1]
    ref[single] = np.where(contacts[single, :1], sole_centres[single, 0], sole_centres[single, 1])
    both = contacts.all(axis=1)
    ref[both] = sole_centres[both].mean(axis=1)
    k = 0
    while k < n:
        if not both[k]:
            k += 1
            continue
        end = k
        while end + 1 < n and both[end + 1]:
            end += 1
        span = end - k + 1
        mid = sole_centres[k:end + 1].mean(axis=1)
        # from where the ZMP was (the sole that stood before; the midpoint at the start) to where it
        # must be next (the sole that stands after; the midpoint at the end or before a flight)
        start = ref[k - 1][None] if k > 0 and contacts[k - 1].sum() == 1 else mid
        goal = mid
        if end + 1 < n and contacts[end + 1].sum() == 1:
            goal = sole_centres[k:end + 1, int(np.flatnonzero(contacts[end + 1])[0])]
        ramp = span if transfer_s is None else min(span, max(1, int(round(transfer_s * fps))))
        if k == 0 or end == n - 1:
            ramp = min(ramp, max(1, span // 2))       # the clip starts (ends) at rest: hold, transfer
        delay = 0 if end == n - 1 and k > 0 else span - ramp       # at the end: transfer, then hold
        s = np.clip((np.arange(span) - delay + 1) / (ramp + 1), 0.0, 1.0)
        blend = s**3 * (10 - 15 * s + 6 * s**2)
        ref[k:end + 1] = start + blend[:, None] * (goal - start)
        k = end + 1
    flight = ~contacts.any(axis=1)
    for i in np.flatnonzero(flight):
        ref[i] = ref[i - 1] if i > 0 else sole_centres[0].mean(axis=0)
    return ref
