"""Kalman smoothing of joint-angle trajectories (filterpy's filter, batched per joint block).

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
* :func:`smooth_offline` -- forward filter + Rauch-Tung-Striebel smoother, for files (no lag);
  :func:`smooth_offline_chunks` -- the same in bounded memory, chunk by chunk, for long clips.
* :class:`CausalJointFilter` -- one frame at a time, for live streams.

Both equal filterpy's ``KalmanFilter`` (+ ``rts_smoother``) on the stacked state to 1e-9
(tests/test_smoothing.py), without its per-frame (2J x 2J) matrix work.

Invalid frames (dropouts, the validity mask) are predicted, not measured, joint by joint.
Angles in rad, velocities in rad/s; arrays (N, J).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def smooth_offline(angles: np.ndarray, fps: float, valid: np.ndarray | None = None, model: str = "cv",
                   measurement_std: float = DEFAULT_MEASUREMENT_STD,
                   process_std: float | None = None) -> SmoothedJoints:
    """Forward Kalman filter and RTS smoother over a whole clip.

    The stacked filter's matrices are block diagonal (joints do not interact), so this runs the
    very same filter as filterpy's ``KalmanFilter`` + ``rts_smoother`` on the stacked state, per
    joint. The covariances depend on the validity mask only, not on the angles: joints with the
    same mask column share them, computed once per group (:func:`_covariances`; an all-measured
    stretch reaches the steady state within 20-1000 frames and is then filled, not iterated).
    Given the gains, both passes are linear recursions ``x_k = A_k x_{k-1} + b_k``, solved batched
    over frames (:func:`_linear_recursion`). ``tests/test_smoothing.py`` checks it against filterpy
    and against a frame-by-frame loop to 1e-9.

    Args:
        angles: (N, J) mapped joint angles, rad.
        fps: frame rate, Hz.
        valid: (N, J) bool, False where the angle was not measured (predicted instead).
        model: ``"cv"`` or ``"ca"``.
    """
    angles = np.asarray(angles, dtype=float)
    (_, _, xs), = smooth_offline_chunks(angles, fps, valid, model, measurement_std, process_std,
                                         chunk=max(angles.shape[0], 1))
    return _split(xs, angles.shape[1], xs.shape[-1])


def smooth_offline_chunks(angles: np.ndarray, fps: float, valid: np.ndarray | None = None, model: str = "cv",
                          measurement_std: float = DEFAULT_MEASUREMENT_STD, process_std: float | None = None,
                          chunk: int = 8192):
    """:func:`smooth_offline` chunk by chunk, in bounded memory (for long clips).

    The forward filter is carried exactly from chunk to chunk (state and covariance per joint). The
    backward (RTS) pass of a chunk starts from the filtered state a lookahead further on, as if
    the clip ended there: the error this makes decays like the product of the RTS gains over the
    lookahead, which is sized from the steady-state gain to shrink below 1e-13 (and lengthened by
    every unmeasured frame in it, where the gains do not contract). The chunks equal the whole-clip
    smoother to 1e-9 (``tests/test_smoothing.py``); the work and memory per chunk are
    O(chunk + lookahead).

    Yields:
        (start, stop, states) per chunk: states (stop - start, J, m) smoothed [angle, velocity
        (, acceleration)] per joint.
    """
    angles = np.asarray(angles, dtype=float)
    n, j = angles.shape
    valid = np.ones_like(angles, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    first = first_valid(angles, valid) if n else np.zeros(j)
    yield from smooth_offline_windows(n, first, fps, lambda a, b: (angles[a:b], valid[a:b]), model,
                                      measurement_std, process_std, chunk)


def smooth_offline_windows(n: int, first: np.ndarray, fps: float, window, model: str = "cv",
                           measurement_std: float = DEFAULT_MEASUREMENT_STD, process_std: float | None = None,
                           chunk: int = 8192):
    """:func:`smooth_offline_chunks` over frames that a callback gives window by window (a clip
    mapped chunk by chunk as it is read: the conversion engine).

    Args:
        n: the clip's frames. first: (J,) each joint's first measured angle, rad (the filter's
            start). window: ``window(a, b)`` -> angles (b - a, J) rad and valid (b - a, J) bool of
            frames [a, b); called with increasing ``a`` and with ``b`` at most a lookahead (plus
            the unmeasured frames in it) past the chunk being smoothed.

    Yields:
        (start, stop, states) as :func:`smooth_offline_chunks`.
    """
    f1, q1, x_prev, p_prev = _block_start(first, 1.0 / fps, model, measurement_std, process_std)
    r = measurement_std**2
    chunk = max(int(chunk), 1)
    lookahead = _lookahead(f1, q1, p_prev[0], r) if chunk < n else 0
    start = 0
    while start < n:
        stop = min(n, start + chunk)
        end = stop
        if stop < n:
            # lookahead, plus one frame for every unmeasured frame inside it
            end = min(n, stop + lookahead)
            while True:
                unmeasured = int(np.sum(~window(stop, end)[1].all(axis=1)))
                want = min(n, stop + lookahead + unmeasured)
                if want <= end:
                    break
                end = want
        angles, valid = window(start, end)
        states, x_prev, p_prev = _smooth_window(angles, valid, stop - start, f1, q1, r, x_prev, p_prev,
                                                predict=start > 0)
        yield start, stop, states
        start = stop


def _lookahead(f1: np.ndarray, q1: np.ndarray, p0: np.ndarray, r: float) -> int:
    """Frames after which the steady-state RTS gain's powers fall below 1e-13 (with a margin)."""
    _, covs, _ = _covariances(np.ones(4096, dtype=bool), f1, q1, p0, r, False)
    p = covs[-1]
    gain = p @ f1.T @ np.linalg.inv(f1 @ p @ f1.T + q1)
    power, frames = gain.copy(), 1
    while np.linalg.norm(power, 2) > 1e-13 and frames < 100000:
        power, frames = power @ gain, frames + 1
    return int(1.25 * frames) + 32


def _smooth_window(angles: np.ndarray, valid: np.ndarray, keep: int, f1: np.ndarray, q1: np.ndarray, r: float,
                   x_prev: np.ndarray, p_prev: np.ndarray, predict: bool):
    """Filter and smooth frames (W, J) from the carried state; keep the first ``keep`` frames.

    Args:
        x_prev, p_prev: (J, m), (J, m, m) filtered state and covariance before the window (with
            ``predict``) or the initial ones (without: the first frame is not predicted).

    Returns:
        states (keep, J, m), and the filtered state (J, m) and covariance (J, m, m) at frame keep - 1.
    """
    n, j = angles.shape
    m = f1.shape[0]
    eye = np.eye(m)
    xs = np.empty((keep, j, m))
    x_next = np.empty((j, m))
    p_next = np.empty((j, m, m))
    keys = np.concatenate([valid.T.astype(float), p_prev.reshape(j, -1)], axis=1)
    if np.all(keys == keys[0]):
        groups = [np.arange(j)]
    else:
        _, which = np.unique(keys, axis=0, return_inverse=True)
        which = which.ravel()
        groups = [np.flatnonzero(which == g) for g in range(which.max() + 1)]
    for cols in groups:
        ok = valid[:, cols[0]]
        gain, p_filt, changes = _covariances(ok, f1, q1, p_prev[cols[0]], r, predict)
        # forward filter: x_k = (I - K_k e0^T) F x_{k-1} + K_k z_k (unpredicted first frame: no F)
        a = (eye - gain[:, :, None] * eye[0]) @ f1
        if not predict:
            a[0] = eye - gain[0][:, None] * eye[0]
        z = np.where(ok[:, None], angles[:, cols], 0.0)
        filtered = _linear_recursion(a, gain[:, None, :] * z[:, :, None], x_prev[cols])
        # RTS: xs_k = C_k xs_{k+1} + (I - C_k F) x_k, C_k = P_k F^T (F P_k F^T + Q)^-1
        smoothed = filtered
        if n > 1:
            fresh = np.flatnonzero(changes[:-1])
            p_k = p_filt[fresh]
            c_fresh = p_k @ f1.T @ np.linalg.inv(f1 @ p_k @ f1.T + q1)
            c = c_fresh[np.cumsum(changes[:-1]) - 1]
            rest = filtered[:-1] - filtered[:-1] @ np.swapaxes(c @ f1, -1, -2)
            back = _linear_recursion(c[::-1], rest[::-1], filtered[-1])
            smoothed = np.concatenate([back[::-1], filtered[-1:]])
        xs[:, cols] = smoothed[:keep]
        x_next[cols] = filtered[keep - 1]
        p_next[cols] = p_filt[keep - 1]
    return xs, x_next, p_next


def _covariances(ok: np.ndarray, f1: np.ndarray, q1: np.ndarray, p0: np.ndarray,
                 r: float, predict: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One joint's Kalman gains and filtered covariances over the frames, for a validity mask.

    Args:
        ok: (N,) measured frames; f1, q1: (m, m) transition and process noise; p0: (m, m) the
            covariance before the first frame; r: measurement variance; predict: whether the first
            frame is predicted from ``p0`` (False: ``p0`` is the first frame's prior).

    Returns:
        gains (N, m) (zero where not measured), filtered covariances (N, m, m), and (N,) bool,
        True where the covariance differs from the previous frame's (frame 0: True). Once two
        measured frames in a row leave the covariance unchanged (the steady state, to 1e-14
        relative: rounding may keep the last bit flickering), every further measured frame would
        too: the run up to the next unmeasured frame is filled.
    """
    n, m = ok.shape[0], f1.shape[0]
    gains = np.zeros((n, m))
    covs = np.empty((n, m, m))
    changes = np.ones(n, dtype=bool)
    missing = np.flatnonzero(~ok)
    p = p0.copy()
    k = 0
    while k < n:
        if k > 0 or predict:
            p = f1 @ p @ f1.T + q1
        if ok[k]:
            gain = p[:, 0] / (p[0, 0] + r)
            p = p - gain[:, None] * p[None, 0, :]
            gains[k] = gain
        covs[k] = p
        if k > 0 and ok[k] and ok[k - 1] and np.all(np.abs(p - covs[k - 1]) <= 1e-14 * np.abs(p).max()):
            changes[k] = False
            stop = missing[np.searchsorted(missing, k)] if missing.size and missing[-1] > k else n
            gains[k + 1:stop] = gains[k]
            covs[k + 1:stop] = p
            changes[k + 1:stop] = False
            k = stop
            continue
        k += 1
    return gains, covs, changes


def _linear_recursion(a: np.ndarray, b: np.ndarray, x_start: np.ndarray) -> np.ndarray:
    """All x_k of ``x_k = a_k x_{k-1} + b_k`` (k = 0 .. N-1, x_{-1} = ``x_start``), batched.

    Args:
        a: (N, m, m) per-frame matrices (shared by the J sequences); b: (N, J, m); x_start: (J, m).

    Returns:
        (N, J, m). The frames are cut into about sqrt(N) blocks: each block is solved from zero for
        all blocks at once (with the products of its matrices), then the block starts are chained,
        then added back: O(N) work in about 2 sqrt(N) numpy steps. Equal to the frame-by-frame
        recursion to rounding (contracting filters: 1e-15 relative).
    """
    n, m = a.shape[0], a.shape[1]
    j = b.shape[1]
    if n == 0:
        return np.empty((0, j, m))
    size = max(1, int(np.ceil(np.sqrt(n))))
    blocks = -(-n // size)
    pad = blocks * size - n
    if pad:
        a = np.concatenate([a, np.broadcast_to(np.eye(m), (pad, m, m))])
        b = np.concatenate([b, np.zeros((pad, j, m))])
    a = a.reshape(blocks, size, m, m)
    b = b.reshape(blocks, size, j, m)
    local = np.empty((blocks, size, j, m))
    prod = np.empty((blocks, size, m, m))
    local[:, 0], prod[:, 0] = b[:, 0], a[:, 0]
    for i in range(1, size):
        local[:, i] = local[:, i - 1] @ np.swapaxes(a[:, i], -1, -2) + b[:, i]
        prod[:, i] = a[:, i] @ prod[:, i - 1]
    starts = np.empty((blocks, j, m))
    x = np.asarray(x_start, dtype=float)
    for blk in range(blocks):
        starts[blk] = x
        x = x @ prod[blk, -1].T + local[blk, -1]
    out = local + starts[:, None] @ np.swapaxes(prod, -1, -2)
    return out.reshape(blocks * size, j, m)[:n]


def first_valid(angles: np.ndarray, valid: np.ndarray) -> np.ndarray:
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
        # the stacked filter (filterpy's KalmanFilter) per joint block: (J, m) states,
        # (J, m, m) covariances; equal to it to rounding (tests/test_smoothing.py)
        self._f, self._q, self._x, self._p = _block_start(first, 1.0 / fps, model, measurement_std,
                                                          process_std)
        self._ft = self._f.T.copy()
        self._r = measurement_std**2
        self._n = first.shape[0]
        self._std = measurement_std
        self._started = False
        self._steady: np.ndarray | None = None          # the steady-state gain, once reached
        self._p_filtered: np.ndarray | None = None      # the last all-measured filtered covariance

    def step(self, angles: np.ndarray, valid: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        angles = np.asarray(angles, dtype=float)
        x, p = self._x, self._p
        all_valid = valid is None or bool(np.all(valid))
        if self._started:
            x = x @ self._ft
            if all_valid and self._steady is not None:
                # steady state (the covariance a fixed point, to 1e-14): its gain, no covariance work
                x = x + self._steady * (angles - x[:, 0])[:, None]
                self._x = x
                return x[:, 0].copy(), x[:, 1].copy()
            p = self._f @ p @ self._ft + self._q
        self._started = True
        gain = p[:, :, 0] / (p[:, 0, 0] + self._r)[:, None]            # (J, m)
        correction = gain[:, :, None] * p[:, None, 0, :]
        if all_valid:
            x = x + gain * (angles - x[:, 0])[:, None]
            p = p - correction
            last = self._p_filtered
            if last is not None and np.all(np.abs(p - last) <= 1e-14 * np.abs(p).max()):
                self._steady = gain
            self._p_filtered = p
        else:
            ok = np.asarray(valid, dtype=bool)
            x = x + gain * np.where(ok, angles - x[:, 0], 0.0)[:, None]
            p = p - np.where(ok[:, None, None], correction, 0.0)
            self._steady = self._p_filtered = None
        self._x, self._p = x, p
        return x[:, 0].copy(), x[:, 1].copy()


def smooth_causal(angles: np.ndarray, fps: float, valid: np.ndarray | None = None, model: str = "cv",
                  measurement_std: float = DEFAULT_MEASUREMENT_STD,
                  process_std: float | None = None) -> SmoothedJoints:
    """Run :class:`CausalJointFilter` over a clip (what a live stream would have seen)."""
    angles = np.asarray(angles, dtype=float)
    valid = np.ones_like(angles, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    filt = CausalJointFilter(angles[0], fps, model, measurement_std, process_std)
    pos = np.empty_like(angles)
    vel = np.empty_like(angles)
    for k in range(angles.shape[0]):
        pos[k], vel[k] = filt.step(angles[k], valid[k])
    return SmoothedJoints(pos, vel,
                          np.gradient(vel, 1.0 / fps, axis=0) if len(vel) > 1 else np.zeros_like(vel))
