"""Monocular ranging as the paper's experiment does it (section 4.2): a detection's pixel → its
ray in the stance frame → where the ray meets the plane of the handles, parallel to the floor at
their known height → the handle's (x, y). The target is the midpoint of the line between the
robot's two handles (the pair at its end of the stretcher), with the stretcher's axis; the two
may be seen in one frame or in two (the head turned to each).

The camera sits only ≈ 0.1 m above the handles, so at 1 m a ray meets their plane at ≈ 6°: a
pixel's error in the image's vertical is ≈ 10× larger in range. Perspective moves a grip's
silhouette centre off its centre's projection (its near end looks bigger) by pixels near the
robot: `stretcher_target` takes that out with the grip's known shape (GripShape), from the
first estimate of where the grips are.

Stance frame: common/perception/viewpoint.py. Lengths in m, angles in rad.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from common.control.lipm import Array
from common.perception.colour import hull_centroid
from common.perception.detection import Detection
from common.perception.grip import (
    GRIP_HALF_LENGTH_M,
    GRIP_RADIUS_M,
    POLE_OVERHANG_M,
    POLE_RADIUS_M,
)
from common.robot.camera import Intrinsics

MIN_DESCENT = 1e-3  # a ray that falls less than this per metre never meets the plane usefully


def pixel_ray(
    pixel_px: Sequence[float] | Array, intrinsics: Intrinsics, optical_in_stance: Array
) -> tuple[Array, Array]:
    """The ray through a pixel: its origin (the camera) and unit direction in the stance frame."""
    direction = optical_in_stance[:3, :3] @ intrinsics.rays(np.asarray(pixel_px, dtype=float))
    return optical_in_stance[:3, 3].copy(), direction


def ray_meets_height(origin_m: Array, direction: Array, height_m: float) -> Array | None:
    """Where a ray meets the horizontal plane z = height_m, or None when it runs away from it
    (or along it)."""
    drop = origin_m[2] - height_m
    if direction[2] * drop >= 0 or abs(direction[2]) < MIN_DESCENT:
        return None
    return origin_m + direction * (-drop / direction[2])


def handle_xy_m(
    pixel_px: Sequence[float] | Array,
    intrinsics: Intrinsics,
    optical_in_stance: Array,
    handle_height_m: float,
) -> Array | None:
    """A handle's (x, y) in the stance frame from the pixel of its centre, or None when its ray
    does not meet the handles' plane."""
    origin, direction = pixel_ray(pixel_px, intrinsics, optical_in_stance)
    point = ray_meets_height(origin, direction, handle_height_m)
    return None if point is None else point[:2]


@dataclass(frozen=True)
class GripShape:
    """A grip's capsule: radius and half-length (m) along the stretcher's axis; the pole
    through it, which hides part of its near end: the pole's radius and how far it runs on
    toward the robot past the grip."""

    radius_m: float = GRIP_RADIUS_M
    half_length_m: float = GRIP_HALF_LENGTH_M
    pole_radius_m: float = POLE_RADIUS_M
    pole_overhang_m: float = POLE_OVERHANG_M

    def surface_points(self, centre_m: Array, axis: Array, count: int = 24) -> Array:
        """(n, 3) points covering the capsule's surface: its silhouette is their projections'
        convex hull."""
        axis = axis / np.linalg.norm(axis)
        side = np.cross(axis, [0.0, 0.0, 1.0])
        side = side / np.linalg.norm(side)
        up = np.cross(side, axis)
        turn = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
        tilt = np.linspace(-np.pi / 2, np.pi / 2, count // 2 + 1)
        # two hemispheres' sphere points cover the caps and, with the ends, the cylinder
        ring = np.cos(tilt)[:, None, None] * (
            np.cos(turn)[None, :, None] * side + np.sin(turn)[None, :, None] * up
        )
        along = np.sin(tilt)[:, None, None] * axis
        unit = (ring + along).reshape(-1, 3)
        ends = [centre_m + sign * self.half_length_m * axis for sign in (-1.0, 1.0)]
        return np.concatenate([end + self.radius_m * unit for end in ends])


def silhouette_offset_px(
    centre_m: Array,
    axis: Array,
    intrinsics: Intrinsics,
    optical_in_stance: Array,
    shape: GripShape,
) -> Array:
    """How far (du, dv) a grip's silhouette centroid lies from its centre's projection: the
    convex hull of its surface points that the pole in front does not hide."""
    to_optical = np.linalg.inv(optical_in_stance)
    axis = axis / np.linalg.norm(axis)
    points = shape.surface_points(centre_m, axis)
    camera = optical_in_stance[:3, 3]
    pole_start = centre_m - shape.half_length_m * axis
    pole_end = pole_start - shape.pole_overhang_m * axis
    hidden = _segments_distance(camera, points, pole_start, pole_end) < shape.pole_radius_m
    if np.count_nonzero(~hidden) >= 3:
        points = points[~hidden]
    points = np.concatenate([points, centre_m[None]])
    optical = points @ to_optical[:3, :3].T + to_optical[:3, 3]
    pixels = intrinsics.project(optical)
    return np.asarray(hull_centroid(pixels[:-1])) - pixels[-1]


def _segments_distance(a: Array, b: Array, c: Array, d: Array) -> Array:
    """Closest distance between segment a → b[i] (n, 3) and segment c → d, for each i."""
    u = b - a  # (n, 3)
    v = d - c
    w = a - c
    uu = np.einsum("ij,ij->i", u, u)
    vv = float(v @ v)
    uv = u @ v
    uw = u @ w
    vw = float(v @ w)
    denominator = uu * vv - uv**2
    safe = np.where(denominator > 1e-12, denominator, 1.0)
    s = np.where(denominator > 1e-12, np.clip((uv * vw - vv * uw) / safe, 0.0, 1.0), 0.0)
    t = np.clip((uv * s + vw) / vv, 0.0, 1.0)
    s = np.clip((uv * t - uw) / uu, 0.0, 1.0)
    gap = w + s[:, None] * u - t[:, None] * v
    return np.linalg.norm(gap, axis=1)


@dataclass(frozen=True)
class View:
    """One camera frame's detections, the camera's intrinsics, and where the camera was (its
    optical frame in the stance frame) when the frame was taken."""

    detections: Sequence[Detection]
    intrinsics: Intrinsics
    optical_in_stance: Array

    def cut(self, detection: Detection, margin_px: float) -> bool:
        """Whether a detection's box comes within `margin_px` of the image's edge (its centre
        is then unknown: the edge cuts it)."""
        x0, y0, x1, y1 = detection.box_px
        width, height = self.intrinsics.width_px, self.intrinsics.height_px
        return min(x0, y0) < margin_px or x1 > width - margin_px or y1 > height - margin_px


@dataclass(frozen=True)
class RangedHandle:
    """A detection ranged on the handles' plane: its (x, y) in the stance frame, and its view."""

    detection: Detection
    xy_m: tuple[float, float]
    view: View


@dataclass(frozen=True)
class StretcherTarget:
    """The robot's two handles in the stance frame and the midpoint of the line between them:
    where it walks to grasp. `axis_rad` is the stretcher's direction away from the robot (the
    normal of the left → right line)."""

    left: RangedHandle
    right: RangedHandle

    @property
    def left_xy_m(self) -> tuple[float, float]:
        return self.left.xy_m

    @property
    def right_xy_m(self) -> tuple[float, float]:
        return self.right.xy_m

    @property
    def midpoint_xy_m(self) -> tuple[float, float]:
        (lx, ly), (rx, ry) = self.left.xy_m, self.right.xy_m
        return ((lx + rx) / 2, (ly + ry) / 2)

    @property
    def distance_m(self) -> float:
        return math.hypot(*self.midpoint_xy_m)

    @property
    def bearing_rad(self) -> float:
        x, y = self.midpoint_xy_m
        return math.atan2(y, x)

    @property
    def separation_m(self) -> float:
        (lx, ly), (rx, ry) = self.left.xy_m, self.right.xy_m
        return math.hypot(lx - rx, ly - ry)

    @property
    def axis_rad(self) -> float:
        (lx, ly), (rx, ry) = self.left.xy_m, self.right.xy_m
        return math.atan2(-(lx - rx), ly - ry)  # left − right turned by −90°


def ranged_handles(
    views: Sequence[View], handle_height_m: float, edge_margin_px: float = 1.0
) -> tuple[list[RangedHandle], list[Array]]:
    """Every detection of the views ranged on the handles' plane: those whole in their image,
    and the points of those the image's edge cuts (their centres unknown)."""
    whole: list[RangedHandle] = []
    cut: list[Array] = []
    for view in views:
        for detection in view.detections:
            xy = handle_xy_m(
                detection.center_px, view.intrinsics, view.optical_in_stance, handle_height_m
            )
            if xy is None:
                continue
            if view.cut(detection, edge_margin_px):
                cut.append(xy)
            else:
                whole.append(RangedHandle(detection, (float(xy[0]), float(xy[1])), view))
    return whole, cut


def stretcher_target(
    views: Sequence[View],
    handle_height_m: float,
    handle_spacing_m: float,
    spacing_tolerance_m: float = 0.05,
    shape: GripShape | None = GripShape(),
    refinements: int = 3,
    edge_margin_px: float = 1.0,
    expected_xy_m: Sequence[float] | None = None,
    same_handle_m: float = 0.03,
) -> StretcherTarget | None:
    """The robot's two handles among the views' detections: of the pairs whose ranged points
    lie `handle_spacing_m` (± tolerance) apart, the one whose midpoint is nearest the robot (or
    `expected_xy_m`); None when no pair fits. Two sightings nearer than `same_handle_m` are one
    handle (seen in two views): never a pair. Left is the one to the left of the line of sight
    from the stance origin to the midpoint. With a grip `shape`, the pair's pixels are then
    corrected by their silhouettes' offsets (predicted at the last estimate, the grips' axis
    normal to the line between them) and ranged again, `refinements` times. A detection whose
    box comes within `edge_margin_px` of the image's edge is cut by it and left out (turn the
    head to see it whole); when such a handle lies nearer than the pair and is neither of its
    two, the pair is the far end's: None."""
    ranged, cut = ranged_handles(views, handle_height_m, edge_margin_px)
    anchor = np.zeros(2) if expected_xy_m is None else np.asarray(expected_xy_m, dtype=float)
    best: tuple[float, StretcherTarget] | None = None
    for i, a in enumerate(ranged):
        for b in ranged[i + 1 :]:
            pa, pb = np.asarray(a.xy_m), np.asarray(b.xy_m)
            apart = float(np.linalg.norm(pa - pb))
            if apart < same_handle_m or abs(apart - handle_spacing_m) > spacing_tolerance_m:
                continue
            mid = (pa + pb) / 2
            cross = mid[0] * (pa[1] - mid[1]) - mid[1] * (pa[0] - mid[0])
            left, right = (a, b) if cross > 0 else (b, a)
            target = StretcherTarget(left, right)
            rank = float(np.linalg.norm(mid - anchor))
            if best is None or rank < best[0]:
                best = (rank, target)
    if best is None:
        return None
    target = best[1]
    chosen = [np.asarray(target.left.xy_m), np.asarray(target.right.xy_m)]
    for xy in cut:
        elsewhere = min(float(np.linalg.norm(xy - c)) for c in chosen) > same_handle_m
        if elsewhere and float(np.linalg.norm(xy)) < target.distance_m - handle_spacing_m:
            return None  # a handle nearer than the pair is cut: the pair is the far one
    if shape is None:
        return target
    for _ in range(refinements):
        refined = _refined(target, handle_height_m, shape)
        if refined is None:
            break
        target = refined
    return target


def _refined(target: StretcherTarget, height_m: float, shape: GripShape) -> StretcherTarget | None:
    """The pair ranged again from its pixels less their silhouettes' predicted offsets."""
    left, right = np.asarray(target.left.xy_m), np.asarray(target.right.xy_m)
    across = left - right
    axis = np.array([across[1], -across[0], 0.0])  # away from the robot, level
    handles = []
    for handle, xy in ((target.left, left), (target.right, right)):
        view = handle.view
        centre = np.array([xy[0], xy[1], height_m])
        offset = silhouette_offset_px(centre, axis, view.intrinsics, view.optical_in_stance, shape)
        pixel = np.asarray(handle.detection.center_px) - offset
        point = handle_xy_m(pixel, view.intrinsics, view.optical_in_stance, height_m)
        if point is None:
            return None
        handles.append(RangedHandle(handle.detection, (float(point[0]), float(point[1])), view))
    return StretcherTarget(handles[0], handles[1])
