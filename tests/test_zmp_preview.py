"""ZMP preview control: a stable closed loop, a CoM that anticipates the reference, a cart-table ZMP
that stays in the soles of a walk's contact schedule, at 200 Hz and at a capture's 30 Hz."""

from __future__ import annotations

import numpy as np
import pytest

from stabiliser.support import signed_distance, support_polygon
from stabiliser.zmp_preview import preview_com, preview_gains, zmp_reference

HALF = (0.1, 0.05)          # sole half-length, half-width, m


def walk_schedule(fps: float, steps: int = 6, single_s: float = 0.6, double_s: float = 0.2,
                  length: float = 0.3, width: float = 0.2):
    """A walk: both feet down for 1 s, then ``steps`` steps alternating from the left, then 1 s."""
    frames = []
    left, right = np.array([0.0, width / 2]), np.array([0.0, -width / 2])
    centres, contacts = [], []

    def hold(seconds, flags):
        for _ in range(int(round(seconds * fps))):
            centres.append([left.copy(), right.copy()])
            contacts.append(flags)
    hold(1.0, (True, True))
    for i in range(steps):
        swing_left = i % 2 == 0
        hold(single_s, (not swing_left, swing_left))
        if swing_left:
            left = left + [length if i == 0 else 2 * length, 0.0]
        else:
            right = right + [2 * length, 0.0]
        hold(double_s if i < steps - 1 else 1.0, (True, True))
    frames = np.array(contacts), np.array(centres)
    return frames


def polygon_of(flags, centres):
    soles = []
    for side in (0, 1):
        if flags[side]:
            cx, cy = centres[side]
            soles.append(np.array([[cx - HALF[0], cy - HALF[1]], [cx + HALF[0], cy - HALF[1]],
                                   [cx + HALF[0], cy + HALF[1]], [cx - HALF[0], cy + HALF[1]]]))
    return support_polygon(soles)


@pytest.mark.parametrize("dt", [0.005, 1.0 / 30.0])
def test_closed_loop_is_stable_and_the_preview_fades(dt):
    g = preview_gains(dt, 0.8)
    a, b, c = g.a, g.b, g.c
    at = np.zeros((4, 4))
    at[0, 0], at[0, 1:], at[1:, 1:] = 1.0, c @ a, a
    bt = np.concatenate([[c @ b], b])[:, None]
    k = np.concatenate([[g.integral], g.state])[None]
    assert np.max(np.abs(np.linalg.eigvals(at - bt @ k))) < 1.0
    assert abs(g.preview[-1]) < 0.02 * np.abs(g.preview).max()


def test_the_com_anticipates_a_step_of_the_reference():
    g = preview_gains(0.005, 0.8)
    ref = np.zeros((1200, 2))
    ref[400:, 0] = 0.1
    out = preview_com(ref, g)
    assert out.com[400, 0] > 0.04                      # half-way there when the reference steps
    assert np.abs(out.zmp[600:, 0] - 0.1).max() < 1e-3
    assert np.abs(out.com[-1] - [0.1, 0.0]).max() < 1e-3
    np.testing.assert_allclose(out.zmp, out.com - 0.8 / 9.81 * out.acceleration, atol=1e-12)


@pytest.mark.parametrize("fps", [200.0, 30.0])
def test_cart_table_zmp_stays_in_the_soles_of_a_walk(fps):
    contacts, centres = walk_schedule(fps)
    ref = zmp_reference(contacts, centres, fps)
    out = preview_com(ref, preview_gains(1.0 / fps, 0.8), com_start=centres[0].mean(axis=0))
    margins = np.array([signed_distance(out.zmp[k:k + 1], polygon_of(contacts[k], centres[k]))[0]
                        for k in range(len(ref))])
    assert margins.min() > 0.02                        # 2 cm inside the soles on the ground
    assert out.com[-1, 0] == pytest.approx(centres[-1, :, 0].mean(), abs=0.01)   # comes to rest between


def test_reference_sits_on_the_stance_sole_and_moves_across_in_double_support():
    fps = 100.0
    contacts, centres = walk_schedule(fps, steps=2)
    ref = zmp_reference(contacts, centres, fps)
    single = contacts[:, 0] ^ contacts[:, 1]
    stance = np.where(contacts[single, :1], centres[single, 0], centres[single, 1])
    np.testing.assert_allclose(ref[single], stance)
    start = int(round(1.6 * fps))                      # the double support after the first step
    ds = slice(start, start + int(round(0.2 * fps)))
    assert np.all(np.diff(ref[ds, 1]) >= -1e-12)       # from the right sole (stance) to the left (next)
    flight = zmp_reference(np.zeros((5, 2), dtype=bool), centres[:5], fps)
    np.testing.assert_allclose(flight, np.repeat(centres[:1].mean(axis=1), 5, axis=0))
