"""The support polygon: NAO's sole outlines placed in the robot frame, their convex hull, how far
a point lies inside it, and whether two soles overlap.

Frames: a sole's outline is given in its ankle frame (nao.SOLE_X, nao.SOLE_Y_LEFT, the right
foot mirrored in y); `sole_corners_m` turns it by the foot's yaw and puts it at the ankle (x, y)
in the robot frame, x forward, y left.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from common.control.gait import Foot, GaitPlan, PhaseKind
from common.control.lipm import Array
from common.robot import nao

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
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float).reshape(-1, 2).tolist())))
    if len(pts) < 3:
        return np.array(pts).reshape(-1, 2)
    lower, upper = _half_hull(pts), _half_hull(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def margin_inside(hull: Array, point: Array) -> float:
    """Signed distance (m) from a point to a counter-clockwise convex polygon's edges: > 0
    inside (the distance to the nearest edge), < 0 outside (the most violated edge's line);
    −inf for a polygon of fewer than three corners (nothing supports)."""
    return float(margins_inside([hull], np.zeros(1, dtype=int), np.asarray(point)[None])[0])


def margins_inside(
    hulls: Sequence[Array], which: npt.NDArray[np.integer[Any]], points: Array
) -> Array:
    """(n,) margin_inside of n points (n, 2) at once, point i against `hulls[which[i]]`."""
    corners, counts = _padded(hulls)
    if not len(points):
        return np.zeros(0)
    slot = np.arange(corners.shape[1])
    valid = (slot[None, :] < counts[:, None]) & (counts[:, None] >= 3)  # (h, m) real edges
    after = np.where(slot[None, :] + 1 < counts[:, None], slot[None, :] + 1, 0)
    edges = np.take_along_axis(corners, after[..., None], axis=1) - corners
    edges[~valid] = (1.0, 0.0)  # padding and lone points: a unit edge, masked below
    normals = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)
    normals /= np.linalg.norm(edges, axis=-1)[..., None]
    which = np.asarray(which)
    distances = np.sum((np.asarray(points)[:, None, :] - corners[which]) * normals[which], axis=-1)
    margins = np.where(valid[which], distances, np.inf).min(axis=1)
    return np.where(counts[which] >= 3, margins, -np.inf)


def _padded(hulls: Sequence[Array]) -> tuple[Array, npt.NDArray[np.integer[Any]]]:
    """(h, m, 2) the polygons' corners, each padded with zeros to the longest's m, and (h,)
    how many each has."""
    counts = np.array([len(hull) for hull in hulls], dtype=int)
    corners = np.zeros((len(hulls), max(1, int(counts.max(initial=0))), 2))
    for i, hull in enumerate(hulls):
        corners[i, : counts[i]] = hull
    return corners, counts


def sole_outline_m(foot: Foot) -> tuple[tuple[float, float], tuple[float, float]]:
    """(x range, y range) m of a sole in its ankle frame; the right foot mirrors the left's y."""
    y_low, y_high = nao.SOLE_Y_LEFT
    return nao.SOLE_X, ((y_low, y_high) if foot is Foot.LEFT else (-y_high, -y_low))


def sole_corners_m(foot: Foot, ankle_xy_m: Array, yaw_rad: float) -> Array:
    """(4, 2) a sole's corners in the robot frame, counter-clockwise, for its ankle at
    `ankle_xy_m` and the foot turned `yaw_rad`."""
    return soles_corners_m(foot, np.asarray(ankle_xy_m)[None, :], np.array([yaw_rad]))[0]


def soles_corners_m(foot: Foot, ankles_xy_m: Array, yaws_rad: Array) -> Array:
    """(n, 4, 2) the corners of one foot's sole at n ankle positions (n, 2) and yaws (n,)."""
    (x0, x1), (y0, y1) = sole_outline_m(foot)
    local = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
    c, s = np.cos(yaws_rad)[:, None], np.sin(yaws_rad)[:, None]
    x = c * local[:, 0] - s * local[:, 1]
    y = s * local[:, 0] + c * local[:, 1]
    return np.stack([x, y], axis=-1) + np.asarray(ankles_xy_m)[:, None, :]


def separation_m(a: Array, b: Array) -> float:
    """The widest gap (m) between two convex polygons (corners in order) along any edge normal
    of either (separating axes): > 0 when they are apart (at most their distance), ≤ 0 when
    they overlap or touch."""
    return float(separations_m(a[None], b[None])[0])


def separations_m(a: Array, b: Array) -> Array:
    """separation_m of n pairs of polygons at once: a (n, m, 2) and b (n, k, 2) or (k, 2)."""
    b = np.broadcast_to(b, a.shape[:1] + b.shape[-2:])
    after_a, after_b = (
        np.arange(1, a.shape[1] + 1) % a.shape[1],
        np.arange(1, b.shape[1] + 1) % b.shape[1],
    )
    edges = np.concatenate([a[:, after_a] - a, b[:, after_b] - b], axis=1)
    normals = np.stack([edges[..., 1], -edges[..., 0]], axis=-1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    pa, pb = a @ normals.transpose(0, 2, 1), b @ normals.transpose(0, 2, 1)
    gaps = np.maximum(pb.min(axis=1) - pa.max(axis=1), pa.min(axis=1) - pb.max(axis=1))
    return np.asarray(gaps.max(axis=1))


def support_polygon(soles: list[tuple[Foot, Array, float]]) -> Array:
    """The convex hull (m, 2) of the soles on the ground, each (foot, ankle (x, y) m, yaw rad)."""
    corners = [sole_corners_m(foot, ankle, yaw) for foot, ankle, yaw in soles]
    return convex_hull(np.concatenate(corners) if corners else np.zeros((0, 2)))


def zmp_in_support(zmp_m: Array, polygon: Array, margin_m: float = 0.0) -> bool:
    """Whether a ZMP point lies in the support polygon, at least `margin_m` inside its edges."""
    return margin_inside(polygon, zmp_m) >= margin_m


def soles_down_at(gait: GaitPlan, t_s: float) -> list[tuple[Foot, Array, float]]:
    """The soles a walk has on the ground at t (the support foot alone in single support),
    each (foot, ankle (x, y) m, yaw rad)."""
    phase = gait.phase_at(t_s)
    feet, yaws = gait.feet_at(t_s), gait.feet_yaw_at(t_s)
    down = [phase.support] if phase.kind is PhaseKind.SINGLE else list(Foot)
    return [(foot, feet[foot][:2], yaws[foot]) for foot in down if foot is not None]
