"""retarget.fidelity: point-based posture descriptors, identical for person and robot."""

import numpy as np
import pytest

from retarget.fidelity import compare, descriptors


def points(elbow_deg=0.0, arm_forward_deg=0.0, n=5):
    """Landmarks of a standing body with the left arm raised forward and the elbow bent (degrees)."""
    a = np.radians(arm_forward_deg)
    e = np.radians(elbow_deg)
    sh = np.array([0.0, 0.2, 1.4])
    arm_dir = np.array([np.sin(a), 0.0, -np.cos(a)])
    elbow = sh + 0.3 * arm_dir
    fore_dir = np.array([np.sin(a + e), 0.0, -np.cos(a + e)])
    p = {"left_shoulder": sh, "right_shoulder": np.array([0.0, -0.2, 1.4]), "left_elbow": elbow,
         "left_wrist": elbow + 0.25 * fore_dir, "right_elbow": np.array([0.0, -0.2, 1.1]),
         "right_wrist": np.array([0.0, -0.2, 0.85]), "left_hip": np.array([0.0, 0.1, 0.9]),
         "right_hip": np.array([0.0, -0.1, 0.9]), "left_knee": np.array([0.0, 0.1, 0.5]),
         "left_ankle": np.array([0.0, 0.1, 0.1]), "right_knee": np.array([0.05, -0.1, 0.5]),
         "right_ankle": np.array([0.0, -0.1, 0.1])}
    return {k: np.tile(v, (n, 1)) for k, v in p.items()}


def test_known_angles():
    d = descriptors(points(elbow_deg=40.0, arm_forward_deg=90.0))
    assert d["left_elbow_flexion"][0] == pytest.approx(40.0)
    assert d["left_arm_elevation"][0] == pytest.approx(90.0)
    assert d["left_arm_azimuth"][0] == pytest.approx(0.0, abs=1e-9)
    assert d["trunk_inclination"][0] == pytest.approx(0.0, abs=1e-9)
    assert d["left_knee_flexion"][0] == pytest.approx(0.0, abs=1e-6)


def test_identical_points_zero_error_and_offsets_measured():
    same = compare(points(30, 60), points(30, 60))
    assert same["overall"]["mean"] == pytest.approx(0.0, abs=1e-9)
    diff = compare(points(30, 60), points(40, 60))
    assert diff["left_elbow_flexion"]["mean"] == pytest.approx(10.0)
    assert diff["arm"]["frames"] > 0


def test_translation_and_yaw_invariant():
    from scipy.spatial.transform import Rotation

    base = points(20, 45)
    rot = Rotation.from_euler("z", 70, degrees=True).as_matrix()
    moved = {k: v @ rot.T + np.array([1.0, -2.0, 0.0]) for k, v in base.items()}
    assert compare(base, moved)["overall"]["mean"] == pytest.approx(0.0, abs=1e-6)


def test_azimuth_ignored_for_hanging_arms():
    report = compare(points(0, 5), points(0, 5))
    assert report["left_arm_azimuth"]["frames"] == 0


def test_batched_joint_placements_equal_pinocchio():
    """retarget.fidelity.joint_placements is Pinocchio's forward kinematics, all frames at once."""
    import pinocchio as pin

    from ik.robot import load_robot
    from retarget.fidelity import joint_placements

    for name in ("talos", "g1"):
        robot = load_robot(name)
        model, data = robot.model, robot.model.createData()
        rng = np.random.default_rng(4)
        qs = np.tile(robot.q_standing, (40, 1))
        qs[:, :3] += rng.normal(0.0, 0.3, (40, 3))
        quat = rng.normal(size=(40, 4))
        qs[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        qs[:, robot.idx_q] = (robot.lower
                              + (robot.upper - robot.lower) * rng.uniform(size=(40, robot.n_joints)))
        ids = list(range(1, model.njoints))
        rots, trans = joint_placements(model, qs, ids)
        for k, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            for j in ids:
                assert np.abs(rots[j][k] - data.oMi[j].rotation).max() < 1e-12
                assert np.abs(trans[j][k] - data.oMi[j].translation).max() < 1e-12
