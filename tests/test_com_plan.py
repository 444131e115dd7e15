"""The CoM plan of a stepping conversion: with the adapted timing, the cart-table ZMP stays inside the
active support with the robot's margins on every real stepping clip, both robots, the person's
steps kept and no flight left; with the person's own timing it does not on every clip."""

from __future__ import annotations

import numpy as np
import pytest

from ik.robot import load_robot
from retarget.conversion.com_plan import plan_com, sole_schedule, support_margins
from retarget.conversion.kinematic_stepping import motion_plan
from retarget.gait_timing import TimingLimits
from stabiliser.support import signed_distance
from tests.conftest import DATA, require

STEPPING = tuple(f"mocap/bandai/dataset-{c}_normal_001.bvh" for c in (
    "1_walk", "2_walk", "1_walk-left", "1_walk-back", "2_walk-turn-right", "1_kick")) + tuple(
    f"mocap/cmu/{c}.bvh" for c in ("bvh11_131_01", "bvh11_131_03", "fairmotion_01_01"))
_ROBOTS: dict = {}


def robot(name):
    if name not in _ROBOTS:
        _ROBOTS[name] = load_robot(name)
    return _ROBOTS[name]


def steps(contacts, a, b):
    rising = contacts[1:] & ~contacts[:-1]
    return [int(rising[a - 1:b - 1, side].sum()) for side in (0, 1)]


def test_margins_follow_the_sole_width():
    assert support_margins(robot("talos")) == pytest.approx((0.02, 0.02))
    assert support_margins(robot("g1")) == pytest.approx((0.01, 0.02))


@pytest.mark.corpus
@pytest.mark.parametrize("name", ["talos", "g1"])
@pytest.mark.parametrize("clip", STEPPING)
def test_adapted_plan_keeps_the_zmp_inside_the_active_support(clip, name):
    import retarget

    motion = retarget.load_motion(require(DATA / clip))
    rob = robot(name)
    plan = motion_plan(rob, motion, TimingLimits())
    com = plan_com(rob, plan, motion.fps)
    count = com.contacts.sum(axis=1)
    assert (count > 0).all()                                    # flights became double support or steps
    assert np.all(com.margin >= com.required - 1e-4)
    a = int(round(motion.fps))
    b = a + len(plan.phases.stance)
    person, robot_steps = steps(plan.human_contacts, a, b), steps(plan.contacts, a, b)
    assert all(abs(p - r) <= 1 for p, r in zip(person, robot_steps, strict=True))
    assert not any(c.missing for c in plan.plan.timing)
    # the robot can come to rest at the end (its capture point inside the last support), the ZMP is
    # the cart-table one of the planned CoM
    capture = com.com[-1] + com.velocity[-1] / np.sqrt(9.81 / com.com_height)
    assert signed_distance(capture[None], com.polygons[-1])[0] > 0.0
    np.testing.assert_allclose(com.zmp, com.com - com.com_height / 9.81 * com.acceleration, atol=1e-9)


def test_the_persons_own_timing_leaves_the_soles():
    import retarget

    motion = retarget.load_motion(require(DATA / "mocap/cmu/bvh11_131_01.bvh"))
    plan = motion_plan(robot("g1"), motion)
    com = plan_com(robot("g1"), plan, motion.fps)
    assert np.nanmin(com.margin) < 0.0                          # no double support at 6.8 s
    polygons, corners, centres = sole_schedule(robot("g1"), plan)
    k = int(np.flatnonzero(plan.contacts[:, 0] & ~plan.contacts[:, 1])[0])
    assert signed_distance(centres[k, 0][None], polygons[k])[0] == pytest.approx(0.025, abs=1e-9)
