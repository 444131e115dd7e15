"""retarget.limiter: speed limiting, deceleration into position limits (adversarial inputs)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from retarget.errors import OptionError
from retarget.limiter import JointLimits, limit

LIMITS = JointLimits(lower=np.array([-1.0, 0.0, -2.5]), upper=np.array([0.5, 2.6, 2.5]),
                     velocity=np.array([2.0, 4.0, 1.0]))


@settings(max_examples=150, deadline=None)
@given(targets=arrays(np.float64, st.tuples(st.integers(2, 80), st.just(3)),
                      elements=st.floats(-20.0, 20.0, allow_nan=False)),
       fps=st.sampled_from([10.0, 30.0, 60.0, 120.0]),
       zone=st.floats(0.01, 0.5))
def test_never_crosses_limits_nor_exceeds_speed(targets, fps, zone):
    out = limit(targets, fps, LIMITS, zone=zone)
    assert np.all(out.positions >= LIMITS.lower - 1e-12)
    assert np.all(out.positions <= LIMITS.upper + 1e-12)
    assert np.all(np.abs(out.velocities) <= LIMITS.velocity + 1e-9)
    assert np.all(np.isfinite(out.positions))


def test_slows_down_to_a_stop_at_the_limit():
    fps = 100.0
    targets = np.tile(np.array([[0.0, 1.0, 0.0]]), (300, 1))
    targets[:, 0] = np.linspace(0.0, 3.0, 300)  # pushes far past the upper limit at speed
    out = limit(targets, fps, LIMITS, zone=0.2)
    q, v = out.positions[:, 0], out.velocities[:, 0]
    dist = LIMITS.upper[0] - q
    # the speed allowed for the step k-1 -> k falls linearly with the distance left at k-1
    allowed = LIMITS.velocity[0] * np.clip(dist[:-1] / 0.2, 0.0, 1.0)
    assert np.all(v[1:] <= allowed + 1e-9)
    assert q.max() <= LIMITS.upper[0]
    assert abs(v[-1]) < 1e-3
    assert out.limited_frames[0] > 0 and out.limited_frames[1] == 0


def test_follows_targets_inside_limits_exactly():
    t = np.linspace(0, 2, 61)
    targets = np.stack([0.2 * np.sin(t), 1.0 + 0.3 * np.sin(t), 0.1 * t], axis=1)
    out = limit(targets, 30.0, LIMITS, zone=0.1)
    assert np.allclose(out.positions, targets)
    assert np.all(out.limited_frames == 0)


def test_from_model_safety_factor_and_margin():
    lim = JointLimits.from_model([-1.0], [1.0], [5.0], velocity_factor=0.8, margin=0.01)
    assert lim.velocity[0] == pytest.approx(4.0)
    assert lim.lower[0] == pytest.approx(-0.99) and lim.upper[0] == pytest.approx(0.99)
    with pytest.raises(OptionError):
        JointLimits.from_model([-1.0], [1.0], [5.0], velocity_factor=1.5)


def test_bad_options():
    with pytest.raises(OptionError):
        limit(np.zeros((3, 3)), 0.0, LIMITS)
    with pytest.raises(OptionError):
        limit(np.zeros((3, 3)), 30.0, LIMITS, zone=0.0)


@pytest.mark.parametrize("scale", [0.002, 0.02, 0.2])
def test_batched_run_equals_frame_steps(scale):
    """Limiter.run (free and pinned stretches vectorised) is Limiter.step frame by frame."""
    from retarget.limiter import _limit_loop

    rng = np.random.default_rng(8)
    limits = JointLimits.from_model(-np.ones(12), np.ones(12), np.full(12, 2.0))
    targets = 0.4 * np.cumsum(rng.normal(0.0, scale, (3000, 12)), axis=0)
    targets[:, 3] = -5.0                         # held beyond a limit: pinned
    targets[1000:1200, 4] = 3.0                  # a jump beyond the other limit and back
    ours = limit(targets, 100.0, limits, start=np.zeros(12))
    ref = _limit_loop(targets, 100.0, limits, start=np.zeros(12))
    assert np.abs(ours.positions - ref.positions).max() < 1e-12
    assert np.abs(ours.velocities - ref.velocities).max() < 1e-9
    assert np.array_equal(ours.limited_frames, ref.limited_frames)
