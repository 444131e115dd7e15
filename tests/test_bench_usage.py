"""retarget.bench.usage: the library call and the whole process, timed beside the kinematic floor."""

import numpy as np

from ik.robot import load_robot
from retarget.bench.usage import kinematic_floor, library_call, robot_arguments, whole_process
from tests.conftest import ICUB_PROFILE, REPO

SAMPLE = REPO / "data" / "samples" / "reach.bvh"


def test_library_call_counts_clip_frames_and_measures_the_floor_on_the_result():
    call = library_call(SAMPLE, "g1", repeat=2)
    assert call["output_frames"] == call["clip_frames"] + 45       # 1 s lead-in and 0.5 s held end, 30 Hz
    assert call["fps"] == call["clip_frames"] / call["seconds"]
    assert call["seconds"] <= call["first_seconds"]
    assert call["ratio_to_floor"] == call["seconds"] / call["floor_seconds"]


def test_the_floor_grows_with_the_frames():
    robot = load_robot("g1")
    q = np.tile(robot.q_standing, (50, 1))
    assert kinematic_floor(robot, q[:0]) < kinematic_floor(robot, q)


def test_robot_arguments():
    assert robot_arguments("talos") == ["--robot", "talos"]
    icub = load_robot(profile=ICUB_PROFILE)
    args = robot_arguments(icub)
    assert args[0] == "--profile" and args[2] == "--urdf" and args[3].endswith("icub.urdf")


def test_whole_process_runs_the_command():
    out = whole_process(SAMPLE, "g1", repeat=1, floor_seconds=0.01)
    assert out["seconds"] > 0 and out["import_seconds"] > 0
    assert out["ratio_to_floor"] == out["seconds"] / 0.01
