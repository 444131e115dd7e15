"""Naming conventions -> canonical segments (retarget.skeletons)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from retarget.errors import InputError
from retarget.motion import CANONICAL_SEGMENTS
from retarget.skeletons import (
    CONVENTIONS,
    DETECTION_REQUIRED,
    apply_mapping,
    convention_mapping,
    detect_convention,
    load_mapping_file,
    resolve_skeleton,
)

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def data_file(rel: str) -> Path:
    path = DATA / rel
    if not path.exists():
        pytest.skip(f"real test data not found: {path}")
    return path


def bvh_joint_names(path: Path) -> list[str]:
    names = []
    for line in path.read_text().splitlines():
        parts = line.split()
        if parts and parts[0] in ("ROOT", "JOINT"):
            names.append(parts[1])
    return names


BANDAI = [
    "joint_Root", "Hips", "Spine", "Chest", "Neck", "Head",
    "Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L", "Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R",
    "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L", "UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R",
]
MIXAMO_BASE = [
    "Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "HeadTop_End",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand",
    "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LeftToe_End",
    "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "RightToe_End",
]
LAFAN1 = [
    "Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToe", "RightUpLeg", "RightLeg", "RightFoot", "RightToe",
    "Spine", "Spine1", "Spine2", "Neck", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand",
]
XSENS_BVH = [
    "Hips", "Chest", "Chest2", "Chest3", "Chest4", "Neck", "Head",
    "RightCollar", "RightShoulder", "RightElbow", "RightWrist",
    "LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist",
    "RightHip", "RightKnee", "RightAnkle", "RightToe",
    "LeftHip", "LeftKnee", "LeftAnkle", "LeftToe",
]
MVNX = [
    "Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head", "RightShoulder", "RightUpperArm", "RightForeArm",
    "RightHand", "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand", "RightUpperLeg", "RightLowerLeg",
    "RightFoot", "RightToe", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe",
]


def test_bandai_names():
    m = detect_convention(BANDAI)
    assert (m.convention, m.variant) == ("bandai", "bandai")
    assert m.mapping["pelvis"] == "Hips"  # not the floor-level joint_Root
    assert m.mapping["chest"] == "Chest"
    assert m.mapping["left_clavicle"] == "Shoulder_L" and m.mapping["left_upper_arm"] == "UpperArm_L"
    assert m.mapping["right_toes"] == "Toes_R"
    assert set(m.mapping) == set(CANONICAL_SEGMENTS)


@pytest.mark.parametrize("prefix", ["mixamorig:", "mixamorig1:", "MIXAMORIG:"])
def test_mixamo_namespace(prefix):
    names = [prefix + n for n in MIXAMO_BASE]
    m = detect_convention(names)
    assert m.convention == "mixamo"
    assert m.mapping["chest"] == prefix + "Spine2"
    assert m.mapping["left_toes"] == prefix + "LeftToeBase"


def test_mixamo_wins_with_only_canonical_names():
    # A skeleton renamed to Mixamo's canonical joints only (what the re-encoding tests write).
    names = list(convention_mapping("mixamo").values()) + ["Root", "extra_Spine"]
    assert detect_convention(names).convention == "mixamo"


def test_lafan1_and_unprefixed_mixamo():
    m = detect_convention(LAFAN1)
    assert m.convention == "lafan1" and m.mapping["left_toes"] == "LeftToe"
    m = detect_convention(MIXAMO_BASE)  # Mixamo without its namespace reads as LAFAN1 naming
    assert m.convention == "lafan1" and m.mapping["left_toes"] == "LeftToeBase"


def test_xsens_bvh_and_mvnx():
    m = detect_convention(XSENS_BVH)
    assert (m.convention, m.variant) == ("xsens", "bvh")
    assert m.mapping["chest"] == "Chest4" and m.mapping["left_clavicle"] == "LeftCollar"
    assert m.mapping["left_upper_arm"] == "LeftShoulder" and m.mapping["left_thigh"] == "LeftHip"
    m = detect_convention(MVNX)
    assert (m.convention, m.variant) == ("xsens", "mvnx")
    assert m.mapping["chest"] == "T8" and m.mapping["pelvis"] == "Pelvis"


def test_namespace_and_case_are_ignored():
    names = ["Character1:" + n for n in LAFAN1]
    m = detect_convention(names)
    assert m.convention == "lafan1" and m.mapping["pelvis"] == "Character1:Hips"
    m = detect_convention([n.lower() for n in XSENS_BVH])
    assert m.convention == "xsens" and m.mapping["chest"] == "chest4"


@pytest.mark.parametrize("rel, variant, expect", [
    ("mocap/cmu/bvh11_131_01.bvh", "bvh11",
     {"pelvis": "Hips", "chest": "Chest", "neck": "Neck", "left_clavicle": "LeftCollar",
      "left_upper_arm": "LeftShoulder", "left_forearm": "LeftElbow", "left_hand": "LeftWrist",
      "left_thigh": "LeftHip", "left_shank": "LeftKnee", "left_foot": "LeftAnkle", "left_toes": "LeftToe"}),
    ("mocap/cmu/fairmotion_01_01.bvh", "motionbuilder",
     {"pelvis": "Hips", "chest": "Spine", "neck": "Neck1", "left_clavicle": "LeftShoulder",
      "left_upper_arm": "LeftArm", "left_forearm": "LeftForeArm", "left_hand": "LeftHand",
      "left_thigh": "LeftUpLeg", "left_shank": "LeftLeg", "left_foot": "LeftFoot",
      "left_toes": "LeftToeBase"}),
    ("mocap/bandai/dataset-1_bow_normal_001.bvh", "bandai", {"pelvis": "Hips", "chest": "Chest"}),
])
def test_real_files(rel, variant, expect):
    m = detect_convention(bvh_joint_names(data_file(rel)))
    assert m.variant == variant
    for seg, name in expect.items():
        assert m.mapping[seg] == name
    assert set(m.mapping) == set(CANONICAL_SEGMENTS)


def test_unknown_skeleton_names_file_and_joints():
    names = ["root", "spine_a", "spine_b", "arm_l", "arm_r", "leg_l", "leg_r"]
    with pytest.raises(InputError) as exc:
        detect_convention(names, path="/tmp/odd.bvh")
    msg = str(exc.value)
    assert "/tmp/odd.bvh" in msg and "unknown skeleton" in msg and "spine_a" in msg and "\n" not in msg


def test_forced_convention():
    assert detect_convention(LAFAN1, convention="lafan1").convention == "lafan1"
    with pytest.raises(InputError, match="convention 'bandai'"):
        detect_convention(LAFAN1, path="x.bvh", convention="bandai")
    with pytest.raises(InputError, match="unknown convention"):
        detect_convention(LAFAN1, path="x.bvh", convention="nope")


def test_every_convention_recognises_its_own_names():
    for conv in CONVENTIONS:
        mapping = convention_mapping(conv.name, conv.variant)
        m = detect_convention(list(mapping.values()))
        assert (m.convention, m.variant) == (conv.name, conv.variant), conv
        assert all(seg in m.mapping for seg in DETECTION_REQUIRED)


def test_mapping_file_yaml_and_json(tmp_path):
    names = ["root", "torso", "arm.L", "arm.R"]
    yml = tmp_path / "map.yaml"
    yml.write_text("pelvis: root\nchest: torso\nleft_upper_arm: arm.L\nright_upper_arm: ARM.R\n")
    js = tmp_path / "map.json"
    js.write_text(json.dumps({"pelvis": "root", "chest": "torso"}))
    m = resolve_skeleton(names, "clip.bvh", mapping=yml)
    assert m.convention == "mapping" and m.mapping["right_upper_arm"] == "arm.R"
    assert m.unrecognised == ()
    m = resolve_skeleton(names, "clip.bvh", mapping=js)
    assert m.mapping == {"pelvis": "root", "chest": "torso"}
    assert load_mapping_file(js) == {"pelvis": "root", "chest": "torso"}


@pytest.mark.parametrize("text, match", [
    ("pelvis: root\nbelly: torso\n", "unknown canonical segment 'belly'"),
    ("pelvis: [a, b]\nchest: torso\n", "must map to a joint name"),
    ("- pelvis\n- chest\n", "non-empty dictionary"),
    ("pelvis: root\n  chest: : torso\n", "not valid YAML"),
])
def test_bad_mapping_files(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as exc:
        load_mapping_file(path)
    assert str(path) in str(exc.value)


def test_mapping_errors():
    with pytest.raises(InputError, match="'spine' for chest, which the skeleton lacks"):
        apply_mapping(["root"], {"pelvis": "root", "chest": "spine"}, "c.bvh")
    with pytest.raises(InputError, match="required segments chest"):
        apply_mapping(["root"], {"pelvis": "root"}, "c.bvh")
    with pytest.raises(InputError, match="cannot read mapping file"):
        load_mapping_file("/nonexistent/map.yaml")
