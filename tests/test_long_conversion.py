"""Bounded-memory, file-to-file conversion: streamed BVH reading, spooled NPZ writing, streamed
pipeline and summary, each equal to the whole-clip path on the real clips of ../shared/data."""

import json

import numpy as np
import pytest

from retarget.conversion import convert, convert_file
from retarget.errors import InputError
from retarget.files import SpooledArray, order_statistic, spooled_median, spooled_percentile
from retarget.readers import load_bvh
from retarget.readers.bvh_stream import open_bvh
from retarget.readers.bvh_write import write_looped_bvh
from retarget.trajectory import Trajectory, TrajectoryWriter, load_trajectory
from tests.conftest import DATA, require

BVH = sorted((DATA / "mocap").glob("*/*.bvh")) if (DATA / "mocap").exists() else []
needs_data = pytest.mark.skipif(not BVH, reason=f"test data not found: {DATA}")


def test_spooled_quantiles_equal_numpy():
    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 10, 101, 2000):
        for trial in range(6):
            x = rng.normal(size=n) if trial % 2 else rng.integers(0, 4, n).astype(float)
            k = int(rng.integers(0, n + 1))
            cols = [SpooledArray(), SpooledArray()]
            cols[0].append(x[:k])
            cols[1].append(x[k:])
            for p in (0, 5, 50, 90, 95, 100):
                assert spooled_percentile(cols, p) == np.percentile(x, p)
            assert spooled_median(cols) == np.median(x)
            for r in (0, n // 2, n - 1):        # a tiny limit forces the histogram narrowing
                assert order_statistic(cols, r, limit=5, size=7) == np.sort(x)[r]


def test_trajectory_writer_writes_what_save_writes(tmp_path):
    rng = np.random.default_rng(1)
    n, j = 500, 4
    traj = Trajectory(100.0, "talos", [f"j{i}" for i in range(j)],
                      *(rng.normal(size=(n, w)) for w in (3, 4, j, j, 3, 2)),
                      support_polygon=rng.normal(size=(4, 2)), metadata={"summary": {"frames": n}})
    traj.save(tmp_path / "whole.npz")
    writer = TrajectoryWriter(tmp_path / "parts.npz", 100.0, "talos", traj.joint_names)
    for a in range(0, n, 37):
        for name in ("base_position", "base_orientation", "joint_positions", "joint_velocities", "com",
                     "zmp"):
            writer.append(name, getattr(traj, name)[a:a + 37])
    writer.finish(traj.support_polygon, traj.metadata)
    assert (tmp_path / "whole.npz").read_bytes() == (tmp_path / "parts.npz").read_bytes()
    back = load_trajectory(tmp_path / "parts.npz")
    assert np.array_equal(back.joint_positions, traj.joint_positions) and back.metadata == traj.metadata
    assert sorted(p.name for p in tmp_path.iterdir()) == ["parts.npz", "whole.npz"]   # no temporary left


@needs_data
@pytest.mark.parametrize("clip", BVH, ids=[p.name for p in BVH])
def test_streamed_reader_equals_load_bvh(clip):
    whole = load_bvh(clip)
    for chunk in (2, 7, 100000):
        with open_bvh(clip, chunk=chunk) as stream:
            parts = [m for _, m in stream.chunks()]
            assert stream.info == whole.info and stream.n_frames == whole.n_frames and stream.fps == whole.fps
        assert np.array_equal(np.concatenate([m.positions for m in parts]), whole.positions)
        assert np.array_equal(np.concatenate([m.orientations for m in parts]), whole.orientations)
        assert parts[0].segments == whole.segments


@needs_data
def test_streamed_reader_overrides_and_looped_file(tmp_path):
    clip = require(DATA / "mocap/cmu/bvh11_131_01.bvh")
    looped = write_looped_bvh(clip, tmp_path / "loop.bvh", 3)
    whole = load_bvh(looped, unit="cm", up="z")
    with open_bvh(looped, chunk=500, unit="cm", up="z") as stream:
        assert stream.info == whole.info
        assert np.array_equal(stream.load().positions, whole.positions)
    once = load_bvh(clip)
    n = once.n_frames
    again = load_bvh(looped)
    assert again.n_frames == 3 * n
    assert np.allclose(again.positions[n:2 * n][::-1] - again.positions[n - 1],
                       once.positions - once.positions[-1], atol=1e-9)


def test_streamed_reader_errors_match_load_bvh(tmp_path):
    good = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zposition",
            "End Site", "{", "OFFSET 0 1 0", "}", "}", "MOTION"]
    cases = {
        "truncated": good + ["Frames: 3", "Frame Time: 0.1", "0 0 0", "0 0 0"],
        "extra": good + ["Frames: 1", "Frame Time: 0.1", "0 0 0", "0 0 0"],
        "count": good + ["Frames: 3", "Frame Time: 0.1", "0 0 x", "0 0 0", "0 0"],
        "number": good + ["Frames: 3", "Frame Time: 0.1", "0 0 0", "0 0 x", "0 0 0"],
        "nonfinite": good + ["Frames: 3", "Frame Time: 0.1", "0 0 0", "0 0 nan", "0 0 0"],
        "header": good[:-3] + ["MOTION"],
        "frames": good + ["Frames: many", "Frame Time: 0.1", "0 0 0"],
    }
    for name, lines in cases.items():
        path = tmp_path / f"{name}.bvh"
        path.write_text("\r\n".join(lines) + "\r\n")
        with pytest.raises(InputError) as whole:
            load_bvh(path)
        with pytest.raises(InputError) as parts:
            open_bvh(path, chunk=2)
        assert str(parts.value) == str(whole.value), name
    path = tmp_path / "binary.bvh"
    path.write_bytes(("\n".join(good) + "\n").encode() + b"\xff\xfe\n")
    with pytest.raises(InputError) as whole:
        load_bvh(path)
    with pytest.raises(InputError) as parts:
        open_bvh(path)
    assert str(parts.value) == str(whole.value)


def _flat(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flat(v, prefix + k + ".")
        else:
            yield prefix + k, v


@needs_data
@pytest.mark.parametrize("stabilise", [True, False])
@pytest.mark.parametrize("name", ["mocap/bandai/dataset-2_wave-right-hand_normal_001.bvh",
                                  "mocap/cmu/fairmotion_01_01.bvh"])
def test_convert_file_equals_convert(tmp_path, name, stabilise):
    """Small chunks (every stage crosses chunk boundaries): the same trajectory and summary."""
    from retarget import load_motion

    clip = require(DATA / name)
    chunk = 97
    whole = convert(load_motion(clip), "talos", chunk_frames=chunk, stabilise=stabilise)
    summary = convert_file(clip, tmp_path / "out.npz", "talos", chunk_frames=chunk, stabilise=stabilise)
    parts = load_trajectory(tmp_path / "out.npz")
    # a kinematic stepping conversion (the CMU jumps step) solves a QP per frame in sequence: the last
    # bits of proxsuite's sums (they depend on memory alignment) carry on from frame to frame
    stepping = whole.footsteps is not None
    for key in ("base_position", "base_orientation", "joint_positions", "joint_velocities", "com", "zmp",
                "support_polygon"):
        if stepping:       # 1e-7 m or rad of a configuration is 1e-5 of a difference at 120 fps
            assert np.allclose(getattr(parts, key), getattr(whole, key), rtol=1e-5, atol=1e-5), key
        else:
            assert np.array_equal(getattr(parts, key), getattr(whole, key)), key
    if stepping:
        np.testing.assert_array_equal(parts.contacts, whole.contacts)
        np.testing.assert_allclose(parts.footsteps, whole.footsteps, atol=1e-7)
    # the per-sole split is a QP per frame; its last bits may differ between the two runs (proxsuite's
    # vectorised sums), so a joint exactly at its limit may count on one side and not the other. A
    # kinematic trajectory asks the soles for what they cannot give on many frames, where the split is
    # the closest one, not unique: compared for the balanced trajectories only
    if stabilise:
        for key in ("contact_wrenches", "joint_torques"):
            assert np.allclose(getattr(parts, key), getattr(whole, key), rtol=1e-7, atol=1e-6), key
    sw, sp = dict(_flat(whole.metadata["summary"])), dict(_flat(summary))
    timing = {"compute_time_s", "realtime_factor"}
    for key, value in sw.items():
        if key in timing or key.startswith("stage_seconds"):
            continue
        if key.startswith(("torque_", "sole_cop_margin", "contact_split")) and not stabilise:
            continue
        if key.startswith("torque_over_limit"):
            assert abs(sp[key] - value) <= 1, key
            continue
        if isinstance(value, float) and not np.isnan(value):
            tol = 1e-5 if stepping else 1e-12
            assert sp[key] == pytest.approx(value, rel=tol, abs=tol), key
        elif isinstance(value, float):
            assert np.isnan(sp[key]), key
        else:
            assert sp[key] == value, key
    meta = json.loads(json.dumps(whole.metadata, default=str))
    assert ({k: v for k, v in parts.metadata.items() if k != "summary"}
            == {k: v for k, v in meta.items() if k != "summary"})
