"""retarget.stepping: planted feet vs stepping, on the real clips."""

import pytest

import retarget
from retarget.stepping import foot_motion
from tests.conftest import DATA, require

PLANTED = ["mocap/bandai/dataset-2_raise-up-right-hand_normal_001.bvh",
           "mocap/bandai/dataset-1_bow_normal_001.bvh",
           "mocap/bandai/dataset-2_wave-right-hand_normal_001.bvh", "trackers/kinect_v2/Ges01_wavehand.csv"]
STEPPING = ["mocap/bandai/dataset-2_walk_normal_001.bvh", "mocap/bandai/dataset-1_kick_normal_001.bvh",
            "mocap/cmu/bvh11_131_01.bvh", "mocap/cmu/bvh11_131_03.bvh", "mocap/cmu/fairmotion_01_01.bvh"]


@pytest.mark.parametrize("clip", PLANTED)
def test_planted(clip):
    feet = foot_motion(retarget.load_motion(require(DATA / clip)))
    assert not feet.stepping and feet.max_displacement < 0.05


@pytest.mark.parametrize("clip", STEPPING)
def test_stepping(clip):
    assert foot_motion(retarget.load_motion(require(DATA / clip))).stepping
