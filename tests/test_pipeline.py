"""retarget.pipeline on every real clip of ../shared/data, TALOS and G1: the invariants, every frame.

* soles: on z = 0 within 1 mm at the start; drift at most 0.5 mm and 0.05 degrees;
* zero joint position or velocity limit violations (URDF limits);
* multibody ZMP inside the support polygon, at least 20 mm from its boundary;
* every joint's motor torque (the file's torques plus the joint's friction) within its limit;
* upper-body clips: kinematic (``stabilise=False``) mean arm fidelity <= 10 degrees with zero limit
  violations, and the balanced result within 3 degrees of it.
"""

import numpy as np
import pinocchio as pin
import pytest

from ik.joint_friction import FRICTION_SPEED, joint_friction
from ik.robot import load_robot
from ik.torque_limits import torque_limits
from retarget.conversion import STEPPING_MESSAGE, convert, map_motion
from retarget.errors import OptionError
from stabiliser.support import signed_distance
from tests.conftest import DATA, UPPER_BODY_CLIPS, converted, real_clips

CLIPS = real_clips()
ROBOTS = ("talos", "g1")
pytestmark = pytest.mark.skipif(not CLIPS, reason=f"test data not found: {DATA}")


def _ids(paths):
    return [p.name for p in paths]


@pytest.mark.corpus
@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("clip", CLIPS, ids=_ids(CLIPS))
def test_balanced_invariants_every_frame(clip, robot):
    _, traj = converted(clip, robot)
    rob = load_robot(robot)
    model, data = rob.model, rob.model.createData()
    qs = traj.configurations()
    pin.framesForwardKinematics(model, data, qs[0])
    start = {s: data.oMf[f].copy() for s, f in rob.sole_frame_ids.items()}
    for s, placement in start.items():
        corners = rob.profile.soles[s].corners() @ placement.rotation.T + placement.translation
        assert np.abs(corners[:, 2]).max() <= 1e-3
    for q in qs:
        pin.framesForwardKinematics(model, data, q)
        for s, f in rob.sole_frame_ids.items():
            err = pin.log6(start[s].actInv(data.oMf[f])).vector
            assert np.linalg.norm(start[s].translation - data.oMf[f].translation) <= 0.5e-3
            assert np.degrees(np.linalg.norm(err[3:])) <= 0.05
    q_j = traj.joint_positions
    assert np.all(q_j >= rob.lower) and np.all(q_j <= rob.upper)
    assert np.all(np.abs(traj.joint_velocities) <= rob.velocity_limit)
    margin = signed_distance(traj.zmp, traj.support_polygon)
    assert margin.min() >= 0.020, f"ZMP margin {margin.min() * 1e3:.1f} mm at frame {margin.argmin()}"
    s = traj.metadata["summary"]
    assert s["position_limit_violations"] == 0 and s["velocity_limit_violations"] == 0
    assert s["zmp_inside_all_frames"]
    _assert_torques_within_limits(rob, traj)


def _assert_torques_within_limits(rob, traj):
    """Every joint's motor torque, every frame: the file's joint torques (rigid body, with the soles'
    split) plus the URDF's damping and dry friction at the file's joint velocities, within the limit."""
    damping, friction = joint_friction(rob.model)
    v = traj.joint_velocities
    motor = (traj.joint_torques + damping[rob.idx_v] * v
             + friction[rob.idx_v] * np.tanh(v / FRICTION_SPEED))
    use = np.abs(motor) / torque_limits(rob)
    k, j = np.unravel_index(np.argmax(use), use.shape)
    assert use[k, j] <= 1.0, f"{rob.joint_names[j]} asks {use[k, j]:.2f}x its torque limit at frame {k}"


UPPER = [DATA / c for c in UPPER_BODY_CLIPS if (DATA / c).exists()]


@pytest.mark.corpus
@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("clip", UPPER, ids=_ids(UPPER))
def test_upper_body_fidelity(clip, robot):
    _, kin = converted(clip, robot, stabilise=False)
    _, bal = converted(clip, robot)
    k, b = kin.metadata["summary"], bal.metadata["summary"]
    assert k["position_limit_violations"] == 0 and k["velocity_limit_violations"] == 0
    assert k["fidelity"]["arm"]["mean"] <= 10.0
    assert b["fidelity"]["arm"]["mean"] <= k["fidelity"]["arm"]["mean"] + 3.0
    # the stabiliser's effect is visible: the summary of the kinematic result reports its ZMP too
    assert "zmp_margin_min_mm" in k


@pytest.mark.corpus
@pytest.mark.parametrize("name", ["dataset-2_walk_normal_001.bvh", "dataset-1_kick_normal_001.bvh"])
def test_stepping_is_reported(name):
    clip = next((c for c in CLIPS if c.name == name), None)
    if clip is None:
        pytest.skip(f"test data not found: {name}")
    _, traj = converted(clip, "talos")
    assert STEPPING_MESSAGE in traj.metadata["summary"]["warnings"]


def test_missing_segments_hold_the_chain():
    import retarget

    clip = next((c for c in CLIPS if c.suffix == ".bvh"), None)
    motion = retarget.load_motion(clip)
    keep = [i for i, s in enumerate(motion.segments) if s not in ("left_hand", "head")]
    from retarget.motion import HumanMotion

    cut = HumanMotion(motion.fps, tuple(motion.segments[i] for i in keep), motion.positions[:, keep],
                      motion.orientations[:, keep], motion.valid[:, keep], motion.source)
    robot = load_robot("talos")
    targets = map_motion(cut, robot)
    assert "left_wrist" in targets.held and "neck" in targets.held
    assert any("left_wrist" in w for w in targets.warnings)
    wrist = robot.joints_of(["arm_left_5_joint", "arm_left_6_joint", "arm_left_7_joint"])
    assert np.allclose(targets.angles[:, wrist], robot.joint_positions(robot.q_standing)[wrist])


def test_impossible_options():
    import retarget

    motion = retarget.load_motion(CLIPS[0])
    with pytest.raises(OptionError):
        convert(motion, "talos", solver="magic")
    with pytest.raises(OptionError):
        convert(motion, "talos", lead_in=-1.0)
    with pytest.raises(OptionError):
        convert(motion, "talos", velocity_factor=3.0)
    with pytest.raises(OptionError):
        convert(motion, "talos", no_such_option=1)


def test_output_fps_resamples_the_capture():
    import retarget
    from retarget.motion import resample

    clip = next((c for c in CLIPS if c.name == "dataset-2_raise-up-right-hand_normal_001.bvh"), None)
    if clip is None:
        pytest.skip(f"test data not found: {clip}")
    motion = retarget.load_motion(clip)
    fast = resample(motion, 120.0)
    assert fast.fps == 120.0 and abs(fast.duration - motion.duration) < 1.0 / 120.0
    assert np.allclose(fast.positions[::4], motion.positions[: len(fast.positions[::4])], atol=1e-9)
    traj = convert(motion, "talos", output_fps=120.0)
    s = traj.metadata["summary"]
    assert traj.fps == 120.0 and s["zmp_margin_min_mm"] >= 20.0 and s["sole_drift_mm"] <= 0.5
    assert s["position_limit_violations"] == 0 and s["velocity_limit_violations"] == 0
    with pytest.raises(OptionError):
        convert(motion, "talos", output_fps=0.0)


@pytest.mark.parametrize("stabilise", [True, False])
def test_chunked_conversion_equals_whole_clip(stabilise):
    """Chunks of 97 frames (mapping, smoothing lookahead, limiter, balance, evaluation) change nothing."""
    from retarget import load_motion
    from tests.conftest import require

    clip = require(DATA / "mocap/bandai/dataset-2_wave-right-hand_normal_001.bvh")
    motion = load_motion(clip)
    robot = load_robot("talos")
    whole = convert(motion, robot, chunk_frames=10**9, stabilise=stabilise)
    parts = convert(motion, robot, chunk_frames=97, stabilise=stabilise)
    # the chunked smoother equals the whole-clip one to ~1e-12 (from frame 41 on); the balance loop
    # (sequential QP with discrete choices) carries such differences to about 1e-8 (6e-9 before the
    # legs' torque rows, 1.1e-8 with them)
    for name in ("base_position", "base_orientation", "joint_positions", "com", "support_polygon"):
        assert np.abs(getattr(whole, name) - getattr(parts, name)).max() < 3e-8, name
    assert np.abs(whole.joint_velocities - parts.joint_velocities).max() < 1e-7
    assert np.abs(whole.zmp - parts.zmp).max() < 1e-7
    sw, sp = whole.metadata["summary"], parts.metadata["summary"]
    for key in ("zmp_margin_min_mm", "sole_drift_mm", "zmp_centre_distance_max_mm"):
        assert sp[key] == pytest.approx(sw[key], rel=1e-6, abs=1e-9)
    assert sp["fidelity"]["overall"]["mean"] == pytest.approx(sw["fidelity"]["overall"]["mean"], rel=1e-9)
    assert sp["limiter_frames"] == sw["limiter_frames"] and sp["frames"] == sw["frames"]
