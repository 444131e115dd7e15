"""retarget.calibration: anatomical frames from a reference posture; rest maps to the robot reference."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ik.robot import load_robot
from retarget.calibration import anatomical_rotations, find_tpose_frame, reference_frames, resolve_reference
from retarget.conversion import map_motion
from retarget.errors import InputError
from retarget.motion import HumanMotion
from tests.conftest import DATA, require

# a person standing in the neutral posture, z up, facing +x (proximal joint positions, m)
STANDING = {
    "pelvis": (0.0, 0.0, 0.95), "chest": (0.0, 0.0, 1.20), "neck": (0.0, 0.0, 1.45), "head": (0.0, 0.0, 1.55),
    "left_clavicle": (0.0, 0.03, 1.40), "left_upper_arm": (0.0, 0.18, 1.40),
    "left_forearm": (0.0, 0.18, 1.11), "left_hand": (0.0, 0.18, 0.86),
    "right_clavicle": (0.0, -0.03, 1.40), "right_upper_arm": (0.0, -0.18, 1.40),
    "right_forearm": (0.0, -0.18, 1.11), "right_hand": (0.0, -0.18, 0.86),
    "left_thigh": (0.0, 0.09, 0.90), "left_shank": (0.0, 0.09, 0.48), "left_foot": (0.0, 0.09, 0.07),
    "left_toes": (0.13, 0.09, 0.02), "right_thigh": (0.0, -0.09, 0.90), "right_shank": (0.0, -0.09, 0.48),
    "right_foot": (0.0, -0.09, 0.07), "right_toes": (0.13, -0.09, 0.02),
}


def standing_motion(n=3, seed=0) -> HumanMotion:
    """Neutral standing clip whose source segment frames are arbitrary constant rotations."""
    segs = tuple(STANDING)
    pos = np.tile(np.array([STANDING[s] for s in segs]), (n, 1, 1))
    rng = np.random.default_rng(seed)
    quat = np.tile(Rotation.random(len(segs), random_state=rng).as_quat(), (n, 1, 1))
    return HumanMotion(30.0, segs, pos, quat, np.ones((n, len(segs)), bool), "standing")


def test_neutral_frames_are_world_aligned():
    frames = reference_frames({s: np.array(p) for s, p in STANDING.items()})
    for seg, frame in frames.items():
        assert np.allclose(frame, np.eye(3), atol=1e-9), seg


def test_offsets_remove_source_frame_conventions():
    a = anatomical_rotations(standing_motion(seed=1))
    b = anatomical_rotations(standing_motion(seed=2))
    for seg in a:
        assert np.allclose(a[seg], b[seg], atol=1e-9)


@pytest.mark.parametrize("robot_name", ["talos", "g1"])
def test_rest_posture_maps_to_robot_reference(robot_name):
    """A person standing with arms down maps to the robot standing with arms down."""
    robot = load_robot(robot_name)
    targets = map_motion(standing_motion(), robot)
    neutral = robot.joint_positions(robot.q_neutral)
    standing = robot.joint_positions(robot.q_standing)
    for group in ("arms", "torso", "head"):
        idx = robot.joints_of(robot.profile.groups.get(group, []))
        assert np.allclose(targets.angles[:, idx], neutral[idx], atol=1e-6), group
    legs = robot.joints_of(robot.profile.groups["legs"])
    assert np.allclose(targets.angles[:, legs], standing[legs], atol=1e-9)


@pytest.mark.parametrize("robot_name", ["talos", "g1"])
def test_arm_raised_forward_maps_to_shoulder_flexion(robot_name):
    robot = load_robot(robot_name)
    motion = standing_motion(n=2)
    # frame 1: the right arm points forward, horizontally, elbow straight
    i_f, i_h = motion.index("right_forearm"), motion.index("right_hand")
    shoulder = motion.positions[1, motion.index("right_upper_arm")]
    motion.positions[1, i_f] = shoulder + [0.29, 0, 0]
    motion.positions[1, i_h] = shoulder + [0.54, 0, 0]
    q = Rotation.from_quat(motion.orientations[1, [motion.index("right_upper_arm"), i_f, i_h]])
    flex = Rotation.from_euler("y", -90, degrees=True)
    motion.orientations[1, [motion.index("right_upper_arm"), i_f, i_h]] = (flex * q).as_quat()
    targets = map_motion(motion, robot, calibration=0)
    from retarget import fidelity
    configs = np.array([robot.configuration(a) for a in targets.angles])
    d = fidelity.descriptors(fidelity.robot_landmarks(robot, configs))
    # the robot's own link offsets (TALOS: the upper arm leans 4 degrees forward at neutral) stay
    assert d["right_arm_elevation"][1] == pytest.approx(90.0, abs=7.0)
    assert abs(d["right_arm_azimuth"][1]) < 10.0


def test_tpose_frame_found_in_cmu_clip():
    import retarget

    motion = retarget.load_motion(require(DATA / "mocap/cmu/fairmotion_01_01.bvh"))
    assert find_tpose_frame(motion) == 0
    assert resolve_reference(motion, "tpose") == 0


def test_bad_reference_options():
    motion = standing_motion()
    with pytest.raises(InputError, match="outside the clip"):
        resolve_reference(motion, 99)
    with pytest.raises(InputError, match="no T-pose"):
        resolve_reference(motion, "tpose")
    with pytest.raises(InputError):
        resolve_reference(motion, "sideways")
