"""The sloped floor: simhost's tilted gravity (simhost/floor.py) and the robot's estimate of the
floor under it (common/robot/floor_tilt.py), against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from common.robot.body import join_joints, roll_pitch, torso_rotation
from common.robot.floor_tilt import FloorTilt
from common.robot.model import BodyPose
from common.robot.nao import Side
from simhost.floor import (
    MUJOCO_GRAVITY_MPS2,
    floor_rotation,
    gravity_in_floor,
    tilt_from_vertical,
    up_in_floor,
)

SLOPE_DEG = (1.5, 0.5)


def test_the_floor_frame_is_a_rotation_onto_the_sloped_plane() -> None:
    """Orthonormal, right-handed (1e-12); its x and y axes lie in z = x·tan α + y·tan β and
    its x axis has no y component (the true x carried onto the plane)."""
    rotation = floor_rotation(SLOPE_DEG)
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-12)
    tan_a, tan_b = np.tan(np.deg2rad(SLOPE_DEG))
    for axis in (rotation[:, 0], rotation[:, 1]):
        assert axis[2] == pytest.approx(axis[0] * tan_a + axis[1] * tan_b, abs=1e-12)
    assert rotation[1, 0] == 0.0
    np.testing.assert_allclose(floor_rotation((0.0, 0.0)), np.eye(3), atol=0.0)


def test_gravity_on_a_slope_along_x_has_its_closed_form() -> None:
    """A floor rising α towards +x: gravity in its frame is g·(−sin α, 0, −cos α) (1e-12), and
    a body standing on its normal is α from the true vertical."""
    alpha = np.deg2rad(3.0)
    g = MUJOCO_GRAVITY_MPS2
    np.testing.assert_allclose(
        gravity_in_floor((3.0, 0.0)), [-g * np.sin(alpha), 0.0, -g * np.cos(alpha)], atol=1e-12
    )
    normal = np.array([0.0, 0.0, 1.0])
    assert tilt_from_vertical(normal, up_in_floor((3.0, 0.0))) == pytest.approx(alpha, abs=1e-12)
    np.testing.assert_allclose(gravity_in_floor((0.0, 0.0)), [0.0, 0.0, -g], atol=0.0)


def test_roll_pitch_inverts_torso_rotation() -> None:
    for roll, pitch in ((0.0, 0.0), (0.1, -0.2), (-0.3, 0.05)):
        assert roll_pitch(torso_rotation(roll, pitch)) == pytest.approx((roll, pitch), abs=1e-12)


def _standing_angles() -> list[float]:
    """Knees bent 0.8 rad, hips and ankles −0.4: each sole parallel to the torso."""
    leg = np.array([0.0, 0.0, -0.4, 0.8, -0.4, 0.0])
    return join_joints({side: leg for side in Side}, {side: np.zeros(5) for side in Side})


def _posed(angles: list[float]) -> BodyPose:
    pose = BodyPose()
    pose.set(angles)
    return pose


def test_the_floor_estimate_is_the_soles_tilt_in_double_support_and_held_in_single() -> None:
    """Soles parallel to a torso tilted (0.01, −0.03) rad, both loaded: after 5 s (ten filter
    time constants) the estimate is that tilt (1e-4 rad) and the torso stands square on the
    floor (1e-4). One sole unloaded (single support), a new torso tilt does not move it."""
    floor = FloorTilt(0.01)
    tilt = (0.01, -0.03)
    both = {Side.LEFT: 25.0, Side.RIGHT: 27.0}
    for _ in range(500):
        floor.update(tilt, _posed(_standing_angles()), both)
    np.testing.assert_allclose(floor.roll_pitch, tilt, atol=1e-4)
    np.testing.assert_allclose(floor.torso_against_floor(tilt), (0.0, 0.0), atol=1e-4)
    held = floor.roll_pitch.copy()
    for _ in range(100):
        floor.update((0.05, 0.02), _posed(_standing_angles()), {Side.LEFT: 50.0, Side.RIGHT: 2.0})
    np.testing.assert_array_equal(floor.roll_pitch, held)
    np.testing.assert_allclose(
        floor.torso_against_floor((0.05, 0.02)), (0.04, 0.05), atol=2e-3
    )  # small angles: the IMU's tilt less the floor's
