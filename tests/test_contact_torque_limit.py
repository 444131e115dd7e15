"""ik.contact_torque_limit: the loaded joints' torque rows on [v, z] and their realised excess."""

import numpy as np
import pinocchio as pin
import pytest

from ik.balance_options import BalanceOptions
from ik.balance_parameters import balance_parameters, sole_polygon
from ik.balance_step import PythonBalanceStep
from ik.contact_wrenches import splitter_for
from ik.joint_friction import friction_torque
from ik.robot import load_robot
from ik.tasks import Configuration
from stabiliser.zmp import linearised_wrench


@pytest.fixture(scope="module", params=["talos", "g1"])
def setup(request):
    robot = load_robot(request.param)
    start = Configuration(robot.model, robot.q_standing)
    params = balance_parameters(robot, 30.0, start, sole_polygon(robot, robot.q_standing), BalanceOptions())
    step = PythonBalanceStep(robot.model, params, robot.q_standing, np.eye(3))
    return robot, params, step.contact_limit


def _motion(robot, seed):
    rng = np.random.default_rng(seed)
    nv = robot.model.nv
    v_prev, v = 0.3 * rng.standard_normal(nv), 0.3 * rng.standard_normal(nv)
    return v_prev, v


def test_the_legs_are_the_loaded_joints_and_their_limits_carry_the_margin(setup):
    robot, params, limit = setup
    assert limit is not None and len(limit.joints) == 12
    loaded = {robot.joint_names[i] for i, v in enumerate(robot.idx_v) if v in set(limit.joints.tolist())}
    assert all(("leg" in n) or ("hip" in n) or ("knee" in n) or ("ankle" in n) for n in loaded), loaded
    assert np.all(limit.limits > 0) and limit.extra_variables == 12


def test_rows_are_the_cones_and_the_motor_torques_of_the_split_they_name(setup):
    """At the linearisation point the rows reproduce, for any internal wrench z, the sole wrenches
    w = B^+ tau_b + N z (which produce the base rows exactly) and the loaded joints' motor torques
    tau_c = [M a + h]_c + friction - J_c^T w of the exact inverse dynamics."""
    robot, params, limit = setup
    model, data = robot.model, robot.model.createData()
    q = robot.q_standing
    dt = 1.0 / params.fps
    v_prev, v = _motion(robot, 1)
    joints = np.concatenate([np.arange(6), limit.joints])
    lin = linearised_wrench(model, data, q, v_prev, dt, v, joints)
    soles = limit.jacobians(model, model.createData(), q)
    rows = limit.compute_constraint(soles, lin.torque_slope, lin.torque_constant, np.zeros(model.nv),
                                    v_prev, v)
    z = np.random.default_rng(2).standard_normal(limit.extra_variables) * 50.0
    x = np.concatenate([v, z])
    v_c, acc = 0.5 * (v_prev + v), (v - v_prev) / dt
    tau = pin.rnea(model, model.createData(), q, v_c, acc)
    w = soles.particular @ tau[:6] + soles.null @ z
    assert np.allclose(soles.stacked[:6] @ w, tau[:6], atol=1e-6 * np.abs(tau[:6]).max())
    m, c = len(limit.cone_rows), len(limit.joints)
    assert np.allclose(rows.G[:m] @ x - rows.h[:m], limit.cone_rows @ w, atol=1e-6 * np.abs(w).max())
    motor = (tau + friction_torque(v_c, params.joint_damping, params.joint_friction, params.friction_speed))
    loaded = motor[limit.joints] - soles.stacked[limit.joints] @ w
    got = rows.G[m:m + c] @ x + (limit.limits - rows.h[m:m + c])
    assert np.allclose(got, loaded, atol=1e-6 * max(np.abs(loaded).max(), 1.0))
    assert np.allclose(rows.G[m + c:], -rows.G[m:m + c])


def test_the_excess_is_judged_with_the_trajectory_files_split(setup):
    robot, params, limit = setup
    model = robot.model
    q = robot.q_standing
    v_prev, v = _motion(robot, 3)
    v, a = 0.5 * (v_prev + v), np.zeros(model.nv)
    split = splitter_for(robot).split(q, v, a)
    tau = pin.rnea(model, model.createData(), q, v, a)
    fric = friction_torque(v, params.joint_damping, params.joint_friction, params.friction_speed)
    soles = limit.jacobians(model, model.createData(), q)
    excess = limit.excess(soles, tau, tau + fric)
    motor = split.torques + fric[robot.idx_v]
    pos = {int(j): i for i, j in enumerate(robot.idx_v)}
    expected = max(abs(motor[pos[int(j)]]) / lim
                   for j, lim in zip(limit.joints, limit.limits, strict=True)) - 1
    assert excess == pytest.approx(expected, abs=1e-6)


def test_the_legs_rows_can_be_left_out_and_the_live_stream_does():
    from retarget.stream.session import StreamingRetargeter

    robot = load_robot("g1")
    start = Configuration(robot.model, robot.q_standing)
    polygon = sole_polygon(robot, robot.q_standing)
    off = balance_parameters(robot, 30.0, start, polygon, BalanceOptions(leg_torque_limits=False))
    assert len(off.contact_joints) == 0 and len(off.torque_joints) > 0
    step = PythonBalanceStep(robot.model, off, robot.q_standing, np.eye(3))
    assert step.contact_limit is None
    live = StreamingRetargeter(robot)
    assert len(live._tracker.parameters.contact_joints) == 0
