"""Footstep planning on a synthetic walk with known footprints: one footstep per stance, scaled
steps, the lateral separation and no overlap kept, smooth flat swings that land at rest."""

from __future__ import annotations

import numpy as np
import pytest

from retarget.contacts import ContactPhases
from retarget.footsteps import (
    FOOTSTEP_COLUMNS,
    StepLimits,
    plan_footsteps,
    rectangle_corners,
    rectangles_overlap,
    swing_profile,
)

FPS = 30.0
SOLE = (-0.1, 0.1, -0.06, 0.06)
LIMITS = StepLimits(reach=0.7, separation=0.14, clearance=0.04, sole=SOLE)


def walk(n_steps: int = 6, step: float = 0.3, width: float = 0.2, cross: float = 0.0):
    """A person stepping forward ``step`` m per step, feet ``width`` apart (``cross``: the feet land
    that much towards the other side); 12 frames of stance per foot overlap by 3, 9 of swing."""
    period = 12
    n = period * (n_steps + 2)
    heel = np.zeros((n, 2, 3))
    stance = np.ones((n, 2), dtype=bool)
    pos = {0: 0.0, 1: 0.0}
    for i in range(n_steps):
        side = i % 2
        lift, land = 6 + i * period, 6 + i * period + 9
        start, end = pos[side], (i + 1) * step
        t = np.clip((np.arange(n) - lift) / (land - lift), 0, 1)
        x = start + (end - start) * t
        heel[:, side, 0] = np.where(np.arange(n) >= lift, x, heel[:, side, 0])
        heel[lift + 1:land, side, 2] = 0.1 * np.sin(np.pi * t[lift + 1:land])
        stance[lift + 1:land, side] = False
        pos[side] = end
    crossed = cross * ((np.arange(n) > 40) & (np.arange(n) < 70))       # one left step crosses over
    heel[:, 0, 1], heel[:, 1, 1] = width / 2 - crossed, -width / 2
    for side in (0, 1):                       # keep each foot where it landed after its last swing
        last = np.flatnonzero(~stance[:, side])
        if len(last):
            heel[last[-1] + 1:, side, 0] = pos[side]
    toe = heel.copy()
    toe[..., 0] += 0.2
    valid = np.ones((n, 2, 2), dtype=bool)
    pelvis = np.column_stack([heel[:, :, 0].mean(axis=1), np.zeros(n), np.full(n, 0.9)])
    return ContactPhases(FPS, stance, 0.0), heel, toe, valid, pelvis


def plan(scale: float = 0.8, **walk_args):
    phases, heel, toe, valid, pelvis = walk(**walk_args)
    soles = np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]])
    return phases, plan_footsteps(phases, heel, toe, valid, pelvis, scale, soles, np.zeros(2),
                                  np.array([0.0, 0.0, 0.8]), LIMITS)


def test_one_footstep_per_stance_scaled():
    phases, result = plan()
    steps = result.footsteps
    assert steps.shape == (sum(len(phases.intervals(s)) for s in (0, 1)), len(FOOTSTEP_COLUMNS))
    assert result.contacts.tolist() == phases.stance.tolist()
    # consecutive footsteps of alternate feet: 0.3 m of the person's -> 0.24 m of the robot's
    order = steps[np.argsort(steps[:, 4], kind="stable")]
    moves = np.diff(order[2:, 1])
    np.testing.assert_allclose(moves, 0.8 * 0.3, atol=1e-9)
    np.testing.assert_allclose(np.abs(order[:, 2]), 0.1, atol=1e-9)


def test_stance_sole_fixed_and_swing_smooth_flat_and_clear():
    phases, result = plan()
    pos, stance = result.positions, result.contacts
    for side in (0, 1):
        for first, last in phases.intervals(side):
            block = pos[first:last + 1, side]
            np.testing.assert_allclose(block, np.repeat(block[:1], len(block), axis=0), atol=1e-12)
            assert np.all(block[:, 2] == 0.0)
    assert pos[..., 2].min() >= 0.0
    swing_peak = pos[..., 2][~stance]
    assert swing_peak.max() >= LIMITS.clearance
    # the sole leaves and lands at rest: the first and last steps of every swing are small
    for side in (0, 1):
        spans = phases.intervals(side)
        for (_, lift), (land, _) in zip(spans[:-1], spans[1:], strict=True):
            moves = np.linalg.norm(np.diff(pos[lift:land + 1, side], axis=0), axis=1)
            assert moves[0] < 0.25 * moves.max() and moves[-1] < 0.25 * moves.max()


def test_swing_profile_starts_and_ends_at_rest():
    tau = np.linspace(0, 1, 2001)
    blend, bump = swing_profile(tau)
    assert blend[0] == 0 and blend[-1] == pytest.approx(1.0) and bump[0] == bump[-1] == 0
    assert bump.max() == pytest.approx(1.0)
    for curve in (blend, bump):
        v = np.gradient(curve, tau)
        a = np.gradient(v, tau)
        assert abs(v[0]) < 1e-3 and abs(v[-1]) < 1e-3
        assert abs(a[1]) < 0.02 * np.abs(a).max() and abs(a[-2]) < 0.02 * np.abs(a).max()
    assert np.all(blend[tau < 0.15] == 0.0)            # the sole lifts before it moves


def test_crossing_feet_keep_the_separation_and_do_not_overlap():
    _, result = plan(cross=0.25)
    steps = result.footsteps
    assert result.adjusted > 0
    for a in steps:
        for b in steps[(steps[:, 0] != a[0]) & (steps[:, 4] <= a[5]) & (steps[:, 5] >= a[4])]:
            assert not rectangles_overlap(rectangle_corners(a[1:3], a[3], SOLE),
                                          rectangle_corners(b[1:3], b[3], SOLE))
            left, right = (a, b) if a[0] == 0 else (b, a)
            lateral = (np.array([[np.cos(right[3]), np.sin(right[3])], [-np.sin(right[3]), np.cos(right[3])]])
                       @ (left[1:3] - right[1:3]))[1]
            assert lateral >= LIMITS.separation - 1e-9


def test_rectangles_overlap():
    a = rectangle_corners(np.zeros(2), 0.0, SOLE)
    assert rectangles_overlap(a, rectangle_corners(np.array([0.15, 0.0]), 0.3, SOLE))
    assert not rectangles_overlap(a, rectangle_corners(np.array([0.0, 0.13]), 0.0, SOLE))
    assert not rectangles_overlap(a, rectangle_corners(np.array([0.3, 0.0]), np.pi / 2, SOLE))
