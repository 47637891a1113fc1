"""The support polygon of the soles on the ground, and how far a point lies inside it."""

from __future__ import annotations

import numpy as np

from common.control.lipm import Array

Point = tuple[float, float]


def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _half_hull(points: list[Point]) -> list[Point]:
    """One chain of Andrew's monotone chain: the points that turn left, in the given order."""
    chain: list[Point] = []
    for p in points:
        while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
            chain.pop()
        chain.append(p)
    return chain


def convex_hull(points: Array) -> Array:
    """(m, 2) the hull's corners, counter-clockwise (Andrew's monotone chain); fewer than
    three distinct points come back as they are."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points)})
    if len(pts) < 3:
        return np.array(pts).reshape(-1, 2)
    lower, upper = _half_hull(pts), _half_hull(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def margin_inside(hull: Array, point: Array) -> float:
    """Signed distance (m) from a point to a counter-clockwise convex polygon's edges: > 0
    inside (the distance to the nearest edge), < 0 outside (the most violated edge's line);
    −inf for a polygon of fewer than three corners (nothing supports)."""
    if len(hull) < 3:
        return float("-inf")
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.column_stack([-edges[:, 1], edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]
    return float(np.min(np.sum((np.asarray(point) - hull) * normals, axis=1)))
