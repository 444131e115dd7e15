"""The reaching task on a real stabilised demonstration: rollouts, ZMP, effector pose, learning, output."""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
import pytest

from ik.dynamics import trajectory_zmp
from retarget.errors import OptionError
from retarget.learn.cost import CostWeights
from retarget.learn.pibb import PibbOptions
from retarget.learn.reach import (
    EFFECTORS,
    ReachingTask,
    ReachOptions,
    effector_frame,
    learn_reach,
    select_joints,
)
from stabiliser.support import signed_distance
from tests.conftest import DATA, converted, require

RAISE = DATA / "mocap/bandai/dataset-2_raise-up-right-hand_normal_001.bvh"


@pytest.fixture(scope="module")
def demo():
    _, traj = converted(require(RAISE), "talos")
    return traj


@pytest.fixture(scope="module")
def robot():
    from ik.robot import load_robot

    return load_robot("talos")


def test_joint_sets_and_effectors(robot):
    upper = select_joints(robot, "upper-body")
    assert len(upper) == 18 and "torso_1_joint" in upper and "head_2_joint" in upper
    assert not any(n.startswith("leg") for n in upper)
    assert select_joints(robot, "arms+torso") == [n for n in upper if not n.startswith("head")]
    assert (select_joints(robot, "arm_right_1_joint,arm_right_4_joint")
            == ["arm_right_1_joint", "arm_right_4_joint"])
    assert (effector_frame(robot, "right_hand") == EFFECTORS["talos"]["right_hand"]
            == "gripper_right_base_link")
    assert effector_frame(robot, "arm_right_7_link") == "arm_right_7_link"
    for bad in ("wings", "arm_right_9_joint,x"):
        with pytest.raises(OptionError):
            select_joints(robot, bad)
    with pytest.raises(OptionError):
        effector_frame(robot, "left_foot_of_nothing")


def test_rollout_zmp_and_effector_pose_match_the_project_dynamics(robot, demo):
    task = ReachingTask(robot, demo, goal_offset=[0.05, 0.05, 0.05])
    assert task.n_parameters == 378 and abs(task.fps - 100) < 0.5
    theta = task.initial_parameters()
    ev = task.evaluate(theta, terms="all")
    q, _ = task.configurations(theta)
    reference = trajectory_zmp(robot.model, q, task.fps)            # finite differences of the whole motion
    assert np.abs(reference[2:-2] - ev.zmp[0, 2:-2]).max() < 3e-3  # vs analytic DMP velocities/accelerations
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q[-1])
    np.testing.assert_allclose(ev.effector_position[0], data.oMf[task.frame_id].translation, atol=1e-12)
    # the goal is 5 cm off on each axis from where the demonstration ends
    assert ev.terms["pos"][0] == pytest.approx(np.sqrt(3) * 0.05, abs=0.01)
    assert ev.terms["ori"][0] < 0.05
    assert ev.terms["limit"][0] == 0.0
    # the weighted total is the sum of the weighted terms; a batch equals single rollouts
    w = task.weights.as_dict()
    assert ev.total[0] == pytest.approx(sum(w[k] * v[0] for k, v in ev.terms.items()))
    rng = np.random.default_rng(0)
    thetas = theta + rng.standard_normal((3, len(theta))) * np.sqrt(np.diag(task.initial_covariance()))
    batch = task.evaluate(thetas, terms="all")
    for k in range(3):
        np.testing.assert_allclose(task.evaluate(thetas[k], terms="all").total, batch.total[k])
    # the balanced lower body keeps both soles where they were
    for side, fid in robot.sole_frame_ids.items():
        placements = []
        for qk in q[::20]:
            pin.framesForwardKinematics(robot.model, data, qk)
            placements.append(data.oMf[fid].translation.copy())
        assert np.ptp(np.array(placements), axis=0).max() < 1e-4, side


def test_one_rollout_is_fast(robot, demo):
    """A 3 s motion at 100 Hz: budget 5 ms per rollout (measured best of 3 batches of 30)."""
    task = ReachingTask(robot, demo, goal_offset=[0.05, 0.0, 0.0])
    thetas = np.tile(task.initial_parameters(), (30, 1))
    task.evaluate(thetas)
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        task.evaluate(thetas)
        best = min(best, (time.perf_counter() - start) / 30)
    per_3s = best * 301 / len(task.times)                     # scaled to 3 s at 100 Hz
    # 2.4-5 ms measured; margin for a loaded machine
    assert per_3s < 0.010, f"{1e3 * per_3s:.2f} ms per rollout"


def test_learning_reduces_the_cost_and_writes_a_trajectory(robot, demo, tmp_path):
    import retarget

    options = ReachOptions(rate=50.0)
    task = ReachingTask(robot, demo, goal_offset=[0.06, 0.0, 0.0], options=options)
    cold = learn_reach(task, PibbOptions(n_updates=8, n_samples=12), seed=4, warm_start=False)
    costs = cold.history.mean_costs
    assert costs[-1] < costs[0]
    assert cold.history.mean_info[0]["position_error_mm"] == pytest.approx(60.0, abs=15.0)
    assert cold.final["position_error_mm"] < cold.history.mean_info[0]["position_error_mm"]
    # the warm start moves the goals of the effector's joints onto the goal pose first
    result = learn_reach(task, PibbOptions(n_updates=8, n_samples=12), seed=4)
    assert result.history.mean_info[0]["position_error_mm"] < 0.5
    assert result.history.mean_info[0]["orientation_error_rad"] < 0.005
    assert result.history.mean_costs[-1] < result.history.mean_costs[0]
    again = learn_reach(ReachingTask(robot, demo, goal_offset=[0.06, 0.0, 0.0], options=options),
                        PibbOptions(n_updates=8, n_samples=12), seed=4)
    np.testing.assert_array_equal(again.theta, result.theta)                  # seeded: reproducible
    traj = result.trajectory
    path = traj.save(tmp_path / "learnt.npz")
    back = retarget.load_trajectory(path)
    assert back.n_frames == len(task.times) and back.robot == "talos"
    s = back.metadata["summary"]
    assert s["zmp_inside_all_frames"] == bool(np.all(signed_distance(back.zmp, back.support_polygon) > 0))
    assert s["sole_drift_mm"] < 1e-6
    assert s["position_error_mm"] == pytest.approx(result.final["position_error_mm"], abs=0.01)
    assert back.metadata["learning"]["updates"] == 8
    dmp = result.learnt_dmp()
    np.testing.assert_array_equal(dmp.parameters(), result.theta)


def test_weights_change_what_is_learnt(robot, demo):
    base = ReachingTask(robot, demo, goal_offset=[0.05, 0.0, 0.0])
    still = ReachingTask(robot, demo, goal_offset=[0.05, 0.0, 0.0],
                         options=ReachOptions(weights=CostWeights(stab=0, pos=0, ori=0, acc=1, limit=0)))
    theta = base.initial_parameters()
    assert set(still.evaluate(theta).terms) == {"acc"}
    assert set(base.evaluate(theta).terms) == {"stab", "pos", "ori", "limit"}
    with pytest.raises(OptionError):
        ReachingTask(robot, demo, goal_position=[0, 0, 1], goal_offset=[0, 0, 0.1])
    with pytest.raises(OptionError):
        ReachingTask(robot, demo, options=ReachOptions(lower_body="floating"))


def test_warm_start_reaches_inside_the_limits_and_rebalances(robot, demo):
    """Hand 10 cm higher: moving only the goals runs the raise through a joint limit; the warm start
    also shapes the weights, keeps the torso still and re-balances the legs for the new motion."""
    task = ReachingTask(robot, demo, goal_offset=[0.0, 0.0, 0.10])
    first = task.initial_parameters()
    goals_only = task.adapted_parameters(limits=False)
    assert task.evaluate(goals_only, terms="all").terms["limit"][0] > 0.05
    held_before = task.configurations(first)[0][:, :7].copy()
    theta = task.warm_start()
    ev = task.evaluate(theta, terms="all")
    assert ev.terms["pos"][0] < 2e-4 and ev.terms["ori"][0] < 2e-3
    assert ev.terms["limit"][0] < 1e-2                                     # the goals alone: > 0.05
    assert ev.zmp_margin[0] > 0.03
    change = np.abs(theta - first)[task.dmp.goal_mask()]
    torso = [task.joint_names.index(n) for n in ("torso_1_joint", "torso_2_joint")]
    assert change[torso].max() < change.max()                              # the arm does the reaching
    # the base now balances the warm-started motion, not the demonstration's reproduction
    assert np.abs(task.configurations(theta)[0][:, :7] - held_before).max() > 1e-4
