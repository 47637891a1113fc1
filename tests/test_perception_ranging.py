"""Monocular ranging against synthetic pinhole projections (exact), the stance frame from the
legs, and the head's aim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.perception.detection import Detection
from common.perception.ranging import View, handle_xy_m, stretcher_target
from common.perception.viewpoint import gaze_angles, optical_in_stance, torso_in_stance
from common.robot import nao
from common.robot.body import split_joints
from common.robot.camera import bottom_camera_intrinsics
from common.robot.kinematics import leg_fk, rot_x, rot_y, transform
from common.robot.nao import Side
from common.scenario import Scenario
from simhost.physics.placement import stance

HEIGHT_M = 0.36  # the handles' plane
SPACING_M = 0.225
INTRINSICS = bottom_camera_intrinsics(320, 240)


def _torso(height_m: float, roll_rad: float = 0.0, pitch_rad: float = 0.0) -> np.ndarray:
    return transform(rot_y(pitch_rad) @ rot_x(roll_rad), np.array([0.0, 0.0, height_m]))


def _project(points_m: np.ndarray, optical: np.ndarray) -> np.ndarray:
    to_optical = np.linalg.inv(optical)
    return INTRINSICS.project(points_m @ to_optical[:3, :3].T + to_optical[:3, 3])


def _random_view(rng: np.random.Generator) -> tuple[np.ndarray, float, float]:
    torso = _torso(rng.uniform(0.28, 0.33), rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05))
    yaw = rng.uniform(-0.5, 0.5)
    pitch = rng.uniform(*nao.HEAD_LIMITS["HeadPitch"])
    return torso, yaw, pitch


def test_ranging_inverts_a_pinhole_projection(rng: np.random.Generator) -> None:
    """Points on the handles' plane, projected through a random torso tilt and head aim, are
    ranged back to their (x, y) to 1e-9 m."""
    checked = 0
    for _ in range(200):
        torso, yaw, pitch = _random_view(rng)
        optical = optical_in_stance(torso, yaw, pitch)
        point = np.array([rng.uniform(0.2, 1.5), rng.uniform(-0.6, 0.6), HEIGHT_M])
        pixel = _project(point[None], optical)[0]
        ranged = handle_xy_m(pixel, INTRINSICS, optical, HEIGHT_M)
        if ranged is None:  # its ray climbs: the point is above the camera's horizon
            continue
        assert ranged == pytest.approx(point[:2], abs=1e-9)
        checked += 1
    assert checked > 150


def _detection(pixel: np.ndarray) -> Detection:
    u, v = float(pixel[0]), float(pixel[1])
    return Detection(0, "handle", (u - 5, v - 4, u + 5, v + 4), 0.9, (u, v))


def test_target_is_the_near_pair_midpoint_with_bearing_and_distance() -> None:
    """Four handles seen (the near pair and the far pair 0.65 m on): the near pair is chosen,
    its midpoint, distance, bearing and axis exact to 1e-9 (no shape correction); left is the
    one on the robot's left."""
    torso = _torso(0.31)
    mid = np.array([0.6, 0.15])
    axis = math.radians(20.0)  # the stretcher's direction away from the robot
    along = np.array([math.cos(axis), math.sin(axis)])
    across = np.array([-along[1], along[0]]) * SPACING_M / 2
    handles = [mid + across, mid - across, mid + across + 0.65 * along, mid - across + 0.65 * along]
    points = np.array([[x, y, HEIGHT_M] for x, y in handles])
    yaw, pitch = gaze_angles([*mid, HEIGHT_M], torso)
    optical = optical_in_stance(torso, yaw, pitch)
    detections = [_detection(p) for p in _project(points, optical)]
    view = View(detections[::-1], INTRINSICS, optical)
    target = stretcher_target([view], HEIGHT_M, SPACING_M, shape=None)
    assert target is not None
    assert target.midpoint_xy_m == pytest.approx(tuple(mid), abs=1e-9)
    assert target.left_xy_m == pytest.approx(tuple(handles[0]), abs=1e-9)
    assert target.distance_m == pytest.approx(float(np.hypot(*mid)), abs=1e-9)
    assert target.bearing_rad == pytest.approx(math.atan2(mid[1], mid[0]), abs=1e-9)
    assert target.axis_rad == pytest.approx(axis, abs=1e-9)
    assert target.separation_m == pytest.approx(SPACING_M, abs=1e-9)


def test_a_pair_seen_in_two_views_is_ranged_from_both() -> None:
    """The left handle in one view (head turned left), the right in another: the same target as
    from one view, to 1e-9."""
    torso = _torso(0.31)
    left, right = np.array([0.45, 0.1125, HEIGHT_M]), np.array([0.45, -0.1125, HEIGHT_M])
    views = []
    for point in (left, right):
        optical = optical_in_stance(torso, *gaze_angles(point, torso))
        views.append(View([_detection(_project(point[None], optical)[0])], INTRINSICS, optical))
    target = stretcher_target(views, HEIGHT_M, SPACING_M, shape=None)
    assert target is not None
    assert target.left_xy_m == pytest.approx(tuple(left[:2]), abs=1e-9)
    assert target.right_xy_m == pytest.approx(tuple(right[:2]), abs=1e-9)


def test_no_target_without_a_pair_at_the_spacing_or_with_a_cut_handle() -> None:
    """Handles 0.4 m apart (spacing 0.225 ± 0.05) → None; a handle at the image's edge is left
    out → None."""
    torso = _torso(0.31)
    yaw, pitch = gaze_angles([0.7, 0.0, HEIGHT_M], torso)
    optical = optical_in_stance(torso, yaw, pitch)
    wide = np.array([[0.7, 0.2, HEIGHT_M], [0.7, -0.2, HEIGHT_M]])
    detections = [_detection(p) for p in _project(wide, optical)]
    assert stretcher_target([View(detections, INTRINSICS, optical)], HEIGHT_M, SPACING_M) is None
    pair = np.array([[0.7, 0.1125, HEIGHT_M], [0.7, -0.1125, HEIGHT_M]])
    pixels = _project(pair, optical)
    cut = Detection(0, "handle", (0.0, 100.0, 12.0, 110.0), 0.9, tuple(pixels[0]))
    view = View([cut, _detection(pixels[1])], INTRINSICS, optical)
    assert stretcher_target([view], HEIGHT_M, SPACING_M) is None


def test_gaze_puts_the_target_at_the_image_centre(rng: np.random.Generator) -> None:
    """Targets 0.3-1.5 m ahead within ±60° land at the principal point to 1e-6 px."""
    for _ in range(20):
        torso, _, _ = _random_view(rng)
        distance, bearing = rng.uniform(0.3, 1.5), rng.uniform(-1.0, 1.0)
        target = [distance * math.cos(bearing), distance * math.sin(bearing), HEIGHT_M]
        yaw, pitch = gaze_angles(target, torso)
        pixel = _project(np.array([target]), optical_in_stance(torso, yaw, pitch))[0]
        assert pixel == pytest.approx((INTRINSICS.cx_px, INTRINSICS.cy_px), abs=1e-6)


def test_the_stance_frame_puts_both_soles_flat_on_its_floor(paper: Scenario) -> None:
    """Standing at the paper's start: both soles placed through torso_in_stance lie flat
    (normal up to 1e-12, z = 0 to 1e-12), the origin midway between them, the torso above.
    One knee bent 0.1 rad and its ankle 0.05 rad more (the soles no longer parallel): the
    frame's up splits the soles' normals evenly (equal angles to 1e-12)."""
    joints = np.array(stance(paper, "leader"))
    torso = torso_in_stance(joints)
    legs = split_joints(joints)
    soles = [torso @ leg_fk(side, legs[f"{side.value}_leg"]) for side in Side]
    for sole in soles:
        assert sole[:3, 2] == pytest.approx([0.0, 0.0, 1.0], abs=1e-12)
        assert sole[2, 3] == pytest.approx(0.0, abs=1e-12)
    assert (soles[0][:2, 3] + soles[1][:2, 3]) / 2 == pytest.approx([0.0, 0.0], abs=1e-12)
    assert 0.2 < torso[2, 3] < 0.4
    bent = joints.copy()
    bent[3] += 0.1  # JOINT_ORDER: the left leg's KneePitch, AnklePitch
    bent[4] += 0.05
    tilted = torso_in_stance(bent)
    bent_legs = split_joints(bent)
    ups = [(tilted @ leg_fk(side, bent_legs[f"{side.value}_leg"]))[2, 2] for side in Side]
    assert ups[0] == pytest.approx(ups[1], abs=1e-12)
    assert ups[0] < 1.0 - 1e-4  # the soles do tilt against each other
