"""Kinect v2 joint CSV reader (retarget.readers.kinect)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from retarget.errors import InputError
from retarget.readers.kinect import (
    KINECT_JOINTS,
    limb_frames,
    load_kinect,
    looks_like_kinect,
    motion_from_kinect,
    parse_kinect_csv,
    segment_frames,
)
from tests.conftest import still_lowest

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "trackers" / "kinect_v2"
FILES = ["Ges01_wavehand.csv", "Ges05_demopoint.csv"]
#: Ges05's foot joints toggle between two positions 4-7 cm apart for stretches of frames while the
#: person stands (tracking state 2 throughout): the right foot's toe joint then reads up to 4.4 cm
#: above the ground. Ges01 holds the 1 cm bound.
GROUND_TOL = {"Ges01_wavehand.csv": 0.01, "Ges05_demopoint.csv": 0.05}


def kinect(name: str) -> Path:
    path = DATA / name
    if not path.exists():
        pytest.skip(f"real test data not found: {path}")
    return path




@pytest.mark.parametrize("name", FILES)
def test_real_files_load(name):
    m = load_kinect(kinect(name))
    info = m.info
    assert info["format"] == "kinect_v2_csv" and len(m.segments) == 20
    assert m.fps == pytest.approx(30.3, abs=0.1)
    assert info["timing"]["median_interval_ms"] == pytest.approx(33.0, abs=0.1)
    assert info["timing"]["irregular_intervals"] == 2  # two dropped frames (66 ms gaps), kept as they are
    assert info["unit"] == "m" and not info["unit_guessed"] and info["up_axis"] == "y"
    assert 1.4 <= info["height_m"] <= 2.1
    assert info["chirality_ok"] is True
    assert 0 < info["level_tilt_deg"] < 10
    assert m.valid.all()
    left = m.position("left_thigh")[0] - m.position("right_thigh")[0]
    assert left[1] > 0.05 and abs(left[0]) < 1e-9
    assert np.allclose(m.position("pelvis")[0, :2], 0.0, atol=1e-12)


@pytest.mark.parametrize("name", FILES)
def test_ground_where_feet_stand_still(name):
    m = load_kinect(kinect(name))
    lows = np.concatenate(still_lowest(m))
    assert lows.size > 100
    assert abs(np.median(lows)) < 0.01
    assert np.abs(lows).max() < GROUND_TOL[name], np.abs(lows).max()


@pytest.mark.parametrize("name", FILES)
def test_frames_follow_the_bones(name):
    m = load_kinect(kinect(name))
    for seg, child in (("left_upper_arm", "left_forearm"), ("right_forearm", "right_hand"),
                       ("left_thigh", "left_shank"), ("right_shank", "right_foot")):
        bone = m.position(seg) - m.position(child)
        z = m.rotation(seg).apply([0.0, 0.0, 1.0])
        assert np.allclose(z, bone / np.linalg.norm(bone, axis=1, keepdims=True), atol=1e-9)
    # standing: pelvis z is up, y is left; the shanks' y (knee axis) points left too
    for seg in ("pelvis", "left_shank", "right_shank"):
        r = m.rotation(seg)[0]
        assert r.apply([0, 0, 1])[2] > 0.9 and r.apply([0, 1, 0])[1] > 0.8, seg


def test_segment_frames_are_rotation_equivariant():
    _, p, _ = parse_kinect_csv(kinect(FILES[0]).read_text())
    rot = Rotation.from_euler("xyz", [20, -35, 70], degrees=True).as_matrix()
    a = segment_frames(p)
    b = segment_frames(p @ rot.T)
    for name in a:
        assert np.allclose(rot @ a[name], b[name], atol=1e-9), name


def test_limb_frames_hold_twist_when_straight():
    n = 6
    parent = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    z = np.tile([0.0, 0.0, 1.0], (n, 1))
    bend = np.array([0.8, 0.8, 0.0, 0.0, 0.3, 0.8])  # sine of the bend; plane normal along x
    normal = bend[:, None] * np.array([1.0, 0.0, 0.0])
    r = limb_frames(z, normal, parent)
    y = r[:, :, 1]
    assert np.allclose(y[[0, 1, 2, 3, 5]], [1.0, 0.0, 0.0])  # straight frames keep the last twist
    assert np.allclose(r[:, :, 2], z)
    assert np.allclose(np.linalg.det(r), 1.0)


def _write(tmp_path: Path, rows: list[str]) -> Path:
    path = tmp_path / "k.csv"
    path.write_text("\n".join(rows) + "\n")
    return path


def test_untracked_joints_are_held_and_invalid(tmp_path):
    rows = kinect(FILES[0]).read_text().splitlines()
    elbow = KINECT_JOINTS.index("ElbowLeft")
    out = []
    for k, row in enumerate(rows):
        fields = row.split(",")
        if 20 <= k < 30:
            base = 1 + 4 * elbow
            fields[base: base + 4] = ["0", "0", "0", "0"]  # not tracked: the SDK writes zeros
        out.append(",".join(fields))
    m = load_kinect(_write(tmp_path, out))
    ref = load_kinect(kinect(FILES[0]))
    fa = m.index("left_forearm")
    assert not m.valid[20:30, fa].any() and m.valid[:20, fa].all() and m.valid[30:, fa].all()
    assert not m.valid[20:30, m.index("left_upper_arm")].any()
    assert m.info["invalid_frames"]["left_forearm"] == 10
    assert np.allclose(m.position("left_forearm")[20:30], m.position("left_forearm")[19])
    assert np.allclose(m.positions[:20], ref.positions[:20], atol=1e-9)


def test_never_tracked_joint_drops_its_segments():
    ticks, p, states = parse_kinect_csv(kinect(FILES[0]).read_text())
    states = states.copy()
    states[:, KINECT_JOINTS.index("FootRight")] = 0
    m = motion_from_kinect(ticks, p, states, "k.csv")
    assert "right_foot" not in m.segments and "right_toes" not in m.segments
    assert m.info["never_tracked"] == ["FootRight"]
    states[:, KINECT_JOINTS.index("SpineMid")] = 0
    with pytest.raises(InputError, match="SpineMid are never tracked"):
        motion_from_kinect(ticks, p, states, "k.csv")


def test_level_and_up_options(tmp_path):
    path = kinect(FILES[1])
    flat = load_kinect(path, level=False)
    assert "level_tilt_deg" not in flat.info
    levelled = load_kinect(path)
    # levelling straightens the body axis: the neck is more nearly above the feet
    def lean(m):
        d = m.position("left_clavicle") - 0.5 * (m.position("left_foot") + m.position("right_foot"))
        return np.degrees(np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])).mean()
    assert lean(levelled) < lean(flat)
    assert load_kinect(path, fps=15).fps == 15


def test_detection():
    first = kinect(FILES[0]).read_text().splitlines()[0]
    assert looks_like_kinect(first) and looks_like_kinect(first.rstrip(","))
    assert not looks_like_kinect("frame,time,segment")
    assert not looks_like_kinect(",".join(["1"] * 50))


@pytest.mark.parametrize("edit, match", [
    (lambda f: f[:-3], "values, a Kinect v2 row has 101"),
    (lambda f: f[:5] + ["0.1x"] + f[6:], "field 6: '0.1x' is not a number"),
    (lambda f: f[:5] + ["nan"] + f[6:], "non-finite value"),
    (lambda f: f[:4] + ["7"] + f[5:], "tracking state of SpineBase is 7"),
])
def test_bad_rows(tmp_path, edit, match):
    rows = kinect(FILES[0]).read_text().splitlines()[:20]
    fields = rows[10].split(",")
    rows[10] = ",".join(edit(fields))
    path = _write(tmp_path, rows)
    with pytest.raises(InputError, match=match) as exc:
        load_kinect(path)
    assert f"{path}: line 11" in str(exc.value) and "\n" not in str(exc.value)


def test_bad_files(tmp_path):
    rows = kinect(FILES[0]).read_text().splitlines()[:20]
    rows[5], rows[6] = rows[6], rows[5]
    with pytest.raises(InputError, match="line 7: timestamp not after"):
        load_kinect(_write(tmp_path, rows))
    with pytest.raises(InputError, match="zero frames"):
        load_kinect(_write(tmp_path, ["", "  "]))
    with pytest.raises(InputError, match="cannot read"):
        load_kinect(tmp_path / "missing.csv")


def _fuzz_source() -> str:
    path = DATA / FILES[0]
    if path.exists():
        return "\n".join(path.read_text().splitlines()[:8]) + "\n"
    return ",".join(["1"] + ["0.5,0.5,2.0,2"] * 25) + ",\n"


SOURCE = _fuzz_source()


def _load_text(tmp: Path, text: str) -> None:
    path = tmp / "fuzz.csv"
    path.write_bytes(text.encode("utf-8", errors="surrogatepass") if text else b"")
    try:
        load_kinect(path)
    except InputError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(0, len(SOURCE)),
       edits=st.lists(st.tuples(st.integers(0, len(SOURCE) - 1),
                                st.sampled_from(["", ",", "0", "-", ".", "e", "nan", "inf", "\n", "9e99",
                                                 "x"])),
                      max_size=4))
def test_fuzz_csv(tmp_path, cut, edits):
    text = SOURCE
    for pos, repl in edits:
        text = text[:pos] + repl + text[pos + 1:]
    _load_text(tmp_path, text[: max(cut, len(text) // 2)])


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(alphabet="0123456789.,-e\n", max_size=300))
def test_fuzz_random_text(tmp_path, text):
    _load_text(tmp_path, text)
