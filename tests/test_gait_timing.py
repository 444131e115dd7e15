"""Timing the robot can follow: double supports lengthened by sharing the deficit between the two
swings, a jump on both feet turned into two steps, a hop on one foot joined, every change reported."""

from __future__ import annotations

import numpy as np

from retarget.gait_timing import TimingLimits, adapt_timing, schedule_contacts

FPS = 30.0


def table(*stances):
    """Footstep rows (side, x, y, yaw, first, last) from (side, first, last)."""
    return np.array([[side, 0.1 * i, 0.0, 0.0, first, last] for i, (side, first, last) in enumerate(stances)],
                    dtype=float)


def double_support_before_liftoffs(contacts):
    """Frames both soles stand before each lift-off (a stance that ends before the timeline does)."""
    out = []
    for k in range(1, len(contacts)):
        for side in (0, 1):
            if contacts[k - 1, side] and not contacts[k, side]:
                run = 0
                while k - 1 - run >= 0 and contacts[k - 1 - run].all():
                    run += 1
                out.append(run)
    return out


def test_a_short_double_support_is_shared_between_the_two_swings():
    # the right foot lands at 30 and the left lifts after 31: 2 frames of double support
    steps = table((0, 0, 31), (1, 0, 15), (1, 30, 90), (0, 50, 90))
    adapted = adapt_timing(steps, 91, FPS, TimingLimits(double_support=0.2, min_swing=0.3))
    need = 6
    assert double_support_before_liftoffs(schedule_contacts(adapted.footsteps, 91)) == [16, need]
    (change,) = adapted.changes
    assert change.kind == "lengthened double support" and change.side == 0 and change.frame == 32
    assert change.delayed_liftoff + change.advanced_touchdown == need - 2
    assert change.delayed_liftoff == 2 and change.advanced_touchdown == 2 and change.missing == 0
    assert "left lift-off 0.067 s later" in change.describe(FPS)
    assert adapted.footsteps[2, 4] == 28 and adapted.footsteps[0, 5] == 33
    np.testing.assert_array_equal(adapted.rows, [0, 1, 2, 3])


def test_swings_keep_their_minimum_and_what_is_left_is_reported():
    # no double support, swings of 11 and 12 frames and a short last stance: they can give up 2 and 3
    # (0.3 s minimum), the left's next stance cannot take its swing later
    steps = table((0, 0, 19), (1, 0, 8), (1, 20, 40), (0, 32, 40))
    adapted = adapt_timing(steps, 41, FPS, TimingLimits(double_support=0.3, min_swing=0.3))
    (change,) = adapted.changes
    assert change.kind == "unresolved double support"
    assert (change.delayed_liftoff, change.advanced_touchdown, change.missing) == (3, 2, 4)
    contacts = schedule_contacts(adapted.footsteps, 41)
    for side in (0, 1):
        assert (~contacts[:, side]).sum() == 9                # both swings kept their 0.3 s
    assert double_support_before_liftoffs(contacts) == [9, 5]
    assert "double support still 0.133 s short" in change.describe(FPS)


def test_a_jump_on_both_feet_becomes_two_steps_with_a_sole_always_down():
    # both feet lift after 29 and land at 45: a flight of 15 frames
    steps = table((0, 0, 29), (1, 0, 29), (0, 45, 120), (1, 45, 120))
    adapted = adapt_timing(steps, 121, FPS, TimingLimits(double_support=0.2, min_swing=0.3))
    contacts = schedule_contacts(adapted.footsteps, 121)
    assert contacts.any(axis=1).all()                        # no flight left
    assert all(d >= 6 for d in double_support_before_liftoffs(contacts))
    assert len(adapted.footsteps) == 4 and not any(c.missing for c in adapted.changes)
    for side in (0, 1):                                      # each foot still steps once, swings >= 9
        gaps = np.flatnonzero(~contacts[:, side])
        assert len(gaps) >= 9 and np.all(np.diff(gaps) == 1)


def test_a_hop_on_one_foot_is_joined_and_reported():
    # the right foot is in the air from 20 to 100; the left hops (lifts after 40, lands at 55)
    steps = table((0, 0, 40), (1, 0, 19), (0, 55, 120), (1, 101, 120))
    adapted = adapt_timing(steps, 121, FPS, TimingLimits(double_support=0.2, min_swing=0.3))
    kinds = [c.kind for c in adapted.changes]
    assert kinds[0] == "joined hop"
    assert "stays down through a hop" in adapted.changes[0].describe(FPS)
    contacts = schedule_contacts(adapted.footsteps, 121)
    assert contacts[:, 0].all() and contacts.any(axis=1).all()
    np.testing.assert_array_equal(adapted.rows, [0, 1, 3])


def test_a_schedule_the_robot_can_follow_is_not_changed():
    steps = table((0, 0, 40), (1, 0, 20), (1, 33, 90), (0, 55, 90))
    adapted = adapt_timing(steps, 91, FPS)
    np.testing.assert_array_equal(adapted.footsteps, steps)
    assert adapted.changes == []
