"""retarget.smoothing: Kalman filter (filterpy), offline RTS and causal."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from retarget.errors import OptionError
from retarget.smoothing import (
    DEFAULT_MEASUREMENT_STD,
    CausalJointFilter,
    SmoothedJoints,
    _block_model,
    _block_start,
    _checked_noise,
    _split,
    first_valid,
    smooth_causal,
    smooth_offline,
)

# --- the references the batched filters are checked against (filterpy's stacked filter, a frame loop)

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


def _smooth_offline_loop(angles: np.ndarray, fps: float, valid: np.ndarray | None = None, model: str = "cv",
                         measurement_std: float = DEFAULT_MEASUREMENT_STD,
                         process_std: float | None = None) -> SmoothedJoints:
    """The frame-by-frame reference of :func:`smooth_offline` (the tests compare the two)."""
    angles = np.asarray(angles, dtype=float)
    n, j = angles.shape
    valid = np.ones_like(angles, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    first = first_valid(angles, valid)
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


FPS = 30.0


def signal(seconds=6.0, seed=0, noise=0.02):
    t = np.arange(0.0, seconds, 1.0 / FPS)
    truth = np.stack([0.8 * np.sin(2 * np.pi * 0.5 * t), 0.5 * np.sin(2 * np.pi * 1.0 * t + 1.0),
                      0.6 * np.clip(t - 2.0, 0.0, 1.5)], axis=1)
    rng = np.random.default_rng(seed)
    return t, truth, truth + rng.normal(0.0, noise, truth.shape)


def rms(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


@pytest.mark.parametrize("model", ["cv", "ca"])
def test_offline_lower_error_than_raw(model):
    _, truth, meas = signal()
    out = smooth_offline(meas, FPS, model=model)
    assert rms(out.positions, truth) < 0.8 * rms(meas, truth)
    assert out.positions.shape == meas.shape == out.velocities.shape


@pytest.mark.parametrize("model", ["cv", "ca"])
def test_causal_lower_error_and_bounded_lag(model):
    _, truth, meas = signal()
    out = smooth_causal(meas, FPS, model=model)
    assert rms(out.positions, truth) < rms(meas, truth)
    for j in range(2):
        lags = range(0, 8)
        err = [np.mean((out.positions[lag:, j] - truth[: len(truth) - lag, j]) ** 2) for lag in lags]
        assert int(np.argmin(err)) <= 2  # frames of lag at 30 fps


def test_velocity_estimate():
    t, truth, meas = signal(noise=0.005)
    out = smooth_offline(meas, FPS)
    true_vel = np.gradient(truth[:, 0], 1.0 / FPS)
    assert rms(out.velocities[5:-5, 0], true_vel[5:-5]) < 0.15


def test_invalid_frames_are_predicted_not_measured():
    _, truth, meas = signal(noise=0.005)
    valid = np.ones_like(meas, dtype=bool)
    corrupted = meas.copy()
    corrupted[60:70, 0] = 50.0  # a dropout filled with garbage
    valid[60:70, 0] = False
    out = smooth_offline(corrupted, FPS, valid=valid)
    assert np.abs(out.positions[60:70, 0] - truth[60:70, 0]).max() < 0.1
    causal = smooth_causal(corrupted, FPS, valid=valid)
    assert np.abs(causal.positions[60:70, 0] - truth[60:70, 0]).max() < 0.3


def test_streaming_filter_matches_batch_causal():
    _, _, meas = signal()
    batch = smooth_causal(meas, FPS)
    filt = CausalJointFilter(meas[0], FPS)
    for k in range(len(meas)):
        pos, vel = filt.step(meas[k])
        assert np.allclose(pos, batch.positions[k]) and np.allclose(vel, batch.velocities[k])


def test_bad_options():
    _, _, meas = signal()
    with pytest.raises(OptionError):
        smooth_offline(meas, FPS, model="banana")
    with pytest.raises(OptionError):
        smooth_offline(meas, -1.0)
    with pytest.raises(OptionError):
        smooth_offline(meas, FPS, measurement_std=0.0)


def test_batched_offline_filter_equals_filterpy():
    """The batched block filter is filterpy's KalmanFilter + rts_smoother on the stacked state."""
    _, _, meas = signal(seconds=2.0)
    valid = np.ones_like(meas, dtype=bool)
    valid[10:14, 1] = False
    for model in ("cv", "ca"):
        kf, m = _make_filter(meas[0], 1.0 / FPS, model, 0.02, None)
        xs, ps = [], []
        for k in range(len(meas)):
            if k:
                kf.predict()
            if valid[k].all():
                kf.update(meas[k])
            else:
                kf.update(meas[k][valid[k]], R=np.eye(int(valid[k].sum())) * 0.02**2, H=kf.H[valid[k]])
            xs.append(kf.x.copy())
            ps.append(kf.P.copy())
        ref, _, _, _ = kf.rts_smoother(np.array(xs), np.array(ps))
        ours = smooth_offline(meas, FPS, valid=valid, model=model)
        ref = ref.reshape(len(meas), 3, m)
        assert np.allclose(ours.positions, ref[..., 0], atol=1e-9)
        assert np.allclose(ours.velocities, ref[..., 1], atol=1e-9)


@pytest.mark.parametrize("model", ["cv", "ca"])
@pytest.mark.parametrize("fps", [30.0, 120.0])
def test_batched_offline_equals_frame_loop(model, fps):
    """Shared covariances, the filled steady state and the blocked recursions change nothing."""
    rng = np.random.default_rng(3)
    angles = np.cumsum(rng.normal(0.0, 0.05, (2501, 6)), axis=0)
    valid = rng.uniform(size=angles.shape) > 0.05      # scattered dropouts
    valid[:, 0] = True                                 # one joint always measured (steady state)
    valid[400:700, 3] = False                          # a long dropout
    valid[:5, 4] = False                               # not measured at the start
    angles[~valid] = np.nan                            # unmeasured values must not leak in
    ours = smooth_offline(angles, fps, valid=valid, model=model)
    ref = _smooth_offline_loop(angles, fps, valid=valid, model=model)
    assert np.abs(ours.positions - ref.positions).max() < 1e-9
    assert np.abs(ours.velocities - ref.velocities).max() < 1e-9
    assert np.abs(ours.accelerations - ref.accelerations).max() < 1e-9
    for n in (2, 3, 17):
        short, ref = (smooth_offline(angles[:n], fps, valid[:n], model),
                      _smooth_offline_loop(angles[:n], fps, valid[:n], model))
        assert np.allclose(short.positions, ref.positions, atol=1e-12, equal_nan=True)


@pytest.mark.parametrize("model", ["cv", "ca"])
@pytest.mark.parametrize("fps", [30.0, 120.0, 1000.0])
def test_chunked_offline_equals_whole_clip(model, fps):
    """Bounded-memory chunks (exact forward carry, RTS lookahead) give the whole-clip smoother."""
    from retarget.smoothing import smooth_offline_chunks

    rng = np.random.default_rng(5)
    angles = np.cumsum(rng.normal(0.0, 0.05, (6001, 5)), axis=0)
    valid = rng.uniform(size=angles.shape) > 0.02
    valid[:, 0] = True
    valid[2900:3400, 2] = False                        # a dropout across a chunk border
    angles[~valid] = np.nan
    whole = smooth_offline(angles, fps, valid=valid, model=model)
    for chunk in (700, 3000):
        parts = list(smooth_offline_chunks(angles, fps, valid, model, chunk=chunk))
        assert [p[0] for p in parts] == list(range(0, 6001, chunk))
        states = np.concatenate([p[2] for p in parts])
        assert np.abs(states[..., 0] - whole.positions).max() < 1e-9
        assert np.abs(states[..., 1] - whole.velocities).max() < 1e-9 * fps


def test_causal_block_filter_equals_filterpy():
    """The per-joint block filter of CausalJointFilter is filterpy's stacked filter."""
    _, _, meas = signal(seconds=2.0)
    valid = np.ones_like(meas, dtype=bool)
    valid[10:14, 1] = False
    valid[30:33] = False
    for model in ("cv", "ca"):
        kf, m = _make_filter(meas[0], 1.0 / FPS, model, 0.02, None)
        ours = CausalJointFilter(meas[0], FPS, model=model)
        for k in range(len(meas)):
            if k:
                kf.predict()
            _update_masked(kf, meas[k], valid[k], 0.02)
            pos, vel = ours.step(meas[k], valid[k])
            ref = kf.x.reshape(-1, m)
            assert np.abs(pos - ref[:, 0]).max() < 1e-9 and np.abs(vel - ref[:, 1]).max() < 1e-9
