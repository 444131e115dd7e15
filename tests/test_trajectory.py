"""retarget.trajectory: the NPZ/CSV exchange format, atomic writes, bad files."""

import numpy as np
import pytest

from retarget.errors import InputError
from retarget.files import atomic_write_bytes
from retarget.trajectory import Trajectory, load_trajectory


def sample_trajectory(n=20, j=4):
    rng = np.random.default_rng(0)
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return Trajectory(
        fps=30.0, robot="talos", joint_names=[f"j{i}" for i in range(j)],
        base_position=rng.normal(size=(n, 3)), base_orientation=quat,
        joint_positions=rng.normal(size=(n, j)), joint_velocities=rng.normal(size=(n, j)),
        com=rng.normal(size=(n, 3)), zmp=rng.normal(size=(n, 2)), support_polygon=rng.normal(size=(5, 2)),
        metadata={"source": "x.bvh", "options": {"solver": "qp"}, "summary": {"frames": n}})


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_round_trip(tmp_path, suffix):
    traj = sample_trajectory()
    path = traj.save(tmp_path / f"t{suffix}")
    back = load_trajectory(path)
    for key in ("base_position", "base_orientation", "joint_positions", "joint_velocities", "com", "zmp",
                "support_polygon"):
        assert np.allclose(getattr(back, key), getattr(traj, key), atol=1e-8), key
    assert back.joint_names == traj.joint_names and back.fps == traj.fps and back.robot == "talos"
    assert back.metadata == traj.metadata


def test_npz_keys_are_the_documented_format(tmp_path):
    path = sample_trajectory().save(tmp_path / "t.npz")
    with np.load(path) as z:
        assert {"fps", "robot", "joint_names", "base_position", "base_orientation", "joint_positions",
                "joint_velocities", "com", "zmp", "support_polygon", "metadata"} <= set(z.files)


def test_failed_write_leaves_no_file(tmp_path):
    target = tmp_path / "out.npz"
    with pytest.raises(TypeError):
        atomic_write_bytes(target, object())  # not bytes: the write fails part way
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_trajectory(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="junk.npz"):
        load_trajectory(junk)
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(InputError, match="missing"):
        load_trajectory(tmp_path / "other.npz")
