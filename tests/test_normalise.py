"""The world-frame normalisation (retarget.readers.normalise) and what it is built from
(retarget.readers.body, retarget.readers.samples): measured chunk by chunk, the same as whole."""

from __future__ import annotations

import numpy as np
import pytest

from retarget.readers import bvh
from retarget.readers.body import (
    ClipMeasures,
    GroundSamples,
    estimate_ground,
    heading_frames,
    heading_yaw,
    still_window,
)
from retarget.readers.bvh_parse import read_bvh
from retarget.readers.common import RawCapture
from retarget.readers.normalise import ArrayClip, finish_motion, plan_normalisation, up_matrix
from retarget.readers.samples import ArraySamples, SpooledSamples
from tests.conftest import DATA, require


@pytest.fixture(scope="module")
def walk():
    """A real clip's raw capture (Y up, file unit) as motion_from_clip hands it to finish_motion."""
    clip = read_bvh(require(DATA / "mocap/bandai/dataset-2_walk_normal_001.bvh"))
    captured = {}

    def spy(raw, source, **kwargs):
        captured["raw"] = raw
        return finish_motion(raw, source, **kwargs)

    original = bvh.finish_motion                  # the name motion_from_clip calls
    bvh.finish_motion = spy
    try:
        motion = bvh.motion_from_clip(clip, "walk.bvh")
    finally:
        bvh.finish_motion = original
    return captured["raw"], motion


@pytest.mark.parametrize("new", [ArraySamples, SpooledSamples])
def test_samples_give_numpy_quantiles(new):
    rng = np.random.default_rng(3)
    values = rng.normal(size=1001)
    samples = new()
    for piece in np.array_split(values, 7):
        samples.append(piece)
    assert samples.n == values.size
    assert samples.median() == np.median(values)
    for p in (5, 50, 90):
        assert samples.percentile(p) == np.percentile(values, p)
    samples.close()


def test_ground_and_measures_in_chunks_equal_whole(walk):
    _, motion = walk
    seg, pos, valid, fps = motion.segments, motion.positions, motion.valid, motion.fps
    whole = estimate_ground(seg, pos, valid, fps)
    n, margin = motion.n_frames, still_window(fps, motion.n_frames)
    for chunk in (3, 50):
        ground = GroundSamples(seg, fps, SpooledSamples)
        for a in range(0, n, chunk):
            b = min(a + chunk, n)
            lo, hi = max(a - margin, 0), min(b + margin, n)
            ground.add(pos[lo:hi], valid[lo:hi], slice(a - lo, b - lo))
        assert ground.level() == whole
        ground.close()
    one, parts = ClipMeasures(seg), ClipMeasures(seg, SpooledSamples)
    one.add(pos, None, valid)
    for a in range(0, n, 17):
        parts.add(pos[a:a + 17], None, valid[a:a + 17])
    assert (parts.head_top_m(), parts.leg_stature(), parts.chirality) == (
        one.head_top_m(), one.leg_stature(), one.chirality)
    assert one.chirality[0] is True and 1.4 < one.leg_stature() < 2.0


def test_plan_and_apply_are_finish_motion(walk):
    raw, motion = walk
    norm = plan_normalisation(ArrayClip(raw.segments, raw.positions, raw.head_top, raw.valid, raw.fps))
    assert (norm.up_axis, norm.unit) == (motion.info["up_axis"], motion.info["unit"])
    assert np.array_equal(norm.up_rotation, up_matrix(norm.up_axis))
    quat = raw.orientations / np.linalg.norm(raw.orientations, axis=-1, keepdims=True)
    pos, q, _ = norm.apply(raw.positions, quat, raw.head_top)
    assert np.array_equal(pos, motion.positions) and np.array_equal(q, motion.orientations)
    # chunk by chunk, the same frames
    parts = [norm.apply(raw.positions[a:a + 5], quat[a:a + 5], None)[0] for a in range(0, len(pos), 5)]
    assert np.array_equal(np.concatenate(parts), motion.positions)
    assert np.allclose(motion.position("pelvis")[0, :2], 0.0)


def test_heading_frames_cover_the_first_valid_pair():
    segs = ("pelvis", "chest", "left_thigh", "right_thigh", "left_upper_arm", "right_upper_arm")
    valid = np.ones((10, len(segs)), dtype=bool)
    assert heading_frames(segs, valid) == 1
    valid[:4, 2] = False                     # the hips appear at frame 4
    valid[:6, 5] = False                     # the right shoulder at frame 6
    assert heading_frames(segs, valid) == 7
    pos = np.zeros((10, len(segs), 3))
    pos[:, 2, 1], pos[:, 3, 1] = 0.1, -0.1   # left = +y: facing +x
    yaw, how = heading_yaw(segs, pos[:7], valid[:7])
    assert yaw == 0.0 and how == "thighs at frame 4"


def test_finish_motion_reorders_segments():
    segs = ("chest", "pelvis")
    pos = np.array([[[0.0, 0.0, 1.3], [0.0, 0.0, 1.0]]] * 4)
    quat = np.tile([0.0, 0.0, 0.0, 2.0], (4, 2, 1))
    raw = RawCapture(30.0, segs, pos, quat, np.ones((4, 2), bool))
    m = finish_motion(raw, "x", fmt="test", unit="m", up="z")
    assert m.segments == ("pelvis", "chest")
    assert np.allclose(m.positions[0, 1] - m.positions[0, 0], [0, 0, 0.3])
    assert np.allclose(m.orientations, [0, 0, 0, 1])
