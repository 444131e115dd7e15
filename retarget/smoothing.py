"""Kalman smoothing of joint-angle trajectories (filterpy).

One linear Kalman filter over all J joints. Per joint the state is [angle, velocity]
(``model="cv"``, constant velocity, white-noise acceleration) or [angle, velocity, acceleration]
(``model="ca"``, constant acceleration, white-noise jerk); the state vector stacks the joints, so the
state has 2J (or 3J) entries and the measurement is the J mapped angles.

Noise defaults (documented, tuned on the real clips and on synthetic tests):
* ``measurement_std`` = 0.02 rad (about 1.1 degrees): optical-mocap joint-angle noise after mapping;
  body trackers (Kinect) are noisier, pass 0.05 for them.
* ``process_std`` = 10 rad/s^2 (cv: white-acceleration spectral density sqrt(q)) or 200 rad/s^3
  (ca): follows brisk human arm motion (a 2 Hz wave of 0.5 rad) while taking out tracker jitter;
  the causal lag stays within 2 frames at 30 fps (tests/test_smoothing.py).

Modes:
* :func:`smooth_offline` -- forward filter + Rauch-Tung-Striebel smoother, for files (no lag).
* :class:`CausalJointFilter` -- one frame at a time, for live streams.

Invalid frames (dropouts, the validity mask) are predicted, not measured, joint by joint.
Angles in rad, velocities in rad/s; arrays (N, J).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from retarget.errors import OptionError

DEFAULT_MEASUREMENT_STD = 0.02
DEFAULT_PROCESS_STD = {"cv": 10.0, "ca": 200.0}


@dataclass(frozen=True)
class SmoothedJoints:
    """Kalman output: angles (N, J) rad, velocities (N, J) rad/s, accelerations (N, J) rad/s^2."""

    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray


def _block_model(n_joints: int, dt: float, model: str, process_std: float):
    """Transition F, process noise Q, measurement H for stacked per-joint states."""
    if model == "cv":
        f1 = np.array([[1.0, dt], [0.0, 1.0]])
        q1 = process_std**2 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    elif model == "ca":
        f1 = np.array([[1.0, dt, dt**2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        q1 = process_std**2 * np.array([
            [dt**5 / 20, dt**4 / 8, dt**3 / 6],
            [dt**4 / 8, dt**3 / 3, dt**2 / 2],
            [dt**3 / 6, dt**2 / 2, dt]])
    else:
        raise OptionError(f"unknown Kalman model {model!r} (use 'cv' or 'ca')")
    m = f1.shape[0]
    eye = np.eye(n_joints)
    f = np.kron(eye, f1)
    q = np.kron(eye, q1)
    h = np.kron(eye, np.eye(1, m))
    return f, q, h, m


def _checked_noise(dt: float, model: str, measurement_std: float, process_std: float | None) -> float:
    """Validate the filter options; returns the process noise (the model's default when None)."""
    if dt <= 0 or not np.isfinite(dt):
        raise OptionError(f"time step must be positive, got {dt}")
    if measurement_std <= 0:
        raise OptionError(f"measurement noise must be positive, got {measurement_std}")
    process_std = DEFAULT_PROCESS_STD.get(model, 1.0) if process_std is None else process_std
    if process_std <= 0:
        raise OptionError(f"process noise must be positive, got {process_std}")
    return process_std


def _make_filter(first: np.ndarray, dt: float, model: str, measurement_std: float,
                 process_std: float | None) -> tuple[KalmanFilter, int]:
    process_std = _checked_noise(dt, model, measurement_std, process_std)
    n = first.shape[0]
    f, q, h, m = _block_model(n, dt, model, process_std)
    kf = KalmanFilter(dim_x=n * m, dim_z=n)
    kf.F, kf.Q, kf.H = f, q, h
    kf.R = np.eye(n) * measurement_std**2
    x0 = np.zeros(n * m)
    x0[::m] = first
    kf.x = x0
    p0 = np.kron(np.eye(n), np.diag([measurement_std**2] + [1.0] * (m - 1)))
    kf.P = p0
    return kf, m


def _update_masked(kf: KalmanFilter, z: np.ndarray, mask: np.ndarray, measurement_std: float) -> None:
    if mask.all():
        kf.update(z)
    elif mask.any():
        h = kf.H[mask]
        kf.update(z[mask], R=np.eye(int(mask.sum())) * measurement_std**2, H=h)
    # nothing measured: the prediction stands


def smooth_offline(angles: np.ndarray, fps: float, valid: np.ndarray | None = None, model: str = "cv",
                   measurement_std: float = DEFAULT_MEASUREMENT_STD, process_std: float | None = None) -> SmoothedJoints:
    """Forward Kalman filter and RTS smoother over a whole clip.

    The stacked filter's matrices are block diagonal (joints do not interact), so this runs the
    very same filter as filterpy's ``KalmanFilter`` + ``rts_smoother`` on the stacked state with
    the per-joint blocks batched in numpy: 20-30 times faster on 30 joints, and the covariance
    history is (N, J, m, m) instead of (N, Jm, Jm). ``tests/test_smoothing.py`` checks it against
    filterpy to 1e-9.

    Args:
        angles: (N, J) mapped joint angles, rad.
        fps: frame rate, Hz.
        valid: (N, J) bool, False where the angle was not measured (predicted instead).
        model: ``"cv"`` or ``"ca"``.
    """
    angles = np.asarray(angles, dtype=float)
    n, j = angles.shape
    valid = np.ones_like(angles, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    first = _first_valid(angles, valid)
    f1, q1, x, p = _block_start(first, 1.0 / fps, model, measurement_std, process_std)
    r = measurement_std**2
    m = f1.shape[0]
    xs = np.empty((n, j, m))
    ps = np.empty((n, j, m, m))
    for k in range(n):
        if k > 0:
            x = x @ f1.T
            p = f1 @ p @ f1.T + q1
        ok = valid[k]
        s_ = p[:, 0, 0] + r
        gain = p[:, :, 0] / s_[:, None]                       # (J, m)
        innovation = np.where(ok, angles[k] - x[:, 0], 0.0)
        x = x + gain * innovation[:, None]
        p = p - np.where(ok[:, None, None], gain[:, :, None] * p[:, None, 0, :], 0.0)
        xs[k] = x
        ps[k] = p
    # Rauch-Tung-Striebel backward pass
    for k in range(n - 2, -1, -1):
        p_pred = f1 @ ps[k] @ f1.T + q1
        c = ps[k] @ f1.T @ np.linalg.inv(p_pred)
        xs[k] = xs[k] + np.einsum("jab,jb->ja", c, xs[k + 1] - xs[k] @ f1.T)
        ps[k] = ps[k] + c @ (ps[k + 1] - p_pred) @ np.swapaxes(c, -1, -2)
    return _split(xs.reshape(n, j * m), j, m)


def _first_valid(angles: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(J,) each joint's first measured angle (its first angle where it is never measured)."""
    idx = np.argmax(valid, axis=0)
    return angles[idx, np.arange(angles.shape[1])]


def _block_start(first: np.ndarray, dt: float, model: str, measurement_std: float, process_std: float | None):
    """One joint's F, Q and the batched initial state (J, m) and covariance (J, m, m)."""
    process_std = _checked_noise(dt, model, measurement_std, process_std)
    f, q, _, m = _block_model(1, dt, model, process_std)
    x = np.zeros((first.shape[0], m))
    x[:, 0] = first
    p = np.broadcast_to(np.diag([measurement_std**2] + [1.0] * (m - 1)), (first.shape[0], m, m)).copy()
    return f, q, x, p


def _split(xs: np.ndarray, j: int, m: int) -> SmoothedJoints:
    xs = xs.reshape(xs.shape[0], j, m)
    acc = xs[..., 2] if m == 3 else np.gradient(xs[..., 1], axis=0) * 0.0
    return SmoothedJoints(xs[..., 0].copy(), xs[..., 1].copy(), acc.copy())


class CausalJointFilter:
    """Frame-by-frame joint-angle Kalman filter for live streams.

    ``step(angles, valid)`` takes one frame (J,) and returns the filtered (angles, velocities);
    invalid joints are predicted.
    """

    def __init__(self, first: np.ndarray, fps: float, model: str = "cv",
                 measurement_std: float = DEFAULT_MEASUREMENT_STD, process_std: float | None = None):
        first = np.asarray(first, dtype=float)
        self._kf, self._m = _make_filter(first, 1.0 / fps, model, measurement_std, process_std)
        self._n = first.shape[0]
        self._std = measurement_std
        self._started = False

    def step(self, angles: np.ndarray, valid: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        angles = np.asarray(angles, dtype=float)
        mask = np.ones(self._n, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
        if self._started:
            self._kf.predict()
        self._started = True
        _update_masked(self._kf, angles, mask, self._std)
        x = self._kf.x.reshape(self._n, self._m)
        return x[:, 0].copy(), x[:, 1].copy()


def smooth_causal(angles: np.ndarray, fps: float, valid: np.ndarray | None = None, model: str = "cv",
                  measurement_std: float = DEFAULT_MEASUREMENT_STD, process_std: float | None = None) -> SmoothedJoints:
    """Run :class:`CausalJointFilter` over a clip (what a live stream would have seen)."""
    angles = np.asarray(angles, dtype=float)
    valid = np.ones_like(angles, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    filt = CausalJointFilter(angles[0], fps, model, measurement_std, process_std)
    pos = np.empty_like(angles)
    vel = np.empty_like(angles)
    for k in range(angles.shape[0]):
        pos[k], vel[k] = filt.step(angles[k], valid[k])
    return SmoothedJoints(pos, vel, np.gradient(vel, 1.0 / fps, axis=0) if len(vel) > 1 else np.zeros_like(vel))
