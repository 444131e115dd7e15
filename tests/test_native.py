"""ik.native: the compiled balance step is built, and it is the Python reference step, frame for frame."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import ik.native
from ik.balance import BalanceOptions, BalanceTracker, track
from ik.balance_parameters import FIELD_NAMES, BalanceParameters
from ik.balance_step import TrackedFrames
from ik.dynamics import TrajectoryDynamics, trajectory_dynamics
from ik.native.balance_step import compiled_parameters
from ik.robot import load_robot
from stabiliser.errors import OptionError
from tests.conftest import DATA, converted, require

needs_native = pytest.mark.skipif(ik.native.balance_module() is None,
                                  reason="compiled balance step unavailable: "
                                         f"{ik.native.unavailable_reason()}")


def test_built_where_a_compiler_exists():
    if shutil.which("c++") is None and shutil.which("g++") is None:
        pytest.skip("no C++ compiler on this machine: the Python engine is used")
    assert ik.native.balance_module() is not None, ik.native.unavailable_reason()


def _targets(clip: str, robot_name: str, frames: int):
    """Real imitation targets: a converted clip's joint trajectory (limits respected), its rates and
    base orientations."""
    from scipy.spatial.transform import Rotation

    _, traj = converted(require(DATA / clip), robot_name)
    sl = slice(0, frames)
    rots = Rotation.from_quat(traj.base_orientation[sl]).as_matrix()
    return traj.joint_positions[sl], traj.joint_velocities[sl], traj.fps, rots


@needs_native
@pytest.mark.parametrize(("clip", "robot_name", "speed"), [
    ("mocap/cmu/bvh11_131_01.bvh", "talos", 1.5),
    ("mocap/bandai/dataset-1_kick_normal_001.bvh", "g1", 1.0),
    ("trackers/kinect_v2/Ges05_demopoint.csv", "talos", 1.5),
])
@pytest.mark.parametrize("solver", ["qp", "pinv"])
def test_native_step_equals_python_on_real_clips(clip, robot_name, speed, solver):
    robot = load_robot(robot_name)
    q, qd, fps, rots = _targets(clip, robot_name, 500)
    # played faster than captured, so the ZMP and friction constraints are active on many frames
    fps = speed * fps
    qd = qd * speed
    out = {}
    for engine in ("python", "native"):
        out[engine] = track(robot, q, qd, fps, base_orientations=rots,
                            options=BalanceOptions(solver=solver, engine=engine))
    py, nat = out["python"], out["native"]
    assert np.abs(py.configurations - nat.configurations).max() < 1e-7
    assert np.abs(py.zmp_reference - nat.zmp_reference).max() < 1e-7
    assert np.abs(py.com - nat.com).max() < 1e-7
    assert (py.relaxed_frames, py.margin_shortfalls) == (nat.relaxed_frames, nat.margin_shortfalls)


@needs_native
@pytest.mark.parametrize(("robot_name", "frames"), [("talos", 140), ("g1", 300)])
def test_native_step_equals_python_where_the_legs_torque_rows_are_active(robot_name, frames):
    """With 45 % of the torque the legs' rows (soles' wrenches as QP variables) are needed on many
    frames: both engines take the same steps there too. (TALOS stops at 140 frames: from frame 145
    on, a difference at the last bit between the engines grows, as it does between two Python runs
    one of which starts 1e-12 rad away: docs/dynamic_feasibility.md.)"""
    robot = load_robot(robot_name)
    q, qd, fps, rots = _targets("mocap/cmu/bvh11_131_01.bvh", robot_name, frames)
    out = {engine: track(robot, q, 1.5 * qd, 1.5 * fps, base_orientations=rots,
                         options=BalanceOptions(engine=engine, torque_margin=0.45))
           for engine in ("python", "native")}
    py, nat = out["python"], out["native"]
    assert py.loaded_frames >= 25 and py.loaded_frames == nat.loaded_frames
    assert np.abs(py.configurations - nat.configurations).max() < 1e-9
    assert (py.relaxed_frames, py.margin_shortfalls) == (nat.relaxed_frames, nat.margin_shortfalls)


@needs_native
def test_tracker_state_is_shared_by_step_and_run():
    robot = load_robot("talos")
    n = 60
    q = np.tile(robot.joint_positions(robot.q_standing), (n, 1))
    q[:, robot.joints_of(robot.profile.groups["arms"])] += np.linspace(0, 0.5, n)[:, None]
    qd = np.gradient(q, axis=0) * 50.0
    a = BalanceTracker(robot, 50.0, robot.q_standing, BalanceOptions(engine="native"))
    b = BalanceTracker(robot, 50.0, robot.q_standing, BalanceOptions(engine="python"))
    assert (a.engine, b.engine) == ("native", "python")
    qs = a.run(q[:30], qd[:30]).configurations
    for k in range(29):
        b.step(q[k], qd[k + 1])
    assert np.allclose(qs[-1], b.q, atol=1e-9) and np.allclose(a.com, b.com, atol=1e-9)
    assert np.allclose(a.zmp_ref, b.zmp_ref, atol=1e-9)
    assert len(a.history) == len(b.history) == 3
    assert np.allclose(np.array(a.history), np.array(b.history), atol=1e-9)


def test_engine_option_checked(monkeypatch):
    robot = load_robot("g1")
    with pytest.raises(OptionError, match="unknown balance engine"):
        BalanceTracker(robot, 30.0, robot.q_standing, BalanceOptions(engine="gpu"))
    monkeypatch.setattr(ik.native, "balance_module", lambda: None)
    monkeypatch.setattr(ik.native, "unavailable_reason", lambda: "not built")
    with pytest.raises(OptionError, match="native.*not built"):
        BalanceTracker(robot, 30.0, robot.q_standing, BalanceOptions(engine="native"))
    assert BalanceTracker(robot, 30.0, robot.q_standing, BalanceOptions()).engine == "python"


@needs_native
def test_trajectory_dynamics_native_equals_python():
    robot = load_robot("talos")
    n = 200
    qs = np.tile(robot.q_standing, (n, 1))
    t = np.linspace(0, 4, n)
    qs[:, robot.idx_q] += 0.2 * np.sin(3 * t)[:, None]
    qs[:, 0] += 0.05 * np.sin(t)
    py = trajectory_dynamics(robot.model, qs, 50.0, engine="python")
    nat = trajectory_dynamics(robot.model, qs, 50.0, engine="native")
    for a, b in zip(py, nat, strict=True):
        assert a.shape == b.shape and np.abs(a - b).max() < 1e-9


@needs_native
def test_compiled_parameters_are_the_dataclass_fields():
    """One declaration of the parameters: the C++ struct exposes exactly the dataclass's fields, in order."""
    module = ik.native.balance_module()
    assert tuple(module.BalanceParameters.field_names) == FIELD_NAMES
    exposed = {name for name, value in vars(module.BalanceParameters).items() if isinstance(value, property)}
    assert exposed == set(FIELD_NAMES)
    # every field crosses the boundary unchanged
    robot = load_robot("g1")
    params = BalanceTracker(robot, 30.0, robot.q_standing, BalanceOptions(load_share=0.2)).parameters
    assert isinstance(params, BalanceParameters)
    compiled = compiled_parameters(module, params)
    for name in FIELD_NAMES:
        assert np.array_equal(np.asarray(getattr(compiled, name)), np.asarray(getattr(params, name))), name


@needs_native
@pytest.mark.parametrize("engine", ["python", "native"])
def test_results_are_named(engine):
    robot = load_robot("talos")
    q = np.tile(robot.joint_positions(robot.q_standing), (5, 1))
    tracker = BalanceTracker(robot, 50.0, robot.q_standing, BalanceOptions(engine=engine))
    frames = tracker.run(q, np.zeros_like(q))
    assert isinstance(frames, TrackedFrames)
    assert frames.configurations.shape == (5, robot.model.nq) and frames.com.shape == (5, 3)
    assert frames.zmp_reference.shape == (5, 2)
    dyn = trajectory_dynamics(robot.model, frames.configurations, 50.0, engine=engine)
    assert isinstance(dyn, TrajectoryDynamics) and dyn.zmp.shape == (5, 2) and dyn.com.shape == (5, 3)
