"""stabiliser.support: convex hull of the soles, polygon centre, signed distance."""

import numpy as np
import pytest

from stabiliser.support import convex_hull, polygon_centre, signed_distance, support_polygon


def rect(cx, cy, hx, hy):
    return np.array([[cx - hx, cy - hy, 0], [cx + hx, cy - hy, 0],
                     [cx + hx, cy + hy, 0], [cx - hx, cy + hy, 0]])


def test_two_feet_side_by_side():
    poly = support_polygon([rect(0.0, 0.1, 0.1, 0.05), rect(0.0, -0.1, 0.1, 0.05)])
    assert len(poly) == 4
    assert np.allclose(sorted(poly[:, 0]), [-0.1, -0.1, 0.1, 0.1])
    assert np.allclose(polygon_centre(poly), [0.0, 0.0], atol=1e-6)


def test_staggered_feet_centre_is_furthest_from_boundary():
    poly = support_polygon([rect(0.1, 0.1, 0.1, 0.05), rect(-0.1, -0.1, 0.1, 0.05)])
    c = polygon_centre(poly)
    best = signed_distance(c[None], poly)[0]
    rng = np.random.default_rng(0)
    samples = rng.uniform(-0.25, 0.25, (2000, 2))
    assert best >= signed_distance(samples, poly).max() - 1e-6


def test_signed_distance():
    poly = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]))
    assert len(poly) == 4
    d = signed_distance(np.array([[0.5, 0.5], [0.1, 0.5], [1.5, 0.5], [2.0, 2.0]]), poly)
    assert d == pytest.approx([0.5, 0.1, -0.5, -np.sqrt(2)])


def test_hull_is_counter_clockwise():
    poly = convex_hull(np.random.default_rng(1).normal(size=(50, 2)))
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert area > 0
