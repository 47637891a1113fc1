"""The support polygon: sole outlines, convex hull, signed margin and sole overlap, against
hand-made cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.control.gait import Foot
from common.control.support import (
    convex_hull,
    margin_inside,
    margins_inside,
    separation_m,
    sole_corners_m,
    support_polygon,
    zmp_in_support,
)


def test_the_hull_of_two_soles_and_the_margin_of_points() -> None:
    """Two 0.1 × 0.05 m soles side by side (y ∈ [−0.07, −0.02] and [0.02, 0.07]): the hull is
    the 0.1 × 0.14 rectangle; its centre is 0.05 m inside (the x edges), a point 1 cm beyond
    the outer y edge is −0.01, a corner 0; interior points of the soles are not corners."""
    soles = [(x, y) for x in (-0.05, 0.05) for y in (-0.07, -0.02, 0.02, 0.07)] + [
        (0.0, -0.045),
        (0.0, 0.045),
    ]
    hull = convex_hull(np.array(soles))
    assert len(hull) == 4
    assert {tuple(np.round(c, 9)) for c in hull} == {
        (-0.05, -0.07),
        (0.05, -0.07),
        (0.05, 0.07),
        (-0.05, 0.07),
    }
    assert margin_inside(hull, np.array([0.0, 0.0])) == pytest.approx(0.05)
    assert margin_inside(hull, np.array([0.0, 0.08])) == pytest.approx(-0.01)
    assert margin_inside(hull, np.array([0.05, 0.07])) == pytest.approx(0.0, abs=1e-12)


def test_margins_of_many_points_are_each_points_distance_to_its_polygons_edges(
    rng: np.random.Generator,
) -> None:
    """Random convex polygons of 3–8 corners (points on a circle, counter-clockwise) and of
    fewer than three, 400 random points each against one of them: each margin is the least
    signed distance cross(b − a, p − a) / |b − a| over the polygon's edges a → b (1e-12 m),
    −inf for fewer than three corners, and margin_inside of that point alone."""
    hulls = []
    for n in [3, 4, 5, 6, 7, 8, 0, 1, 2]:
        angles = np.sort(rng.uniform(0.0, 2 * math.pi, n))
        centre, radius = rng.uniform(-1.0, 1.0, 2), rng.uniform(0.05, 0.5)
        hulls.append(centre + radius * np.column_stack([np.cos(angles), np.sin(angles)]))
    which = rng.integers(0, len(hulls), 400)
    points = rng.uniform(-1.5, 1.5, (400, 2))
    margins = margins_inside(hulls, which, points)
    for margin, h, p in zip(margins, which, points, strict=True):
        hull = hulls[h]
        if len(hull) < 3:
            assert margin == float("-inf")
            continue
        edges = [(hull[i], hull[(i + 1) % len(hull)]) for i in range(len(hull))]
        expected = min(
            ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])) / math.dist(a, b)
            for a, b in edges
        )
        assert margin == pytest.approx(expected, abs=1e-12)
        assert margin_inside(hull, p) == margin
    assert margins_inside(hulls, np.zeros(0, dtype=int), np.zeros((0, 2))).shape == (0,)


def test_no_support_has_no_margin() -> None:
    assert margin_inside(convex_hull(np.zeros((0, 2))), np.zeros(2)) == float("-inf")


def test_sole_corners_turn_and_mirror_the_outline() -> None:
    """Left sole at yaw 0: the outline x −0.047 … 0.11, y −0.038 … 0.050 moved to the ankle;
    the right mirrors y; turned π/2 the forward edge points +y (1e-12)."""
    left = sole_corners_m(Foot.LEFT, np.array([1.0, 2.0]), 0.0)
    np.testing.assert_allclose(
        left, [(0.953, 1.962), (1.11, 1.962), (1.11, 2.05), (0.953, 2.05)], atol=1e-12
    )
    right = sole_corners_m(Foot.RIGHT, np.zeros(2), 0.0)
    np.testing.assert_allclose(right[:, 1], [-0.05, -0.05, 0.038, 0.038], atol=1e-12)
    turned = sole_corners_m(Foot.LEFT, np.zeros(2), math.pi / 2)
    np.testing.assert_allclose(turned[1], [0.038, 0.11], atol=1e-12)
    assert len(convex_hull(turned)) == 4


def test_separation_of_soles() -> None:
    """Parallel soles with ankles 0.088 m apart are 0.012 m apart (1e-12); 0.07 m apart they
    overlap by 0.006; a sole 0.3 m ahead diagonally is apart by at most its distance."""
    left = sole_corners_m(Foot.LEFT, np.array([0.0, 0.044]), 0.0)
    right = sole_corners_m(Foot.RIGHT, np.array([0.0, -0.044]), 0.0)
    assert separation_m(left, right) == pytest.approx(0.012, abs=1e-12)
    assert separation_m(right, left) == pytest.approx(0.012, abs=1e-12)
    close = sole_corners_m(Foot.LEFT, np.array([0.0, 0.026]), 0.0)
    assert separation_m(close, right) == pytest.approx(-0.006, abs=1e-12)
    ahead = sole_corners_m(Foot.LEFT, np.array([0.3, 0.3]), 0.7)
    gap = separation_m(ahead, right)
    distance = min(np.linalg.norm(p - q) for p in ahead for q in right)
    assert 0 < gap <= distance + 1e-12


def test_zmp_in_the_support_polygon_of_turned_feet() -> None:
    """Feet turned ±0.4 rad (toes out): the middle between the ankles (1 cm inside) and a point
    2 cm inside a sole's toe are in; 1 cm beyond a toe, or at x = −0.067 m behind the outer
    heels (x = −0.047·cos 0.4 − 0.05·sin 0.4 = −0.0628 m), is out; no soles, nothing is in."""
    soles = [
        (Foot.LEFT, np.array([0.0, 0.05]), 0.4),
        (Foot.RIGHT, np.array([0.0, -0.05]), -0.4),
    ]
    polygon = support_polygon(soles)
    assert zmp_in_support(np.zeros(2), polygon, margin_m=0.01)
    toe = sole_corners_m(Foot.LEFT, soles[0][1], 0.4)[1:3].mean(axis=0)
    inward = (soles[0][1] - toe) / np.linalg.norm(soles[0][1] - toe)
    assert zmp_in_support(toe + 0.02 * inward, polygon)
    assert not zmp_in_support(toe - 0.01 * inward, polygon)
    assert not zmp_in_support(np.array([-0.067, 0.0]), polygon)
    assert not zmp_in_support(np.zeros(2), support_polygon([]))
