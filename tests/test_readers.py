"""load_motion dispatch and overrides, and the shared post-processing (retarget.readers.common)."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.errors import InputError, OptionError
from retarget.readers import detect_format, load_motion, save_motion_csv, save_motion_npz
from retarget.readers.body import estimate_ground, stationary
from retarget.readers.common import UNIT_SCALES, RawCapture, hold_invalid, parse_unit, quat_multiply
from retarget.readers.normalise import Y_UP_TO_Z_UP, finish_motion, guess_unit

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
FILES = {
    "mocap/bandai/dataset-1_kick_normal_001.bvh": "bvh",
    "mocap/cmu/bvh11_131_03.bvh": "bvh",
    "trackers/kinect_v2/Ges01_wavehand.csv": "kinect_v2_csv",
    "trackers/xsens_mvnx/test_mocap.mvnx": "mvnx",
}
INFO_KEYS = {"format", "convention", "mapping", "unit", "unit_guessed", "up_axis", "up_guessed", "height_m",
             "n_frames", "fps", "invalid_frames", "chirality_ok"}


def data(rel: str) -> Path:
    path = DATA / rel
    if not path.exists():
        pytest.skip(f"real test data not found: {path}")
    return path


def every_real_file() -> list[str]:
    if not DATA.exists():
        return []
    bvh = sorted(str(p.relative_to(DATA)) for p in DATA.glob("mocap/*/*.bvh"))
    trackers = sorted(str(p.relative_to(DATA)) for p in DATA.glob("trackers/*/*")
                      if p.suffix in (".csv", ".mvnx"))
    return bvh + trackers


@pytest.mark.parametrize("rel", every_real_file() or ["(missing)"])
def test_every_real_file_loads(rel):
    m = load_motion(data(rel))
    assert INFO_KEYS <= set(m.info)
    assert m.info["n_frames"] == m.n_frames and m.info["fps"] == m.fps
    assert 1.4 <= m.info["height_m"] <= 2.1
    assert np.allclose(m.position("pelvis")[0, :2], 0.0, atol=1e-12)
    left = m.position("left_thigh")[0] - m.position("right_thigh")[0]
    assert left[1] > 0 and abs(left[0]) < 1e-9
    assert np.allclose(np.linalg.norm(m.orientations, axis=-1), 1.0)


@pytest.mark.parametrize("rel, fmt", FILES.items())
def test_format_by_content_not_extension(tmp_path, rel, fmt):
    path = data(rel)
    disguised = tmp_path / "capture.dat"
    shutil.copyfile(path, disguised)
    m = load_motion(disguised)
    assert m.info["format"] == fmt
    assert np.allclose(m.positions, load_motion(path).positions)


def test_generic_formats_dispatch(tmp_path):
    m = load_motion(data("mocap/bandai/dataset-1_bow_normal_001.bvh"))
    csv = save_motion_csv(tmp_path / "m.csv", m)
    npz = save_motion_npz(tmp_path / "m.npz", m)
    assert detect_format(csv) == "segments_csv" and detect_format(npz) == "segments_npz"
    assert load_motion(csv).info["format"] == "segments_csv"
    assert np.allclose(load_motion(npz).positions, m.positions, atol=1e-12)


def test_overrides(tmp_path):
    path = data("mocap/cmu/bvh11_131_03.bvh")
    ref = load_motion(path)
    m = load_motion(path, unit="cmu", up="y", convention="cmu")
    assert not m.info["unit_guessed"] and not m.info["up_guessed"]
    assert np.allclose(m.positions, ref.positions)
    assert load_motion(path, fps=60).fps == 60
    doubled = load_motion(path, unit=2 * UNIT_SCALES["cmu"])
    assert doubled.info["height_m"] == pytest.approx(2 * ref.info["height_m"], rel=1e-6)
    mapping = tmp_path / "map.json"
    mapping.write_text('{"pelvis": "Hips", "chest": "Chest", '
                       '"left_thigh": "LeftHip", "right_thigh": "RightHip"}')
    mapped = load_motion(path, mapping=mapping)
    assert mapped.segments == ("pelvis", "chest", "left_thigh", "right_thigh")
    kinect = load_motion(data("trackers/kinect_v2/Ges01_wavehand.csv"), convention="cmu", level=False)
    assert kinect.info["ignored_overrides"] == ["convention"]


def test_option_errors():
    path = data("mocap/cmu/bvh11_131_03.bvh")
    with pytest.raises(OptionError, match="unknown load option"):
        load_motion(path, scale=2)
    with pytest.raises(OptionError, match="unknown unit 'furlong'"):
        load_motion(path, unit="furlong")
    with pytest.raises(OptionError, match="up axis must be 'y' or 'z'"):
        load_motion(path, up="x")
    with pytest.raises(OptionError, match="fps must be a positive"):
        load_motion(path, fps=-3)
    with pytest.raises(OptionError, match="unit scale must be a positive"):
        load_motion(path, unit=0)


def test_unknown_files(tmp_path):
    empty = tmp_path / "e.bvh"
    empty.write_text("")
    with pytest.raises(InputError, match="empty file"):
        load_motion(empty)
    odd = tmp_path / "o.csv"
    odd.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(InputError, match="unknown CSV"):
        load_motion(odd)
    other = tmp_path / "o.xyz"
    other.write_text("hello")
    with pytest.raises(InputError, match="unknown capture format"):
        load_motion(other)
    with pytest.raises(InputError, match="cannot read"):
        load_motion(tmp_path / "missing.bvh")


# --- common ---------------------------------------------------------------------------------------

def test_y_up_to_z_up_is_a_proper_rotation():
    assert np.isclose(np.linalg.det(Y_UP_TO_Z_UP), 1.0)
    assert np.allclose(Y_UP_TO_Z_UP @ Y_UP_TO_Z_UP.T, np.eye(3))
    assert np.allclose(Y_UP_TO_Z_UP @ [1.0, 2.0, 3.0], [3.0, 1.0, 2.0])  # (x, y, z) -> (z, x, y)


@pytest.mark.parametrize("unit", list(UNIT_SCALES))
def test_guess_unit(unit):
    for metres in (1.45, 1.7, 2.0):
        assert guess_unit(metres / UNIT_SCALES[unit]) == unit
    assert parse_unit(unit) == (unit, UNIT_SCALES[unit])
    assert parse_unit("0.5") == ("0.5 m", 0.5)


def test_quat_multiply_matches_scipy():
    a, b = Rotation.random(5, random_state=1), Rotation.random(5, random_state=2)
    q = quat_multiply(a.as_quat(), b.as_quat())
    assert np.allclose(Rotation.from_quat(q).as_matrix(), (a * b).as_matrix(), atol=1e-12)
    assert np.allclose(quat_multiply(-a.as_quat(), b.as_quat()), -q)  # the sign is kept, not canonicalised


def test_stationary_and_ground():
    fps = 100.0
    t = np.arange(200) / fps
    still = np.zeros((200, 1, 3))
    moving = np.stack([t, 0 * t, 0 * t], axis=1)[:, None, :]  # 1 m/s
    assert stationary(still, fps).all() and not stationary(moving, fps).any()
    toggling = still.copy()
    toggling[::2, 0, 2] = 0.05  # a joint jumping 5 cm every other frame is not still
    assert not stationary(toggling, fps).any()
    segs = ("left_foot", "left_toes")
    pos = np.zeros((200, 2, 3))
    pos[:, 0, 2], pos[:, 1, 2] = 0.31, 0.25
    pos[100:, :, 0] = np.linspace(0, 2, 100)[:, None]  # moves after frame 100, lifted
    pos[100:, :, 2] += 0.2
    ground, how = estimate_ground(segs, pos, np.ones((200, 2), bool), fps)
    assert ground == pytest.approx(0.25) and "still" in how


def test_hold_invalid():
    v = np.arange(12, dtype=float).reshape(6, 1, 2)
    ok = np.array([False, True, False, False, True, False])[:, None]
    h = hold_invalid(v, ok)
    assert h[:, 0, 0].tolist() == [2, 2, 2, 2, 8, 8]


def _raw(positions: np.ndarray, segs: tuple[str, ...]) -> RawCapture:
    n = positions.shape[0]
    q = np.zeros((n, len(segs), 4))
    q[..., 3] = 1.0
    return RawCapture(30.0, segs, positions, q, np.ones((n, len(segs)), bool))


def test_finish_motion_heading_and_chirality():
    segs = ("pelvis", "chest", "left_thigh", "left_foot", "left_toes", "right_thigh", "right_foot",
            "right_toes")
    # Z-up figure facing +y (its left is -x), 2 m away from the origin
    base = np.array([[0, 0, 1.0], [0, 0, 1.3], [-0.1, 0, 0.95], [-0.1, 0, 0.08], [-0.1, 0.12, 0.02],
                     [0.1, 0, 0.95], [0.1, 0, 0.08], [0.1, 0.12, 0.02]]) + [2.0, 1.0, 0.5]
    pos = np.broadcast_to(base, (10, len(segs), 3)).copy()
    m = finish_motion(_raw(pos, segs), "x", fmt="test", unit="m", up="z")
    assert m.info["heading_deg"] == pytest.approx(90.0)
    assert np.allclose(m.position("pelvis")[0], [0, 0, 0.98])
    assert np.allclose(m.position("left_thigh")[0], [0, 0.1, 0.93])
    assert m.info["chirality_ok"] is True and m.position("left_toes")[0, 0] > 0
    # a mirrored capture (x -> -x): left and right swap sides, so the toes end up behind
    mirrored = pos * [-1, 1, 1]
    bad = finish_motion(_raw(mirrored, segs), "x", fmt="test", unit="m", up="z")
    assert bad.info["chirality_ok"] is False and "mirrored" in bad.info["notes"][0]


def test_finish_motion_requires_trunk():
    with pytest.raises(InputError, match="no chest segment"):
        finish_motion(_raw(np.zeros((3, 1, 3)), ("pelvis",)), "x.bvh", fmt="test")


def test_heading_uses_rotation_about_vertical_only():
    path = data("mocap/bandai/dataset-2_walk_normal_001.bvh")
    m = load_motion(path)
    # the heading correction is a rotation about z: heights are untouched by it
    pelvis_height = m.position("pelvis")[:, 2]
    assert pelvis_height.min() > 0.8 and math.isfinite(m.info["heading_deg"])
