"""Safety limiter: joint velocity limiting and deceleration into joint position limits.

Given target joint angles per frame, the limiter produces a trajectory that follows them as closely
as the limits allow:

* speed: |q'| <= v_max = ``velocity_factor`` x the URDF velocity limit (default factor 0.8: a
  retargeted motion keeps a fifth of the actuator speed in reserve for the balance corrections the
  inverse kinematics adds; brisk human elbow motion reaches 4-5 rad/s, about TALOS's limit);
* position: inside [lower + margin, upper - margin] (default margin 0.01 rad);
* deceleration zone: within ``zone`` rad of a position limit (default 0.15 rad, about 8.6 degrees)
  the speed allowed *towards* that limit falls linearly with the remaining distance, reaching zero at
  the limit, so a joint never hits its limit at speed and never crosses it. Motion away from a limit
  is not slowed. (The zone is widened to 2 v_max dt when a frame is so long that a linear fall-off
  could not stop in time.)

Shapes: (N, J) angles rad, (N, J) velocities rad/s, (J,) limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retarget.errors import OptionError

DEFAULT_VELOCITY_FACTOR = 0.8
DEFAULT_ZONE = 0.15
DEFAULT_MARGIN = 0.01


@dataclass(frozen=True)
class LimitedJoints:
    """Limiter output.

    Attributes:
        positions: (N, J) limited angles, rad.
        velocities: (N, J) rad/s; velocities[k] = (positions[k] - positions[k-1]) * fps, velocities[0] = 0.
        limited_frames: (J,) number of frames at which each joint was slowed or clamped.
    """

    positions: np.ndarray
    velocities: np.ndarray
    limited_frames: np.ndarray


@dataclass(frozen=True)
class JointLimits:
    """Limits the limiter enforces: (J,) lower, upper (rad) and v_max (rad/s)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray

    @classmethod
    def from_model(cls, lower, upper, velocity, velocity_factor: float = DEFAULT_VELOCITY_FACTOR,
                   margin: float = DEFAULT_MARGIN) -> JointLimits:
        """Limits with a safety factor on speed and a margin inside the position range."""
        if not 0 < velocity_factor <= 1:
            raise OptionError(f"velocity factor must be in (0, 1], got {velocity_factor}")
        if margin < 0:
            raise OptionError(f"limit margin must be >= 0, got {margin}")
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        span = upper - lower
        m = np.minimum(margin, 0.25 * span)
        return cls(lower + m, upper - m, velocity_factor * np.asarray(velocity, float))


def limit(targets: np.ndarray, fps: float, limits: JointLimits, zone: float = DEFAULT_ZONE,
          start: np.ndarray | None = None) -> LimitedJoints:
    """Follow ``targets`` (N, J) within ``limits``.

    Args:
        targets: desired angles per frame, rad.
        fps: frame rate, Hz.
        limits: position and speed limits.
        zone: deceleration zone width, rad.
        start: (J,) angles at frame 0 (default: the first target, clamped into the limits).
    """
    targets = np.asarray(targets, dtype=float)
    if fps <= 0:
        raise OptionError(f"fps must be positive, got {fps}")
    if zone <= 0:
        raise OptionError(f"deceleration zone must be positive, got {zone}")
    n, j = targets.shape
    dt = 1.0 / fps
    lo, hi, vmax = limits.lower, limits.upper, limits.velocity
    zone_eff = np.maximum(zone, 2.0 * vmax * dt)
    out = np.empty_like(targets)
    counts = np.zeros(j, dtype=int)
    q = np.clip(targets[0] if start is None else np.asarray(start, float), lo, hi)
    counts += (np.abs(q - targets[0]) > 1e-12)
    out[0] = q
    for k in range(1, n):
        step = targets[k] - q
        v = step / dt
        up_room = np.clip((hi - q) / zone_eff, 0.0, 1.0) * vmax
        down_room = np.clip((q - lo) / zone_eff, 0.0, 1.0) * vmax
        v_lim = np.clip(v, -down_room, up_room)
        v_lim = np.clip(v_lim, -vmax, vmax)
        q = np.clip(q + v_lim * dt, lo, hi)
        counts += (np.abs(q - targets[k]) > 1e-9) & (np.abs(v - v_lim) > 1e-9)
        out[k] = q
    vel = np.zeros_like(out)
    vel[1:] = np.diff(out, axis=0) * fps
    return LimitedJoints(out, vel, counts)
