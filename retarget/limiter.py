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


class Limiter:
    """The limiter one frame at a time (live streams); :func:`limit` runs it over a clip.

    Args:
        start: (J,) angles at the first frame (clamped into the limits).
        fps: frame rate, Hz.  limits: the limits.  zone: deceleration zone, rad.
    """

    def __init__(self, start: np.ndarray, fps: float, limits: JointLimits, zone: float = DEFAULT_ZONE):
        if fps <= 0:
            raise OptionError(f"fps must be positive, got {fps}")
        if zone <= 0:
            raise OptionError(f"deceleration zone must be positive, got {zone}")
        self.dt = 1.0 / fps
        self.limits = limits
        self.zone = np.maximum(zone, 2.0 * limits.velocity * self.dt)
        self.position = np.clip(np.asarray(start, dtype=float), limits.lower, limits.upper)
        self.limited_frames = np.zeros(self.position.shape[0], dtype=int)

    def step(self, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Move towards ``target`` (J,) for one frame; returns (angles, velocities) (J,)."""
        lo, hi, vmax = self.limits.lower, self.limits.upper, self.limits.velocity
        q = self.position
        mn, mx = np.minimum, np.maximum                       # np.clip's arithmetic, less call overhead
        v = (np.asarray(target, dtype=float) - q) / self.dt
        up_room = mn(mx((hi - q) / self.zone, 0.0), 1.0) * vmax
        down_room = mn(mx((q - lo) / self.zone, 0.0), 1.0) * vmax
        v_lim = mn(mx(v, -down_room), up_room)         # the rooms lie in [0, vmax]: so does v_lim
        q_new = mn(mx(q + v_lim * self.dt, lo), hi)
        self.limited_frames += (np.abs(q_new - target) > 1e-9) & (np.abs(v - v_lim) > 1e-9)
        velocity = (q_new - q) / self.dt
        self.position = q_new
        return q_new.copy(), velocity

    def run(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` over frames (M, J); returns (angles, velocities) (M, J).

        Most frames leave each joint in one of two simple states, tested for a window of frames
        at once: free (the speed asked for is inside what the limits allow, with a margin: the
        angle is the target, the velocity the targets' difference; each frame judged from the
        previous target) or pinned (at a position limit with the target beyond it: the angle stays,
        the frame counts as limited). Windows run up to the first frame where a joint is in
        neither; that frame and a few after it are stepped one by one. Equal to stepping every
        frame to rounding (1e-15 rad), with the same limited-frame counts (tests/test_limiter.py).
        """
        targets = np.asarray(targets, dtype=float)
        m = targets.shape[0]
        out = np.empty_like(targets)
        vel = np.empty_like(targets)
        lo, hi, vmax, zone, dt = (self.limits.lower, self.limits.upper, self.limits.velocity, self.zone,
                                  self.dt)
        margin = 1e-9 * (1.0 + vmax)
        k, window, stepped, patience = 0, 32, 0, 8
        while k < m:
            if stepped:
                out[k], vel[k] = self.step(targets[k])
                k, stepped = k + 1, stepped - 1
                continue
            stop = min(m, k + window)
            q = self.position
            at_lo, at_hi = q == lo, q == hi
            pinned = at_lo | at_hi
            t = targets[k:stop]
            prev = np.concatenate([q[None], t[:-1]])
            v = (t - prev) / dt
            up_room = np.minimum(np.maximum((hi - prev) / zone, 0.0), 1.0) * vmax
            down_room = np.minimum(np.maximum((prev - lo) / zone, 0.0), 1.0) * vmax
            free = (v < up_room - margin) & (v > margin - down_room) & (t < hi - margin) & (t > lo + margin)
            ok = np.where(at_lo, t < lo - margin, np.where(at_hi, t > hi + margin, free)).all(axis=1)
            blocked = np.flatnonzero(~ok)
            end = k + (int(blocked[0]) if blocked.size else stop - k)
            if end > k:
                out[k:end] = np.where(pinned, q, t[:end - k])
                vel[k:end] = np.where(pinned, 0.0, v[:end - k])
                self.limited_frames += pinned * (end - k)
                self.position = out[end - 1].copy()
                window = min(2 * window, 4096) if end == stop else max(32, 2 * (end - k))
                patience = 8
            else:
                # limits at work: frame by frame for a while (longer after each failed test)
                stepped, window, patience = patience, 32, min(2 * patience, 512)
            k = end
        return out, vel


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
    limiter = Limiter(targets[0] if start is None else start, fps, limits, zone)
    limiter.limited_frames += np.abs(limiter.position - targets[0]) > 1e-12
    out = np.empty_like(targets)
    vel = np.zeros_like(targets)
    out[0] = limiter.position
    out[1:], vel[1:] = limiter.run(targets[1:])
    return LimitedJoints(out, vel, limiter.limited_frames.copy())


def _limit_loop(targets: np.ndarray, fps: float, limits: JointLimits, zone: float = DEFAULT_ZONE,
                start: np.ndarray | None = None) -> LimitedJoints:
    """:func:`limit` frame by frame (:meth:`Limiter.step`): the reference the tests compare with."""
    targets = np.asarray(targets, dtype=float)
    limiter = Limiter(targets[0] if start is None else start, fps, limits, zone)
    limiter.limited_frames += np.abs(limiter.position - targets[0]) > 1e-12
    out = np.empty_like(targets)
    vel = np.zeros_like(targets)
    out[0] = limiter.position
    for k in range(1, targets.shape[0]):
        out[k], vel[k] = limiter.step(targets[k])
    return LimitedJoints(out, vel, limiter.limited_frames.copy())
