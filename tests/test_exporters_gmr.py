"""retarget.exporters.gmr: the pickled dict, root pose x,y,z,w, dofs, link positions in the root frame
(against an independent FK), and a pickle that does not depend on NumPy 2's module names."""

import pickle
import pickletools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.exporters import export
from retarget.exporters.gmr import KEYS
from retarget.exporters.model import resolve_model
from tests.conftest import REPO, converted
from tests.test_exporters_bodies import independent_body_poses, smooth_trajectory, urdf_tree

SAMPLE = REPO / "data" / "samples" / "reach.bvh"


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    traj = converted(SAMPLE, "g1", stabilise=False)[1]
    path = export(traj, tmp_path_factory.mktemp("gmr") / "reach.pkl", "gmr").path
    with open(path, "rb") as f:
        return traj, path, pickle.load(f)


def test_keys_types_and_round_trip(sample):
    traj, _, d = sample
    n, j = traj.joint_positions.shape
    assert list(d) == list(KEYS)
    assert d["fps"] == 30 and isinstance(d["fps"], int)
    assert isinstance(d["link_body_list"], list) and d["link_body_list"][0] == "pelvis"
    b = len(d["link_body_list"])
    assert d["root_pos"].shape == (n, 3) and d["root_rot"].shape == (n, 4)
    assert d["dof_pos"].shape == (n, j) and d["local_body_pos"].shape == (n, b, 3)
    assert all(type(d[k]) is np.ndarray and d[k].dtype == np.float64 and d[k].flags.writeable
               for k in ("root_pos", "root_rot", "dof_pos", "local_body_pos"))
    assert np.array_equal(d["root_pos"], traj.base_position)
    assert np.array_equal(d["dof_pos"], traj.joint_positions)
    # quaternion order x, y, z, w: converting back gives the base rotation
    back = Rotation.from_quat(d["root_rot"]).as_matrix()
    assert np.allclose(back, Rotation.from_quat(traj.base_orientation).as_matrix(), atol=1e-12)
    assert np.array_equal(d["root_rot"][:, 3], traj.base_orientation[:, 3])


def test_local_body_positions_match_independent_fk(sample):
    traj, _, d = sample
    urdf = resolve_model(traj).urdf
    names = d["link_body_list"]
    assert sorted(names) == sorted(urdf_tree(str(urdf))[1])
    frames = [0, traj.n_frames // 2, traj.n_frames - 1]
    world = independent_body_poses(urdf, traj, names, frames)[..., :3, 3]
    root_rot = Rotation.from_quat(traj.base_orientation[frames]).as_matrix()
    expected = np.einsum("nji,nbj->nbi", root_rot, world - traj.base_position[frames][:, None, :])
    assert np.allclose(d["local_body_pos"][frames], expected, atol=1e-9)
    assert np.allclose(d["local_body_pos"][:, 0], 0.0, atol=1e-12)  # the root link is the root frame


def test_pickle_names_no_numpy_internals(sample):
    _, path, _ = sample
    strings = {arg for op, arg, _ in pickletools.genops(path.read_bytes()) if isinstance(arg, str)}
    assert "numpy" in strings and "ndarray" in strings
    assert not {s for s in strings if s.startswith(("numpy.core", "numpy._core", "_reconstruct"))}


def test_fractional_fps_stays_float(tmp_path):
    traj = smooth_trajectory("g1", n=3, fps=30.303)
    with open(export(traj, tmp_path / "x.pkl", "gmr").path, "rb") as f:
        d = pickle.load(f)
    assert d["fps"] == 30.303 and isinstance(d["fps"], float)
