"""Kinematic stepping on every real stepping clip (``stabilise=False``): the robot steps when the
person steps, the stance soles stay put and flat on the floor, the limits hold, the arms are imitated
as with the feet held, and the trajectory file carries contacts and footsteps."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import retarget
from ik.robot import load_robot
from retarget.conversion.kinematic_stepping import NO_CONTACT_MESSAGE, step_limits
from retarget.footsteps import FOOTSTEP_COLUMNS, rectangle_corners, rectangles_overlap
from retarget.motion import HumanMotion
from retarget.trajectory import load_trajectory
from tests.conftest import DATA, require

#: The real clips in which the person steps (issue 14's corpus).
STEPPING_CLIPS = (
    "mocap/bandai/dataset-1_walk_normal_001.bvh",
    "mocap/bandai/dataset-2_walk_normal_001.bvh",
    "mocap/bandai/dataset-1_walk-left_normal_001.bvh",
    "mocap/bandai/dataset-1_walk-back_normal_001.bvh",
    "mocap/bandai/dataset-2_walk-turn-right_normal_001.bvh",
    "mocap/bandai/dataset-1_kick_normal_001.bvh",
    "mocap/cmu/bvh11_131_01.bvh",
)
ROBOTS = ("talos", "g1")

_cache: dict = {}


def stepping(clip: str, robot: str, **options):
    key = (clip, robot, tuple(sorted(options.items())))
    if key not in _cache:
        motion = retarget.load_motion(require(DATA / clip))
        _cache[key] = retarget.convert(motion, robot, stabilise=False, **options)
    return _cache[key]


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("clip", STEPPING_CLIPS)
def test_robot_steps_as_the_person_steps(clip, robot):
    traj = stepping(clip, robot)
    fig = traj.metadata["summary"]["stepping_figures"]
    for side in ("left", "right"):
        assert abs(fig["steps_robot"][side] - fig["steps_person"][side]) <= 1, fig
    assert sum(fig["steps_person"].values()) >= 2
    assert 0.5 <= fig["base_travel_ratio"] <= 1.5, fig
    assert fig["contact_f1"] >= 0.9, fig


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("clip", STEPPING_CLIPS)
def test_stance_soles_fixed_flat_and_above_the_floor(clip, robot):
    traj = stepping(clip, robot)
    rob = load_robot(robot)
    fig = traj.metadata["summary"]["stepping_figures"]
    assert fig["stance_slip_mm"] <= 0.5, fig
    assert fig["sole_penetration_mm"] >= -1.0, fig
    # independently of the summary: every stance sole's corners on z = 0 and still for the stance
    model, data = rob.model, rob.model.createData()
    corners = [rob.profile.soles[side].corners() for side in rob.sole_frame_ids]
    world = np.empty((traj.n_frames, 2, 4, 3))
    for k, q in enumerate(traj.configurations()):
        pin.framesForwardKinematics(model, data, q)
        for i, f in enumerate(rob.sole_frame_ids.values()):
            m = data.oMf[f]
            world[k, i] = corners[i] @ m.rotation.T + m.translation
    assert world[..., 2].min() >= -1e-3
    stance = traj.contacts
    for i in range(2):
        held = stance[1:, i] & stance[:-1, i]
        moved = np.linalg.norm(world[1:, i] - world[:-1, i], axis=-1).max(axis=-1)
        assert moved[held].max(initial=0.0) <= 5e-4
        assert np.abs(world[stance[:, i], i, :, 2]).max() <= 5e-4


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("clip", STEPPING_CLIPS)
def test_limits_hold_and_arms_as_with_the_feet_held(clip, robot):
    traj = stepping(clip, robot)
    summary = traj.metadata["summary"]
    assert summary["position_limit_violations"] == 0
    assert summary["velocity_limit_violations"] == 0
    held = stepping(clip, robot, stepping="off").metadata["summary"]
    assert abs(summary["fidelity"]["arm"]["mean"] - held["fidelity"]["arm"]["mean"]) <= 1.0


@pytest.mark.parametrize("robot", ROBOTS)
def test_footsteps_keep_apart_and_are_in_the_file(robot, tmp_path):
    traj = stepping(STEPPING_CLIPS[0], robot)
    rob = load_robot(robot)
    limits = step_limits(rob)
    steps = traj.footsteps
    assert steps.shape[1] == len(FOOTSTEP_COLUMNS)
    # every footstep against the other foot's footsteps it shares frames with
    for a in steps:
        for b in steps[(steps[:, 0] != a[0]) & (steps[:, 4] <= a[5]) & (steps[:, 5] >= a[4])]:
            ra = rectangle_corners(a[1:3], a[3], limits.sole)
            rb = rectangle_corners(b[1:3], b[3], limits.sole)
            assert not rectangles_overlap(ra, rb)
    path = traj.save(tmp_path / "walk.npz")
    back = load_trajectory(path)
    np.testing.assert_array_equal(back.contacts, traj.contacts)
    np.testing.assert_array_equal(back.human_contacts, traj.human_contacts)
    np.testing.assert_allclose(back.footsteps, traj.footsteps)
    csv = load_trajectory(traj.save(tmp_path / "walk.csv"))
    np.testing.assert_array_equal(csv.contacts, traj.contacts)


def test_streamed_file_conversion_equals_the_in_memory_one(tmp_path):
    clip = require(DATA / STEPPING_CLIPS[3])
    out = tmp_path / "back.npz"
    retarget.convert_file(clip, out, "talos", stabilise=False)
    streamed = load_trajectory(out)
    memory = stepping(STEPPING_CLIPS[3], "talos")
    np.testing.assert_allclose(streamed.joint_positions, memory.joint_positions, atol=1e-9)
    np.testing.assert_array_equal(streamed.contacts, memory.contacts)
    np.testing.assert_allclose(streamed.footsteps, memory.footsteps, atol=1e-9)


def test_fixed_feet_clip_converts_as_before():
    clip = "mocap/bandai/dataset-2_wave-right-hand_normal_001.bvh"
    auto, off = stepping(clip, "talos"), stepping(clip, "talos", stepping="off")
    np.testing.assert_array_equal(auto.configurations(), off.configurations())
    assert auto.footsteps is None and auto.contacts.all()


def test_stepping_clip_with_the_balance_stage_still_holds_the_feet():
    motion = retarget.load_motion(require(DATA / STEPPING_CLIPS[3]))
    traj = retarget.convert(motion, "talos")
    assert traj.footsteps is None and traj.contacts.all()
    assert "stepping detected" in " ".join(traj.metadata["summary"]["warnings"])


def test_feet_never_on_the_ground_fall_back_to_held_feet():
    motion = retarget.load_motion(require(DATA / STEPPING_CLIPS[3]))
    lifted = motion.positions.copy()
    lifted[..., 2] += 0.5 + 0.3 * np.sin(np.arange(motion.n_frames) / 5.0)[:, None]   # in the air
    floating = HumanMotion(motion.fps, list(motion.segments), lifted, motion.orientations, motion.valid,
                           motion.source, dict(motion.info))
    traj = retarget.convert(floating, "talos", stabilise=False)
    assert traj.footsteps is None
    assert NO_CONTACT_MESSAGE in traj.metadata["summary"]["warnings"]
