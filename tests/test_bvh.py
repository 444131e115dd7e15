"""BVH reader and writer (retarget.readers.bvh) on real clips and synthetic ones."""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from retarget.errors import InputError
from retarget.motion import SEGMENT_CHILD
from retarget.readers.bvh import (
    BvhClip,
    BvhJoint,
    clip_from_poses,
    format_bvh,
    forward_kinematics,
    load_bvh,
    local_poses,
    motion_from_clip,
    parse_bvh,
    read_bvh,
    reencode,
    rotate_world,
    scale_clip,
    set_rotation_order,
    write_bvh,
)
from retarget.readers.common import UNIT_SCALES
from retarget.readers.normalise import Y_UP_TO_Z_UP
from retarget.skeletons import convention_mapping
from tests.conftest import still_lowest

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
BANDAI = [
    "bandai/dataset-2_raise-up-right-hand_normal_001.bvh", "bandai/dataset-2_wave-right-hand_normal_001.bvh",
    "bandai/dataset-1_bow_normal_001.bvh", "bandai/dataset-2_walk_normal_001.bvh",
    "bandai/dataset-1_kick_normal_001.bvh",
]
CMU = ["cmu/bvh11_131_01.bvh", "cmu/bvh11_131_03.bvh", "cmu/fairmotion_01_01.bvh"]
ALL = BANDAI + CMU

#: Where a foot stands still its lowest joint must be this close to z = 0 (m). The CMU clips and
#: their foot postures vary between contacts (heel raised, foot pitched): the toe joint of a planted
#: foot sits anywhere between -3 and +3 cm of the clip's median contact height, so no single ground
#: plane puts every contact within 1 cm; they get a documented 3.5 cm bound and a 1 cm bound on
#: the median.
GROUND_TOL = {**{c: 0.01 for c in BANDAI}, **{c: 0.035 for c in CMU}}


def mocap(rel: str) -> Path:
    path = DATA / "mocap" / rel
    if not path.exists():
        pytest.skip(f"real test data not found: {path}")
    return path




@pytest.fixture(scope="module")
def loaded():
    cache = {}

    def get(rel):
        if rel not in cache:
            cache[rel] = load_bvh(mocap(rel))
        return cache[rel]
    return get


# --- real clips -----------------------------------------------------------------------------------

@pytest.mark.parametrize("rel", ALL)
def test_real_clip_loads_normalised(rel, loaded):
    m = loaded(rel)
    info = m.info
    assert info["format"] == "bvh" and m.n_frames > 10
    assert info["convention"] == ("bandai" if rel.startswith("bandai") else "cmu")
    assert info["unit"] == ("cm" if rel.startswith("bandai") else "cmu") and info["unit_guessed"]
    assert info["up_axis"] == "y" and info["up_guessed"]
    assert 1.4 <= info["height_m"] <= 2.1
    assert info["chirality_ok"] is True
    assert m.valid.all() and np.isfinite(m.positions).all()
    # faces +x at frame 0: the right-to-left hip vector is +y; pelvis above the origin
    left = m.position("left_thigh")[0] - m.position("right_thigh")[0]
    assert left[1] > 0.1 and abs(left[0]) < 1e-9
    assert np.allclose(m.position("pelvis")[0, :2], 0.0, atol=1e-12)
    assert 0.7 < m.position("pelvis")[0, 2] < 1.2


@pytest.mark.parametrize("rel", ALL)
def test_bone_lengths_constant(rel, loaded):
    """Limb bones are single BVH bones (the trunk spans several joints that bend)."""
    m = loaded(rel)
    for seg, child in SEGMENT_CHILD.items():
        if seg in ("pelvis", "chest", "neck"):
            continue
        d = np.linalg.norm(m.position(child) - m.position(seg), axis=1)
        assert d.std() < 1e-3, (seg, child, d.std())


@pytest.mark.parametrize("rel", ALL)
def test_ground_where_feet_stand_still(rel, loaded):
    m = loaded(rel)
    lows = still_lowest(m)
    pooled = np.concatenate(lows)
    assert pooled.size > 30
    assert abs(np.median(pooled)) < 0.01
    assert np.abs(pooled).max() < GROUND_TOL[rel], np.abs(pooled).max()


def test_bandai_position_channels_replace_offsets(loaded):
    m = loaded(BANDAI[0])
    thigh = np.linalg.norm(m.position("left_thigh") - m.position("left_shank"), axis=1)
    assert thigh.mean() == pytest.approx(0.390811, abs=1e-4)  # the OFFSET / channel value, not twice it
    # pelvis is Hips (about 94 cm up), not the floor-level joint_Root
    assert m.info["mapping"]["pelvis"] == "Hips"


def test_bandai_root_translation_on_joint_root():
    """The same motion with the translation moved from Hips to joint_Root loads the same."""
    clip = read_bvh(mocap(BANDAI[3]))
    trans, rots = local_poses(clip)
    root, hips = clip.index("joint_Root"), clip.index("Hips")
    assert np.allclose(rots[:, root], np.eye(3))
    offset = np.asarray(clip.joints[hips].offset)
    moved = trans.copy()
    moved[:, root] = trans[:, hips] - offset
    moved[:, hips] = offset
    other = clip_from_poses(clip.joints, moved, rots, clip.frame_time)
    assert np.abs(other.motion[:, :3]).max() > 100  # the root now carries the walk
    a = load_bvh(mocap(BANDAI[3]))
    b = motion_from_clip(other, "moved.bvh")
    assert np.abs(a.positions - b.positions).max() < 1e-9


def test_longest_clip_loads_fast():
    path = mocap("cmu/fairmotion_01_01.bvh")
    load_bvh(path)
    start = time.perf_counter()
    m = load_bvh(path)
    elapsed = time.perf_counter() - start
    assert m.n_frames == 2752
    assert elapsed < 1.0, elapsed


# --- re-encoding property ---------------------------------------------------------------------------

@pytest.mark.parametrize("rel, source, target, unit, order", [
    (BANDAI[3], ("bandai", None), ("mixamo", None), "m", "XYZ"),
    (BANDAI[4], ("bandai", None), ("lafan1", None), "inch", "YZX"),
    (CMU[0], ("cmu", "bvh11"), ("lafan1", None), "inch", "XYZ"),
    (CMU[2], ("cmu", "motionbuilder"), ("xsens", "bvh"), "mm", "XZY"),
])
def test_reencoding_loads_the_same(tmp_path, rel, source, target, unit, order):
    """Another naming convention, rotation order, unit and up axis: same canonical positions."""
    path = mocap(rel)
    clip = read_bvh(path)
    original = load_bvh(path)
    src, dst = convention_mapping(*source), convention_mapping(*target)
    names = {src[s]: dst[s] for s in src}
    names.update({n: f"extra_{n}" for n in clip.names if n not in names})
    scale = UNIT_SCALES[original.info["unit"]] / UNIT_SCALES[unit]
    other = reencode(clip, names=names, rotation_order=order, scale=scale, world=Y_UP_TO_Z_UP)
    out = write_bvh(tmp_path / "re.bvh", other)
    again = load_bvh(out)
    assert again.info["convention"] == target[0]
    assert again.info["unit"] == unit and again.info["up_axis"] == "z"
    assert again.segments == original.segments
    assert np.abs(again.positions - original.positions).max() < 1e-6
    dots = np.abs(np.sum(again.orientations * original.orientations, axis=-1))
    assert np.allclose(dots, 1.0, atol=1e-9)


# --- synthetic clips --------------------------------------------------------------------------------

def standing_clip(n: int = 40, unit: float = 1.0, fps: float = 30.0) -> BvhClip:
    """A LAFAN1-named figure in cm (times ``unit``), Y up, facing +Z, swinging its arms."""
    def j(name, parent, offset, channels=("Zrotation", "Xrotation", "Yrotation"), end=False):
        return BvhJoint(name, parent, tuple(float(v) * unit for v in offset), () if end else channels, end)
    six = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
    joints = [j("Hips", -1, (0, 95, 0), six), j("Spine", 0, (0, 10, 0)), j("Spine1", 1, (0, 12, 0)),
              j("Spine2", 2, (0, 12, 0)), j("Neck", 3, (0, 16, 0)), j("Head", 4, (0, 10, 0)),
              j("Head_End", 5, (0, 18, 0), end=True)]
    for s, sign in (("Left", 1), ("Right", -1)):
        c = len(joints)
        joints += [j(f"{s}Shoulder", 3, (sign * 3, 14, 0)), j(f"{s}Arm", c, (sign * 15, 0, 0)),
                   j(f"{s}ForeArm", c + 1, (0, -28, 0)), j(f"{s}Hand", c + 2, (0, -25, 0)),
                   j(f"{s}Hand_End", c + 3, (0, -8, 0), end=True)]
    for s, sign in (("Left", 1), ("Right", -1)):
        c = len(joints)
        joints += [j(f"{s}UpLeg", 0, (sign * 9, -5, 0)), j(f"{s}Leg", c, (0, -42, 0)),
                   j(f"{s}Foot", c + 1, (0, -41, 0)), j(f"{s}Toe", c + 2, (0, -7, 13)),
                   j(f"{s}Toe_End", c + 3, (0, 0, 5), end=True)]
    nj = len(joints)
    trans = np.broadcast_to(np.array([jt.offset for jt in joints]), (n, nj, 3)).copy()
    rots = np.broadcast_to(np.eye(3), (n, nj, 3, 3)).copy()
    swing = np.radians(30.0) * np.sin(np.linspace(0, 2 * np.pi, n))
    for s in ("Left", "Right"):
        k = [jt.name for jt in joints].index(f"{s}Arm")
        rots[:, k] = Rotation.from_euler("x", swing[:, None]).as_matrix()
    return clip_from_poses(joints, trans, rots, 1.0 / fps)


def test_synthetic_clip_loads(tmp_path):
    m = load_bvh_text(tmp_path, format_bvh(standing_clip()))
    assert m.info["convention"] == "lafan1" and m.info["unit"] == "cm" and m.info["up_axis"] == "y"
    assert m.info["chirality_ok"] is True
    # standing figure: the toes are the lowest joints, on the ground
    assert abs(m.position("left_toes")[:, 2]).max() < 1e-9
    assert np.allclose(m.position("head")[:, 2], 1.55)  # hips 95 cm + spine 60 cm; the toes at 0
    assert m.position("left_toes")[0, 0] > m.position("left_foot")[0, 0]


def load_bvh_text(folder: Path, text: str, name: str = "synthetic.bvh", **kw):
    path = folder / name
    path.write_text(text)
    return load_bvh(path, **kw)


@pytest.mark.parametrize("unit", ["m", "cm", "mm", "inch", "cmu"])
def test_unit_guess(tmp_path, unit):
    clip = scale_clip(standing_clip(), UNIT_SCALES["cm"] / UNIT_SCALES[unit])
    m = load_bvh_text(tmp_path, format_bvh(clip))
    assert m.info["unit"] == unit and m.info["unit_guessed"]
    ref = load_bvh_text(tmp_path, format_bvh(standing_clip()))
    assert np.abs(m.positions - ref.positions).max() < 1e-6


def test_up_axis_guess_and_overrides(tmp_path):
    z_up = rotate_world(standing_clip(), Y_UP_TO_Z_UP)
    m = load_bvh_text(tmp_path, format_bvh(z_up))
    assert m.info["up_axis"] == "z" and m.info["up_guessed"]
    ref = load_bvh_text(tmp_path, format_bvh(standing_clip()))
    assert np.abs(m.positions - ref.positions).max() < 1e-6
    forced = load_bvh_text(tmp_path, format_bvh(standing_clip()), unit="cm", up="y")
    assert not forced.info["unit_guessed"] and not forced.info["up_guessed"]
    scaled = load_bvh_text(tmp_path, format_bvh(standing_clip()), unit=0.02)
    assert scaled.info["unit_scale"] == 0.02
    assert np.allclose(scaled.position("left_thigh") - scaled.position("left_shank"),
                       2 * (ref.position("left_thigh") - ref.position("left_shank")))


def test_forward_kinematics_by_hand():
    text = """HIERARCHY
ROOT a
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT b
  {
    OFFSET 1 0 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    JOINT c
    {
      OFFSET 9 9 9
      CHANNELS 4 Yposition Xposition Zposition Yrotation
      End Site
      {
        OFFSET 0 0 1
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 90 0 0   0 0 0   2 0 0 0
0 0 0 0 90 0   90 0 0  0 1 0 90
"""
    clip = parse_bvh(text)
    assert [j.name for j in clip.joints] == ["a", "b", "c", "c_End"] and clip.joints[3].end_site
    pos, rot = forward_kinematics(clip)
    # frame 0: root at (1, 2, 3) turned 90 deg about z: b is 1 along +y; c's position channels
    # (x=0, y=2, z=0) replace its offset: 2 along the root's y, i.e. world -x
    assert np.allclose(pos[0, 1], [1, 3, 3])
    assert np.allclose(pos[0, 2], [-1, 3, 3])
    # frame 1: root turned 90 deg about y (x -> -z); b turned 90 about x; c at (1, 0, 0) in b
    assert np.allclose(pos[1, 1], [0, 0, -1])
    assert np.allclose(pos[1, 2], [0, 0, -2])
    r1 = Rotation.from_euler("YX", [90, 90], degrees=True) * Rotation.from_euler("Y", 90, degrees=True)
    assert np.allclose(rot[1, 2], r1.as_matrix())
    assert np.allclose(pos[1, 3], pos[1, 2] + r1.apply([0, 0, 1]))
    assert clip.fps == 2.0


def test_line_ends_and_whitespace():
    text = format_bvh(standing_clip())
    ref = parse_bvh(text)
    crlf = text.replace("\n", "\r\n").replace("\t", "  ")
    mixed = "\n".join(line + ("\r" if i % 2 else "") for i, line in enumerate(text.split("\n")))
    for variant in (crlf, mixed, text.replace("\t", " \t ")):
        clip = parse_bvh(variant)
        assert np.array_equal(clip.motion, ref.motion)
        assert clip.joints == ref.joints


def test_writer_round_trip(tmp_path):
    clip = set_rotation_order(standing_clip(), "YXZ")
    out = write_bvh(tmp_path / "sub" / "clip.bvh", clip)
    again = read_bvh(out)
    assert again.joints == clip.joints
    assert np.allclose(again.motion, clip.motion, atol=1e-8)
    pa, _ = forward_kinematics(again)
    pb, _ = forward_kinematics(standing_clip())
    assert np.abs(pa - pb).max() < 1e-9
    assert [p.name for p in out.parent.iterdir()] == ["clip.bvh"]  # no temporary files left


# --- bad input ---------------------------------------------------------------------------------------

def _bad(text: str, match: str, tmp_path: Path):
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as exc:
        load_bvh(path)
    msg = str(exc.value)
    assert str(path) in msg and "\n" not in msg
    return msg


def test_truncated(tmp_path):
    text = format_bvh(standing_clip())
    msg = _bad(text[: text.index("JOINT LeftLeg")], "truncated|ends inside", tmp_path)
    assert "line" in msg
    lines = text.splitlines()
    msg = _bad("\n".join(lines[:-5]) + "\n", "truncated: 'Frames: 40' but only 35 frame lines", tmp_path)
    assert f"line {len(lines) - 5}" in msg
    _bad(text[: text.index("MOTION") + 7], "ends before 'Frames:'", tmp_path)


def test_malformed_numbers_and_counts(tmp_path):
    text = format_bvh(standing_clip())
    lines = text.splitlines()
    first = lines.index("MOTION") + 3
    bad = list(lines)
    bad[first + 2] = bad[first + 2].replace(" ", " 1.2.3 ", 1)
    _bad("\n".join(bad), f"line {first + 3}: frame 2 has", tmp_path)  # one value too many
    vals = lines[first + 4].split()
    vals[7] = "1.2.3"
    bad = list(lines)
    bad[first + 4] = " ".join(vals)
    _bad("\n".join(bad), f"line {first + 5}: frame 4: '1.2.3' is not a number", tmp_path)
    bad = list(lines)
    bad[first] = " ".join(lines[first].split()[:-1])
    _bad("\n".join(bad), f"line {first + 1}: frame 0 has .* values, the hierarchy has .* channels", tmp_path)
    for token in ("nan", "inf", "-Infinity"):
        vals = lines[first + 1].split()
        vals[3] = token
        bad = list(lines)
        bad[first + 1] = " ".join(vals)
        _bad("\n".join(bad), f"line {first + 2}: frame 1 has a non-finite value", tmp_path)
    _bad(text.replace("OFFSET 0 95 0", "OFFSET 0 nan 0"), "non-finite", tmp_path)
    _bad(text.replace("OFFSET 0 95 0", "OFFSET 0 9x5 0"), "not a number", tmp_path)
    _bad(text.replace("CHANNELS 6", "CHANNELS 7", 1), "unknown channel", tmp_path)
    _bad(text.replace("Zrotation", "Wrotation", 1), "unknown channel 'Wrotation'", tmp_path)


def test_structure_errors(tmp_path):
    text = format_bvh(standing_clip())
    lines = text.splitlines()
    n_motion = lines.index("MOTION")
    _bad("\n".join(lines[:n_motion] + ["MOTION", "Frames: 0", "Frame Time: 0.03"]), "zero frames", tmp_path)
    _bad(re.sub(r"Frame Time: \S+", "Frame Time: 0", text), "frame time must be a positive", tmp_path)
    _bad(text.replace("Frames: 40", "Frames: forty"), "expected 'Frames: <count>'", tmp_path)
    _bad(text.replace("JOINT Spine1", "JOINT Spine"), "duplicate joint name 'Spine'", tmp_path)
    _bad(text.replace("HIERARCHY", "HIERARCHIES"), "not a BVH file", tmp_path)
    _bad("", "not a BVH file|ends inside", tmp_path)
    _bad(text.replace("\tJOINT Spine\n", "\tJOINT Spine\n\t}\n", 1), "expected '{'|unexpected", tmp_path)
    lines2 = list(lines)
    lines2.insert(n_motion + 3 + 40, lines[n_motion + 3])
    _bad("\n".join(lines2), "'Frames: 40' but the file has 41 frame lines", tmp_path)


def test_unknown_skeleton_and_mapping(tmp_path):
    clip = standing_clip()
    renamed = reencode(clip, names={n: f"bone{i}" for i, n in enumerate(clip.names)})
    path = tmp_path / "odd.bvh"
    path.write_text(format_bvh(renamed))
    with pytest.raises(InputError, match="unknown skeleton: joint names not recognised: bone0, bone1") as exc:
        load_bvh(path)
    assert str(path) in str(exc.value)
    mapping = tmp_path / "map.yaml"
    names = dict(zip(clip.names, renamed.names, strict=True))
    canon = convention_mapping("lafan1")
    mapping.write_text("".join(f"{seg}: {names[j]}\n" for seg, j in canon.items()))
    m = load_bvh(path, mapping=mapping)
    ref = load_bvh_text(tmp_path, format_bvh(clip))
    assert m.info["convention"] == "mapping"
    assert np.abs(m.positions - ref.positions).max() < 1e-9
    mapping.write_text("pelvis: bone0\n")
    with pytest.raises(InputError, match="required segments chest"):
        load_bvh(path, mapping=mapping)


def test_binary_file(tmp_path):
    path = tmp_path / "bin.bvh"
    path.write_bytes(b"HIERARCHY\n\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="not UTF-8"):
        load_bvh(path)


# --- fuzzing -----------------------------------------------------------------------------------------

def _fuzz_source() -> bytes:
    path = DATA / "mocap" / BANDAI[0]
    if path.exists():
        text = path.read_text()
        lines = text.splitlines()
        cut = lines.index("MOTION")
        # keep the hierarchy and 12 frames, so each example parses quickly
        return ("\n".join(lines[:cut] + ["MOTION", "Frames: 12", lines[cut + 2]] + lines[cut + 3: cut + 15])
                + "\n").encode()
    return format_bvh(standing_clip(n=12)).encode()


SOURCE = _fuzz_source()


def _load_bytes(tmp: Path, data: bytes) -> None:
    path = tmp / "fuzz.bvh"
    path.write_bytes(data)
    try:
        load_bvh(path)
    except InputError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(0, len(SOURCE)))
def test_fuzz_truncation(tmp_path, cut):
    _load_bytes(tmp_path, SOURCE[:cut])


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.integers(0, len(SOURCE) - 1), st.binary(min_size=0, max_size=4)),
                      min_size=1, max_size=4))
def test_fuzz_byte_mutations(tmp_path, edits):
    data = bytearray(SOURCE)
    for pos, repl in edits:
        data[pos: pos + 1] = repl
    _load_bytes(tmp_path, bytes(data))


TOKENS = ["{", "}", "JOINT", "ROOT", "End", "Site", "OFFSET", "CHANNELS", "3", "6", "0", "-1e308", "nan",
          "Xrotation", "Yposition", "MOTION", "Frames:", "Frame", "Time:", "\n", "\r\n", "\t", " ", "Hips"]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(pos=st.integers(0, len(SOURCE)), words=st.lists(st.sampled_from(TOKENS), min_size=1, max_size=6))
def test_fuzz_token_insertions(tmp_path, pos, words):
    data = SOURCE[:pos] + " ".join(words).encode() + SOURCE[pos:]
    _load_bytes(tmp_path, data)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.lists(st.sampled_from(TOKENS + ["x", "1.5", "Head"]), max_size=60).map(" ".join))
def test_fuzz_random_text(tmp_path, text):
    _load_bytes(tmp_path, ("HIERARCHY\n" + text).encode())


def test_rotation_order_conversion_is_exact():
    clip = standing_clip()
    for order in ("XYZ", "ZYX", "YZX"):
        other = set_rotation_order(clip, order)
        assert all(j.rotation_order in ("", order) for j in other.joints)
        pa, ra = forward_kinematics(clip)
        pb, rb = forward_kinematics(other)
        assert np.abs(pa - pb).max() < 1e-9 and np.abs(ra - rb).max() < 1e-9
    assert math.isclose(other.frame_time, clip.frame_time)
