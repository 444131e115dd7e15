"""ik.balance: balanced tracking of a synthetic arm motion, feet fixed, both solvers."""

import numpy as np
import pinocchio as pin
import pytest

from ik.balance import BalanceOptions, BalanceTracker, track
from ik.dynamics import trajectory_zmp
from ik.robot import load_robot
from stabiliser.errors import OptionError
from stabiliser.support import signed_distance


def arm_motion(robot, n=150, fps=30.0):
    q = np.tile(robot.joint_positions(robot.q_standing), (n, 1))
    t = np.arange(n) / fps
    ramp = np.clip(t / 2.0, 0.0, 1.0)
    arms = robot.joints_of(robot.profile.groups["arms"])
    rng = np.random.default_rng(0)
    amplitude = rng.uniform(-0.6, 0.6, len(arms))
    q[:, arms] += ramp[:, None] * amplitude * np.sin(2 * np.pi * 0.5 * t)[:, None]
    q = np.clip(q, robot.lower + 0.02, robot.upper - 0.02)
    qd = np.zeros_like(q)
    qd[1:] = np.diff(q, axis=0) * fps
    return q, qd, fps


@pytest.mark.parametrize("name", ["talos", "g1"])
@pytest.mark.parametrize("solver", ["qp", "pinv"])
def test_feet_fixed_zmp_inside_limits_held(name, solver):
    robot = load_robot(name)
    q, qd, fps = arm_motion(robot)
    res = track(robot, q, qd, fps, options=BalanceOptions(solver=solver))
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, res.configurations[0])
    start = {s: data.oMf[f].copy() for s, f in robot.sole_frame_ids.items()}
    for qq in res.configurations:
        pin.framesForwardKinematics(model, data, qq)
        for s, f in robot.sole_frame_ids.items():
            err = pin.log6(start[s].actInv(data.oMf[f])).vector
            assert np.linalg.norm(err[:3]) < 5e-4 and np.degrees(np.linalg.norm(err[3:])) < 0.05
    zmp = trajectory_zmp(model, res.configurations, fps)
    assert signed_distance(zmp, res.support_polygon).min() > 0.02
    joints = robot.joint_positions(res.configurations)
    assert np.all(joints >= robot.lower - 1e-9) and np.all(joints <= robot.upper + 1e-9)
    assert np.all(np.abs(res.velocities[:, robot.idx_v]) <= robot.velocity_limit + 1e-9)
    # imitation in the null space: the arms follow their targets
    arms = robot.joints_of(robot.profile.groups["arms"])
    assert np.abs(joints[:, arms] - q[:, arms]).mean() < 0.03


def test_twist_bound_from_the_profile_or_the_options():
    talos, g1 = load_robot("talos"), load_robot("g1")
    tracker = BalanceTracker(talos, 30.0, talos.q_standing)
    cone = len(tracker.parameters.friction_rows)                  # the soles' contact wrench cone
    assert len(tracker.parameters.twist_rows) == cone + 6          # profile: 0.01 m, on top of the cone
    assert len(BalanceTracker(g1, 30.0, g1.q_standing).parameters.twist_rows) == 0         # profile: none
    off = BalanceTracker(talos, 30.0, talos.q_standing, BalanceOptions(twist_radius=None))
    assert len(off.parameters.twist_rows) == 0
    wide = BalanceTracker(g1, 30.0, g1.q_standing, BalanceOptions(twist_radius=0.02))
    rows = wide.parameters.twist_rows[-6:]
    assert len(wide.parameters.twist_rows) == len(wide.parameters.friction_rows) + 6
    # the twist rows bound the vertical moment with the small lever: 0.7 x 0.02 x f_z
    assert rows[4, 2] == pytest.approx(-0.7 * 0.02)
    total = BalanceTracker(talos, 30.0, talos.q_standing, BalanceOptions(friction_model="total"))
    assert len(total.parameters.twist_rows) == 6
    with pytest.raises(OptionError, match="twist radius"):
        BalanceTracker(talos, 30.0, talos.q_standing, BalanceOptions(twist_radius="wide"))
    with pytest.raises(OptionError, match="twist radius"):
        BalanceTracker(talos, 30.0, talos.q_standing, BalanceOptions(twist_radius=-0.01))
