"""Leg odometry (common/robot/odometry.py): landings measured by the legs' FK, feet taken where
they are, a swing foot sent from where it stood to its planned place."""

from __future__ import annotations

import math

import numpy as np

from common.robot.arm import REST, mirrored
from common.robot.body import join_joints, legs_ik
from common.robot.model import BodyPose
from common.robot.nao import Side
from common.robot.odometry import MEASURE_FILTER, FootOdometry, sole_in_sole

TS = 0.01
PLANNED = {Side.LEFT: np.array([0.08, 0.04, 0.0]), Side.RIGHT: np.array([0.0, -0.04, 0.0])}
LOADED = {Side.LEFT: 27.0, Side.RIGHT: 27.0}


def _angles(feet: dict[Side, np.ndarray], com: tuple[float, float] = (0.04, 0.0)) -> list[float]:
    """Joint angles (JOINT_ORDER) standing on these feet, torso upright, arms at rest."""
    legs = legs_ik(np.array(com), 0.26, feet)
    return join_joints(legs, {side: mirrored(REST, side) for side in Side})


def _posed(angles: list[float]) -> BodyPose:
    """The robot's body at these joint angles (what the odometry reads its soles from)."""
    pose = BodyPose()
    pose.set(angles)
    return pose


def _landed_long(by_m: float) -> list[float]:
    """The left foot landed `by_m` further along x than planned, the right where planned."""
    feet = dict(PLANNED)
    feet[Side.LEFT] = PLANNED[Side.LEFT] + np.array([by_m, 0.0, 0.0])
    return _angles(feet)


def test_sole_in_sole_reads_where_the_ik_put_the_feet() -> None:
    """Both legs solved for feet 81 mm apart along x and 80 mm across: the left sole in the
    right sole's frame is (0.081, 0.080), the right sole's yaw under the torso 0 (1e-6)."""
    angles = _landed_long(0.001)
    np.testing.assert_allclose(
        sole_in_sole(Side.RIGHT, Side.LEFT, _posed(angles)), [0.081, 0.08, 0.0], atol=1e-6
    )


def test_a_landing_is_measured_in_double_support_and_low_passed() -> None:
    """Right stance, then both feet loaded with the left 1 mm long: after n ticks the left
    offset is 1 mm·(1 − (1 − MEASURE_FILTER)ⁿ) (the filter's closed form, 1e-6 of the
    IK); in single support and with a foot unloaded nothing is measured."""
    odometry = FootOdometry()
    angles = _landed_long(0.001)
    odometry.update("right", PLANNED, _posed(angles), {Side.LEFT: 0.0, Side.RIGHT: 54.0}, 0.0, TS)
    assert np.allclose(odometry.offsets[Side.LEFT], 0.0)
    odometry.update("double", PLANNED, _posed(angles), {Side.LEFT: 2.0, Side.RIGHT: 52.0}, 0.0, TS)
    assert np.allclose(odometry.offsets[Side.LEFT], 0.0)  # not yet carrying a quarter
    n = 20
    for _ in range(n):
        odometry.update("double", PLANNED, _posed(angles), LOADED, 0.0, TS)
    expected = 0.001 * (1 - (1 - MEASURE_FILTER) ** n)
    np.testing.assert_allclose(odometry.offsets[Side.LEFT], [expected, 0.0], atol=1e-6)
    np.testing.assert_allclose(odometry.offsets[Side.RIGHT], [0.0, 0.0])


def test_the_standing_soles_yaw_turns_the_measured_step() -> None:
    """The gyro's yaw rate, integrated to θ = 0.02 rad, turns the step (0.08, 0.08) measured in
    the standing sole's frame: the landed foot's offset is R(θ)·(0.08, 0.08) − (0.08, 0.08)
    (the filter run to convergence, 1e-6)."""
    odometry = FootOdometry()
    angles = _landed_long(0.0)
    theta = 0.02
    standing = {Side.LEFT: 0.0, Side.RIGHT: 54.0}
    odometry.update("right", PLANNED, _posed(angles), standing, theta / TS, TS)
    for _ in range(400):
        odometry.update("double", PLANNED, _posed(angles), LOADED, 0.0, TS)
    step = np.array([0.08, 0.08])
    c, s = math.cos(theta), math.sin(theta)
    expected = np.array([c * step[0] - s * step[1], s * step[0] + c * step[1]]) - step
    np.testing.assert_allclose(odometry.offsets[Side.LEFT], expected, atol=1e-6)


def test_a_swing_foot_goes_from_where_it_stood_to_its_planned_place() -> None:
    """The left foot measured 1 mm long stands there (feet: planned + offset); when it swings,
    its place goes from planned + offset at lift-off (travel 0) through half of it (0.5) to
    the plan (1), and it is aimed at the plan from then on; the standing foot keeps its
    offset (exact)."""
    odometry = FootOdometry()
    angles = _landed_long(0.001)
    odometry.update("right", PLANNED, _posed(angles), {Side.LEFT: 0.0, Side.RIGHT: 54.0}, 0.0, TS)
    for _ in range(400):
        odometry.update("double", PLANNED, _posed(angles), LOADED, 0.0, TS)
    offset = odometry.offsets[Side.LEFT].copy()
    assert abs(offset[0] - 0.001) < 1e-6
    standing = odometry.feet(PLANNED, None, 1.0)
    np.testing.assert_allclose(standing[Side.LEFT][:2], PLANNED[Side.LEFT][:2] + offset)
    # the left foot swings (right support) …
    before = odometry.feet(PLANNED, Side.LEFT, 0.0)  # lift-off not registered yet: where it is
    np.testing.assert_allclose(before[Side.LEFT][:2], PLANNED[Side.LEFT][:2] + offset)
    odometry.update("right", PLANNED, _posed(angles), {Side.LEFT: 0.0, Side.RIGHT: 54.0}, 0.0, TS)
    for travel, share in ((0.0, 1.0), (0.5, 0.5), (1.0, 0.0)):
        feet = odometry.feet(PLANNED, Side.LEFT, travel)
        np.testing.assert_allclose(feet[Side.LEFT][:2], PLANNED[Side.LEFT][:2] + share * offset)
        np.testing.assert_allclose(feet[Side.RIGHT], PLANNED[Side.RIGHT])
    np.testing.assert_allclose(odometry.offsets[Side.LEFT], 0.0)
