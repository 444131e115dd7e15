"""retarget.stream.session: frame-by-frame retargeting keeps the invariants and follows file conversion."""

import numpy as np
import pinocchio as pin
import pytest

import retarget
from ik.dynamics import trajectory_zmp
from retarget.stream.session import StreamingRetargeter, TrackerFrame
from stabiliser.support import signed_distance
from tests.conftest import DATA, require

CLIP = "mocap/bandai/dataset-2_wave-right-hand_normal_001.bvh"


def frames_of(motion):
    for k in range(motion.n_frames):
        yield TrackerFrame(k / motion.fps, {s: (motion.positions[k, i], motion.orientations[k, i],
                                                bool(motion.valid[k, i]))
                                            for i, s in enumerate(motion.segments)})


def run_stream(motion, robot="talos", drop=()):
    session = StreamingRetargeter(robot, fps=motion.fps)
    commands = [session.push(f) for k, f in enumerate(frames_of(motion)) if k not in drop]
    return session, [c for c in commands if c is not None]


def check_invariants(session, commands):
    robot = session.robot
    q = np.array([c.joint_positions for c in commands])
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    configs = np.array([np.concatenate([c.base_position, c.base_orientation, c.joint_positions])
                        for c in commands])
    dt = np.diff([c.time for c in commands])[:, None]   # a dropout makes one step span several frames
    v = np.array([pin.difference(robot.model, a, b)
                  for a, b in zip(configs[:-1], configs[1:], strict=True)]) / dt
    assert np.all(np.abs(v[:, 6:]) <= robot.velocity_limit)
    data = robot.model.createData()
    start = {}
    for k, qq in enumerate(configs):
        pin.framesForwardKinematics(robot.model, data, qq)
        for side, fid in robot.sole_frame_ids.items():
            if k == 0:
                start[side] = data.oMf[fid].copy()
            assert np.linalg.norm(data.oMf[fid].translation - start[side].translation) < 5e-4
    # the ZMP of each run of consecutive frames (a dropout breaks the finite differences)
    breaks = np.flatnonzero(dt[:, 0] > 1.5 / session.fps) + 1
    for run in np.split(np.arange(len(configs)), breaks):
        if len(run) >= 3:
            zmp = trajectory_zmp(robot.model, configs[run], session.fps)
            assert signed_distance(zmp[1:-1], session._tracker.polygon).min() > 0.02


@pytest.mark.parametrize("robot", ["talos", "g1"])
def test_stream_keeps_invariants_and_follows_file_conversion(robot):
    motion = retarget.load_motion(require(DATA / CLIP))
    session, commands = run_stream(motion, robot)
    assert len(commands) == motion.n_frames
    check_invariants(session, commands)
    traj = retarget.convert(motion, robot)
    arms = session.robot.joints_of(session.robot.profile.groups["arms"])
    streamed = np.array([c.joint_positions for c in commands])[:, arms]
    # the clip's last 60 frames (file conversion adds a lead-in before the clip and a lead-out after)
    end = traj.metadata["lead_in_frames"] + motion.n_frames
    diff = np.degrees(np.abs(streamed[-60:] - traj.joint_positions[end - 60:end, arms]))
    assert diff.mean() < 5.0


def test_out_of_order_and_gaps():
    motion = retarget.load_motion(require(DATA / CLIP)).slice(0, 80)
    session = StreamingRetargeter("talos", fps=motion.fps)
    frames = list(frames_of(motion))
    out = [session.push(f) for f in frames[:40]]
    assert session.push(frames[10]) is None            # late / out of order: skipped
    out += [session.push(f) for f in frames[45:]]       # a dropout of 5 frames (40-44): predicted
    assert session.stats.out_of_order == 1 and session.stats.gap_frames == 5
    check_invariants(session, [c for c in out if c is not None])


def test_missing_segments_are_predicted():
    motion = retarget.load_motion(require(DATA / CLIP)).slice(0, 60)
    session = StreamingRetargeter("talos", fps=motion.fps)
    out = []
    for k, f in enumerate(frames_of(motion)):
        if 20 <= k < 30:
            p, q, _ = f.poses["right_forearm"]
            f.poses["right_forearm"] = (p, q, False)
        out.append(session.push(f))
    assert session.stats.missing_segments == 10
    assert "right_forearm" in out[25].predicted
    check_invariants(session, out)


def test_quaternion_matrices_equal_scipy():
    from scipy.spatial.transform import Rotation

    from retarget.stream.session import _quat_matrices

    q = np.random.default_rng(1).normal(size=(50, 4))
    assert np.abs(_quat_matrices(q) - Rotation.from_quat(q).as_matrix()).max() < 1e-15


def test_scalar_frame_mapping_equals_batch_decomposition():
    """The session's one-frame mapping (scalar chains) is decompose() with continuity."""
    from scipy.spatial.transform import Rotation

    from retarget.mapping import decompose
    from retarget.stream.session import StreamingRetargeter, TrackerFrame

    rng = np.random.default_rng(2)
    session = StreamingRetargeter("talos", fps=30.0)
    segments = ({c.spec.parent_segment for c in session.chains}
                | {c.spec.child_segment for c in session.chains})
    poses = {s: (rng.normal(size=3), Rotation.random(random_state=rng).as_quat(), True) for s in segments}
    poses["pelvis"] = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), True)
    poses["chest"] = (np.array([0.0, 0.0, 0.3]), np.array([0.0, 0.0, 0.0, 1.0]), True)
    session.push(TrackerFrame(0.0, poses))
    previous = session._angles.copy()
    moved = {s: (p, (Rotation.from_quat(q) * Rotation.from_rotvec(rng.normal(0, 0.2, 3))).as_quat(), ok)
             for s, (p, q, ok) in poses.items()}
    angles, measured = session._map(TrackerFrame(1 / 30, moved))
    rot = {s: Rotation.from_quat(q).as_matrix() @ session._offsets[s] for s, (_, q, _) in moved.items()
           if s in session._offsets}
    mapped = [c for c in session.chains if c.spec.parent_segment in rot and c.spec.child_segment in rot]
    assert len(mapped) >= 10
    for chain in mapped:
        rel = rot[chain.spec.parent_segment].T @ rot[chain.spec.child_segment]
        want = decompose(rel[None], chain, previous=previous[chain.joints])[0]
        assert np.abs(angles[chain.joints] - want).max() < 1e-8
        assert measured[chain.joints].all()
