"""The generic segment-pose format, CSV and NPZ (retarget.readers.segments)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retarget.errors import InputError
from retarget.motion import HumanMotion
from retarget.readers import load_motion
from retarget.readers.segments import (
    CSV_HEADER,
    format_motion_csv,
    load_segments_csv,
    load_segments_npz,
    save_motion_csv,
    save_motion_npz,
)

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def standing(n: int = 30, fps: float = 50.0) -> HumanMotion:
    """A still figure (already normalised: z up, ground 0, facing +x, pelvis over the origin)."""
    segs = ("pelvis", "chest", "neck", "head", "left_upper_arm", "right_upper_arm", "left_thigh",
            "left_shank", "left_foot", "left_toes", "right_thigh", "right_shank", "right_foot", "right_toes")
    base = {"pelvis": (0, 0, 0.95), "chest": (0, 0, 1.2), "neck": (0, 0, 1.45), "head": (0, 0, 1.55),
            "left_upper_arm": (0, 0.18, 1.42), "right_upper_arm": (0, -0.18, 1.42),
            "left_thigh": (0, 0.09, 0.9), "left_shank": (0, 0.09, 0.48), "left_foot": (0, 0.09, 0.07),
            "left_toes": (0.13, 0.09, 0.0), "right_thigh": (0, -0.09, 0.9), "right_shank": (0, -0.09, 0.48),
            "right_foot": (0, -0.09, 0.07), "right_toes": (0.13, -0.09, 0.0)}
    pos = np.broadcast_to(np.array([base[s] for s in segs], dtype=float), (n, len(segs), 3)).copy()
    pos[:, segs.index("left_upper_arm"), 0] += 0.05 * np.sin(np.linspace(0, 3, n))
    quat = np.zeros((n, len(segs), 4))
    quat[..., 3] = 1.0
    valid = np.ones((n, len(segs)), dtype=bool)
    valid[5:9, segs.index("right_upper_arm")] = False
    return HumanMotion(fps, segs, pos, quat, valid)


def assert_same(a: HumanMotion, b: HumanMotion, atol: float = 1e-12):
    assert a.segments == b.segments
    assert a.fps == pytest.approx(b.fps, rel=1e-12)
    assert np.abs(a.positions - b.positions).max() <= atol
    assert np.abs(a.orientations - b.orientations).max() <= atol
    assert np.array_equal(a.valid, b.valid)


@pytest.mark.parametrize("writer, reader", [(save_motion_csv, load_segments_csv),
                                            (save_motion_npz, load_segments_npz)])
def test_round_trip_synthetic(tmp_path, writer, reader):
    m = standing()
    path = writer(tmp_path / "out" / "m.dat", m)
    again = reader(path)
    assert_same(again, m)
    assert again.info["unit"] == "m" and again.info["up_axis"] == "z"
    assert sorted(p.name for p in path.parent.iterdir()) == ["m.dat"]  # atomic: no temporary left


@pytest.mark.parametrize("rel", ["mocap/bandai/dataset-2_walk_normal_001.bvh",
                                 "trackers/kinect_v2/Ges05_demopoint.csv",
                                 "trackers/xsens_mvnx/test_mocap.mvnx"])
def test_round_trip_real(tmp_path, rel):
    path = DATA / rel
    if not path.exists():
        pytest.skip(f"real test data not found: {path}")
    m = load_motion(path)
    m.valid[3:7, 2] = False  # some dropouts, kept as flags with their values
    for writer, reader in ((save_motion_csv, load_segments_csv), (save_motion_npz, load_segments_npz)):
        again = reader(writer(tmp_path / "m.bin", m))
        assert_same(again, m, atol=1e-9)


def _csv(tmp_path: Path, rows: list[str], header: str = CSV_HEADER) -> Path:
    path = tmp_path / "s.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def rows_of(m: HumanMotion) -> list[str]:
    return format_motion_csv(m).splitlines()[1:]


def test_missing_rows_and_empty_values_are_held(tmp_path):
    m = standing(n=10)
    rows = [r for r in rows_of(m) if not r.startswith("4,")  or ",chest," not in r]
    rows = [r[:-1] + "0" if r.startswith("6,") and ",neck," in r else r for r in rows]
    rows = [("7,,head,,,,,,,,0" if r.startswith("7,") and ",head," in r else r) for r in rows]
    got = load_segments_csv(_csv(tmp_path, rows))
    chest, neck, head = got.index("chest"), got.index("neck"), got.index("head")
    assert not got.valid[4, chest] and got.valid[3, chest]
    assert np.allclose(got.positions[4, chest], got.positions[3, chest])
    assert not got.valid[6, neck]
    assert not got.valid[7, head] and np.allclose(got.positions[7, head], got.positions[6, head])
    assert got.fps == pytest.approx(50.0)


def test_time_column_optional_with_fps(tmp_path):
    m = standing(n=6)
    rows = [",".join([f[0], "", *f[2:]]) for f in (r.split(",") for r in rows_of(m))]
    with pytest.raises(InputError, match="no time column values: pass fps"):
        load_segments_csv(_csv(tmp_path, rows))
    assert load_segments_csv(_csv(tmp_path, rows), fps=25).fps == 25


def test_rows_in_any_order_and_comments(tmp_path):
    m = standing(n=8)
    rows = rows_of(m)[::-1]
    rows.insert(3, "# a comment")
    rows.insert(5, "")
    path = tmp_path / "s.csv"
    path.write_text("\r\n".join([CSV_HEADER, *rows]) + "\r\n")
    assert_same(load_segments_csv(path), m)


@pytest.mark.parametrize("edit, match", [
    (lambda r: r.replace(",pelvis,", ",belly,"), "line 2: unknown segment 'belly'"),
    (lambda r: r + ",7", "line 2: 12 fields, expected 11"),
    (lambda r: "-1" + r[1:], "line 2: frame '-1' is not a non-negative integer"),
    (lambda r: r[:-1] + "yes", "line 2: valid must be 1 or 0"),
    (lambda r: r.replace(",0.95,", ",nan,"), "line 2: a valid row needs finite px..qw"),
    (lambda r: r.replace(",0.95,", ",0.9.5,"), "line 2: pz: '0.9.5' is not a number"),
    (lambda r: r.replace(",0.0,0.0,0.0,1.0,", ",0.0,0.0,0.0,0.0,"), "line 2: zero quaternion"),
])
def test_bad_rows(tmp_path, edit, match):
    rows = rows_of(standing(n=4))
    rows[0] = edit(rows[0])
    path = _csv(tmp_path, rows)
    with pytest.raises(InputError, match=match) as exc:
        load_segments_csv(path)
    assert str(path) in str(exc.value) and "\n" not in str(exc.value)


def test_bad_csv_files(tmp_path):
    rows = rows_of(standing(n=4))
    with pytest.raises(InputError, match="expected the header"):
        load_segments_csv(_csv(tmp_path, rows, header="frame,segment,x,y,z"))
    with pytest.raises(InputError, match="zero frames"):
        load_segments_csv(_csv(tmp_path, []))
    with pytest.raises(InputError, match=r"line \d+: second row for frame 0, segment pelvis"):
        load_segments_csv(_csv(tmp_path, rows + rows[:1]))
    second = [i for i, r in enumerate(rows) if r.startswith("1,0.02,")][1]
    bad = list(rows)
    bad[second] = bad[second].replace("1,0.02,", "1,0.03,", 1)
    with pytest.raises(InputError, match=f"line {second + 2}: frame 1 has two times"):
        load_segments_csv(_csv(tmp_path, bad))
    rows_t = [r.replace("1,0.02,", "1,0.0,", 1) for r in rows]
    with pytest.raises(InputError, match="frame 1: time does not increase"):
        load_segments_csv(_csv(tmp_path, rows_t))
    no_pelvis = [r for r in rows if ",pelvis," not in r]
    with pytest.raises(InputError, match="no usable pelvis"):
        load_segments_csv(_csv(tmp_path, no_pelvis))


def test_bad_npz_files(tmp_path):
    m = standing(n=4)
    path = tmp_path / "m.npz"
    path.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(InputError, match="not a readable NPZ"):
        load_segments_npz(path)
    np.savez(path, fps=50.0, segments=np.array(m.segments), positions=m.positions,
             orientations=m.orientations)
    with pytest.raises(InputError, match="missing arrays valid"):
        load_segments_npz(path)
    np.savez(path, fps=50.0, segments=np.array(m.segments), positions=m.positions[:, :3],
             orientations=m.orientations, valid=m.valid)
    with pytest.raises(InputError, match="array shapes"):
        load_segments_npz(path)
    np.savez(path, fps=50.0, segments=np.array(["pelvis", "belly"]), positions=m.positions[:, :2],
             orientations=m.orientations[:, :2], valid=m.valid[:, :2])
    with pytest.raises(InputError, match="unknown segment names"):
        load_segments_npz(path)
    pos = m.positions.copy()
    pos[2, 1, 0] = np.nan
    np.savez(path, fps=50.0, segments=np.array(m.segments), positions=pos, orientations=m.orientations,
             valid=m.valid)
    with pytest.raises(InputError, match="frame 2: non-finite pose of valid segment chest"):
        load_segments_npz(path)
    np.savez(path, fps=-1.0, segments=np.array(m.segments), positions=m.positions,
             orientations=m.orientations, valid=m.valid)
    with pytest.raises(InputError, match="fps must be positive"):
        load_segments_npz(path)


def test_npz_segment_order_is_canonicalised(tmp_path):
    m = standing(n=5)
    order = list(range(len(m.segments)))[::-1]
    path = tmp_path / "m.npz"
    np.savez(path, fps=50.0, segments=np.array([m.segments[j] for j in order]),
             positions=m.positions[:, order], orientations=m.orientations[:, order], valid=m.valid[:, order])
    assert_same(load_segments_npz(path), m)


SOURCE = format_motion_csv(standing(n=6))


def _load_text(tmp: Path, text: str) -> None:
    path = tmp / "fuzz.csv"
    path.write_text(text)
    try:
        load_segments_csv(path)
    except InputError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(len(CSV_HEADER), len(SOURCE)),
       edits=st.lists(st.tuples(st.integers(0, len(SOURCE) - 1),
                                st.sampled_from(["", ",", "0", "-", ".", "e", "nan", "inf", "\n", "x",
                                                 "1e999", "pelvis", "chest", "99999"])), max_size=5))
def test_fuzz_csv(tmp_path, cut, edits):
    text = SOURCE
    for pos, repl in edits:
        text = text[:pos] + repl + text[pos + 1:]
    _load_text(tmp_path, text[:cut])


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(body=st.text(alphabet="0123456789.,-e\nnaplvsichet", max_size=300))
def test_fuzz_random_rows(tmp_path, body):
    _load_text(tmp_path, CSV_HEADER + "\n" + body)
