"""retarget.viz.scene / viz.skeleton / viz.meshes: what the preview draws, checked against the model
and the capture."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from retarget.errors import InputError
from tests.conftest import DATA, REPO, converted, require

WAVE = DATA / "mocap" / "bandai" / "dataset-2_wave-right-hand_normal_001.bvh"
SAMPLE = REPO / "data" / "samples" / "reach.bvh"


@pytest.fixture(scope="module")
def wave():
    """(motion, trajectory, scene) of the Bandai wave clip on TALOS, with the person."""
    from retarget.viz.scene import build_scene

    motion, traj = converted(require(WAVE), "talos")
    return motion, traj, build_scene(traj, motion=motion)


def test_robot_poses_are_forward_kinematics(wave):
    from ik.robot import load_robot
    from retarget.viz.meshes import robot_parts, visual_model

    _, traj, scene = wave
    robot = load_robot("talos")
    model, visuals = visual_model(robot.profile.urdf)
    parts, skipped = robot_parts(visuals)
    assert skipped == [] and len(parts) == len(visuals.geometryObjects) == 52  # every TALOS visual is drawn
    assert sum(p.startswith("robot/") for p in scene.objects) == len(parts)
    data = model.createData()
    qs = traj.configurations()
    for k in (0, traj.n_frames // 2, traj.n_frames - 1):
        pin.forwardKinematics(model, data, qs[k])
        for part in parts:
            expected = data.oMi[part.joint].homogeneous
            got = scene.tracks[f"robot/{model.names[part.joint]}"].matrix(k)
            np.testing.assert_allclose(got, expected, atol=1e-9)
    # joint pose x static placement (what meshcat composes) = Pinocchio's world placement of each mesh
    geometry_data = pin.GeometryData(visuals)
    k = traj.n_frames // 2
    pin.updateGeometryPlacements(model, data, visuals, geometry_data, qs[k])
    for i, obj in enumerate(visuals.geometryObjects):
        path = f"robot/{model.names[obj.parentJoint]}"
        world = scene.tracks[path].matrix(k) @ scene.placements[f"{path}/{obj.name}"]
        if type(obj.geometry).__name__ == "Cylinder":  # meshcat cylinders run along y, coal's along z
            world = world @ np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]])
        else:  # meshes carry their URDF scale (TALOS mirrors some with a -1)
            world = world @ np.diag([*(1.0 / np.asarray(obj.meshScale)), 1.0])
        np.testing.assert_allclose(world, geometry_data.oMg[i].homogeneous, atol=1e-9)


def test_markers_follow_the_trajectory(wave):
    _, traj, scene = wave
    k = traj.n_frames // 3
    np.testing.assert_allclose(scene.tracks["markers/zmp"].position[:, :2], traj.zmp)
    np.testing.assert_allclose(scene.tracks["markers/com"].position, traj.com)
    np.testing.assert_allclose(scene.tracks["markers/com_ground"].position[:, :2], traj.com[:, :2])
    # the plumb line runs from the ground to the CoM
    line = scene.tracks["markers/com_line"].matrix(k) @ scene.placements["markers/com_line/rod"]
    top = line @ np.array([0.0, 0.5, 0.0, 1.0])  # meshcat's unit cylinder spans y in [-0.5, 0.5]
    bottom = line @ np.array([0.0, -0.5, 0.0, 1.0])
    np.testing.assert_allclose(top[:3], traj.com[k], atol=1e-9)
    np.testing.assert_allclose(bottom[:3], [*traj.com[k, :2], 0.0], atol=1e-9)
    edges = [p for p in scene.objects if p.startswith("markers/support_polygon/")]
    assert len(edges) == len(traj.support_polygon)


def test_skeleton_stands_beside_the_robot_on_the_trajectory_clock(wave):
    from ik.robot import load_robot
    from retarget.viz.skeleton import frame_map, leg_length

    motion, traj, scene = wave
    sk = scene.skeleton
    lead = traj.metadata["lead_in_frames"]
    idx = frame_map(traj, motion)
    assert np.all(idx[:lead + 1] == 0) and idx[-1] == motion.n_frames - 1
    tail = traj.metadata.get("lead_out_frames", 0)
    # same rate: one capture frame per trajectory frame; the lead-out holds the last one
    np.testing.assert_array_equal(np.diff(idx[lead:len(idx) - tail]), 1)
    assert np.all(idx[len(idx) - tail:] == motion.n_frames - 1)
    robot = load_robot("talos")
    assert sk.scale == pytest.approx(robot.leg_length() / leg_length(motion))
    feet = [sk.segments.index(s) for s in ("left_foot", "right_foot")]
    np.testing.assert_allclose(sk.positions[0, feet, :2].mean(axis=0), sk.offset[:2], atol=1e-9)
    assert sk.positions[:, :, 2].min() > -0.05  # on the ground, not under it
    # scaled to the robot: head height within 25 % of the robot's top joint height
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.q_standing)
    robot_top = max(data.oMi[j].translation[2] for j in range(1, robot.model.njoints))
    head = sk.positions[0, sk.segments.index("head"), 2]
    assert 0.75 * robot_top < head < 1.25 * robot_top
    # beside it: every body point SIDE_GAP to the right of every robot joint, whatever the arms do
    from retarget.viz.scene import SIDE_GAP

    robot_y = np.concatenate([t.position[:, 1] for p, t in scene.tracks.items() if p.startswith("robot/")])
    assert sk.positions[:, :, 1].max() == pytest.approx(robot_y.min() - SIDE_GAP)
    # one bone per segment with a parent, one joint ball per segment
    assert len(sk.bones) == len(sk.segments) - 1
    assert sum(p.startswith("human/joint_") for p in scene.tracks) == len(sk.segments)


def test_camera_looks_at_the_scene_centre_from_the_front(wave):
    _, _, scene = wave
    pts = np.concatenate([t.position for p, t in scene.tracks.items() if p.startswith("robot/")]
                         + [scene.skeleton.positions[0]])
    assert np.all(scene.centre >= pts.min(axis=0) - 0.2) and np.all(scene.centre <= pts.max(axis=0) + 0.3)
    assert scene.eye[0] > 1.0 and scene.eye[2] > 0  # in front of the robot (x forward), above


def test_key_frames_thin_fast_clips_and_keep_the_last():
    from retarget.viz.scene import Scene

    keys = Scene(fps=120.0, n_frames=1001).key_frames(30.0)
    assert keys[0] == 0 and keys[-1] == 1000 and np.all(np.diff(keys)[:-1] == 4)
    assert list(Scene(fps=30.0, n_frames=5).key_frames(30.0)) == [0, 1, 2, 3, 4]


def test_a_foreign_capture_is_refused(wave):
    import retarget
    from retarget.viz.scene import build_scene

    _, traj, _ = wave
    with pytest.raises(InputError, match="not its source"):
        build_scene(traj, motion=retarget.load_motion(SAMPLE))
    with pytest.raises(InputError, match="do not match robot g1"):
        build_scene(traj, robot="g1")


WALK = DATA / "mocap" / "bandai" / "dataset-1_walk_normal_001.bvh"


def test_footsteps_lie_on_the_floor_as_sole_rectangles(wave):
    from ik.robot import load_robot
    from retarget.footsteps import rectangle_corners
    from retarget.viz.scene import FOOTSTEP_COLOURS, build_scene

    _, traj = converted(require(WALK), "talos", stabilise=False)
    scene = build_scene(traj)
    paths = [p for p in scene.objects if p.startswith("markers/footsteps/")]
    steps = traj.footsteps
    assert len(paths) == len(steps)
    soles = load_robot("talos").profile.soles
    order = np.lexsort((steps[:, 0], steps[:, 4]))
    for number, (path, i) in enumerate(zip(paths, order, strict=True), start=1):
        side = "left" if steps[i, 0] == 0 else "right"
        assert path == f"markers/footsteps/step_{number:02d}_{side}"
        box, placement = scene.objects[path], scene.placements[path]
        assert box.material.color == FOOTSTEP_COLOURS[side] and box.material.properties["depthTest"] is False
        lx, ly, lz = box.geometry.lengths
        assert lz <= 0.005  # thin and flat
        # the box's top face corners, in the world, are the footstep's sole rectangle on the floor
        top = np.array([[sx * lx / 2, sy * ly / 2, lz / 2, 1.0]
                        for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        world = (placement @ top.T).T
        rect = (*soles[side].x, *soles[side].y)
        np.testing.assert_allclose(world[:, :2], rectangle_corners(steps[i, 1:3], steps[i, 3], rect),
                                   atol=1e-9)
        np.testing.assert_allclose(world[:, 2], lz, atol=1e-12)
        assert np.all(world[:, 2] < 0.01)
    # a fixed-feet trajectory (the wave, stabilised) has no footsteps: none drawn
    _, wave_traj, wave_scene = wave
    assert wave_traj.footsteps is None
    assert not any(p.startswith("markers/footsteps") for p in wave_scene.objects)
