"""Judging a simulated run: fall, foot slip, centre of pressure, tracking, torque use.

Pure numpy on the arrays :mod:`retarget.physics.simulate` records at every physics step (T samples, time
``t`` (T,) s, t = 0 at the trajectory's first frame, negative while settling). World frame, z up,
floor z = 0, metres and radians in, millimetres and degrees out.
"""

from __future__ import annotations

import numpy as np

from stabiliser.support import signed_distance, support_polygon
from stabiliser.zmp import zmp_from_wrench


def tilt_between(up_a: np.ndarray, up_b: np.ndarray) -> np.ndarray:
    """Angle (T,) rad between unit vectors (T, 3), e.g. the simulated and the reference base z axes."""
    return np.arccos(np.clip(np.sum(up_a * up_b, axis=-1), -1.0, 1.0))


def fall_index(base_height: np.ndarray, reference_height: np.ndarray, tilt: np.ndarray,
               other_contact: np.ndarray, height_ratio: float,
               max_tilt: float) -> tuple[int | None, str | None]:
    """First sample (and why) at which the robot has fallen, or (None, None).

    Fallen: the base below ``height_ratio`` of the reference height, or its z axis more than
    ``max_tilt`` (rad) away from the reference's, or robot geometry other than the feet on the floor.
    """
    conditions = (
        (base_height < height_ratio * reference_height,
         f"base below {100 * height_ratio:.0f}% of the reference height"),
        (tilt > max_tilt, f"base tilted more than {np.degrees(max_tilt):.0f} deg from the reference"),
        (other_contact, "robot geometry other than the feet touched the floor"),
    )
    first, reason = None, None
    for mask, why in conditions:
        hits = np.flatnonzero(mask)
        if len(hits) and (first is None or hits[0] < first):
            first, reason = int(hits[0]), why
    return first, reason


def slip(positions: np.ndarray, in_contact: np.ndarray) -> float:
    """Largest horizontal displacement (m) of one sole while in contact.

    Args:
        positions: (T, 3) sole origin, world.
        in_contact: (T,) bool. The anchor is the position at the start of each contact phase
            (touch-down), so a foot that is lifted and put down elsewhere is not slipping.
    """
    worst = 0.0
    anchor = None
    for k in np.flatnonzero(in_contact):
        if anchor is None or not in_contact[k - 1]:
            anchor = positions[k, :2]
        worst = max(worst, float(np.linalg.norm(positions[k, :2] - anchor)))
    return worst


def block_mean(values: np.ndarray, block: int) -> np.ndarray:
    """Means over consecutive blocks of ``block`` samples along axis 0 (the last partial block kept)."""
    n = len(values)
    if n == 0:
        return values
    edges = np.arange(0, n, block)
    sums = np.add.reduceat(values, edges, axis=0)
    counts = np.diff(np.append(edges, n)).reshape((-1,) + (1,) * (values.ndim - 1))
    return sums / counts


def cop_margins(wrench: np.ndarray, sole_corners: np.ndarray, in_contact: np.ndarray,
                min_force: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Centre of pressure and its signed distance to the support polygon of the soles in contact.

    Args:
        wrench: (B, 6) total foot-floor wrench [f, n] at the world origin, N and N m.
        sole_corners: (B, S, 4, 3) sole rectangle corners, world, m.
        in_contact: (B, S) bool.
        min_force: normal force (N) below which there is no meaningful CoP (robot in the air).

    Returns:
        cop (B, 2) m and margin (B,) m (positive inside; NaN where the feet carry less than min_force).
    """
    loaded = wrench[:, 2] > max(min_force, 0.0)
    cop = np.full((len(wrench), 2), np.nan)
    cop[loaded] = zmp_from_wrench(wrench[loaded])
    margin = np.full(len(wrench), np.nan)
    for b in np.flatnonzero(loaded):
        soles = [sole_corners[b, s] for s in range(sole_corners.shape[1]) if in_contact[b, s]]
        if not soles:
            continue
        polygon = support_polygon(soles)
        if len(polygon) >= 3:
            margin[b] = float(signed_distance(cop[b][None], polygon)[0])
    return cop, margin


def tracking_error(q: np.ndarray, q_ref: np.ndarray) -> tuple[float, float, int]:
    """RMS over samples and joints, max (both rad), and the joint index of the max, of q - q_ref (T, J)."""
    err = np.abs(q - q_ref)
    if err.size == 0:
        return 0.0, 0.0, 0
    worst = np.unravel_index(int(np.argmax(err)), err.shape)
    return float(np.sqrt(np.mean(err**2))), float(err[worst]), int(worst[1])


def torque_use(applied: np.ndarray, demanded: np.ndarray, effort: np.ndarray) -> dict:
    """Torque against the limits: applied (T, J) and demanded (unclipped) torques, limits (J,), N m.

    Returns max applied fraction, max demanded fraction, the joint index of the latter, and the
    fraction of samples where some joint asked for more than its limit.
    """
    if applied.size == 0:
        return {"applied_max": 0.0, "demanded_max": 0.0, "worst_joint": 0, "saturated_fraction": 0.0}
    applied_frac = np.abs(applied) / effort
    demanded_frac = np.abs(demanded) / effort
    worst = np.unravel_index(int(np.argmax(demanded_frac)), demanded_frac.shape)
    return {"applied_max": float(applied_frac.max()), "demanded_max": float(demanded_frac[worst]),
            "worst_joint": int(worst[1]),
            "saturated_fraction": float(np.mean(np.any(demanded_frac > 1.0, axis=1)))}
