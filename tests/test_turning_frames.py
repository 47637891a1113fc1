"""Torso-frame readings turned into the robot frame when the IK yaws the torso: the held
load's ZMP shift and the stance leg's error the swing foot and the CoM target ride
(common/robot/body_estimates.py, common/robot/body_control.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.robot import whole_body
from common.robot.body_estimates import load_zmp_shift
from common.robot.model import BodyPose
from common.robot.nao import Side
from tests.conftest import ROOT
from tests.test_body_control import _body, right_hip_roll_off
from tests.test_turning import ARMS

FEET = {Side.LEFT: [0.01, 0.045, 0.0], Side.RIGHT: [-0.01, -0.045, 0.0]}


def _yawed_pose(yaws: tuple[float, float]) -> tuple[BodyPose, float, dict[Side, float]]:
    """The whole-body IK's pose for soles turned by `yaws` (rad) and the torso yaw it chose."""
    pose, turned = BodyPose(), whole_body.TorsoYaw()
    yaw = dict(zip((Side.LEFT, Side.RIGHT), yaws, strict=True))
    legs, _ = whole_body.solve(
        pose, np.array([0.004, 0.002]), 0.26, FEET, ARMS, yaws=yaw, torso_yaw=turned,
        iterations=20,
    )  # fmt: skip
    pose.set(whole_body.joined(legs, ARMS))
    return pose, turned.yaw_rad, yaw


def _turn(tau: float) -> np.ndarray:
    c, s = math.cos(tau), math.sin(tau)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("yaws", [(0.45, 0.45), (-0.3, -0.1), (0.0, 0.0)])
def test_the_load_shift_is_the_hands_lever_in_the_robot_frame(yaws: tuple[float, float]) -> None:
    """m_L·(x_hands − x_CoM)/(M + m_L) with the hands and the CoM placed in the robot frame as
    the IK places the torso (turned by its yaw, on the left sole): the shift load_zmp_shift
    gives with the IK's torso yaw, to 1e-9 m; with the soles at 0.45 rad the torso-frame
    lever would be over 1 mm off."""
    pose, tau, _ = _yawed_pose(yaws)
    turn, load = _turn(tau), 0.6
    torso = np.asarray(FEET[Side.LEFT]) - turn @ pose.sole(Side.LEFT)[1]
    hands = np.mean([turn @ pose.hand(side) + torso for side in Side], axis=0)
    com = turn @ pose.com() + torso
    expected = load / (pose.total_mass_kg + load) * (hands - com)[:2]
    got = load_zmp_shift(pose, load, pose.com(), tau)
    np.testing.assert_allclose(got, expected, atol=1e-9)
    if yaws[0] > 0.4:
        assert np.linalg.norm(load_zmp_shift(pose, load, pose.com()) - expected) > 1e-3


def test_a_yawed_stance_legs_error_is_turned_into_the_robot_frame() -> None:
    """turn-90's walk mid single support with the stance sole turned: sensors whose stance
    HipRoll is 0.02 rad off the last targets; the swing foot's target moves by the stance
    sole's settled error (FK of the measured less FK of the commanded leg, torso frame)
    turned by the torso's yaw (the IK's), and the CoM target against half of the error's
    lateral part (along the torso's y) turned so, to 1e-9 m; unturned either would be over
    1 mm off."""
    from common.scenario import load_scenario

    turn90 = load_scenario(ROOT / "scenarios" / "turn-90.toml")
    body = _body(turn90)
    body.motion.walk_start_s = 0.0
    ts = turn90.model.ts_s
    k = next(
        k for k in range(4000)
        if body.motion.support((k + 1) * ts) == "right"
        and abs(body.motion.feet_yaw((k + 1) * ts)[Side.RIGHT]) > 0.3
    ) + 20  # fmt: skip
    assert body.motion.support((k + 1) * ts) == "right"
    error, aims = right_hip_roll_off(body, k, ts)
    tau = body.torso_yaw.yaw_rad  # the IK's, for the targets sent
    assert abs(tau) > 0.2 and np.linalg.norm(error[:2]) > 0.003
    turned = _turn(tau) @ error
    (com_off, _, _), (com_on, feet_on, _) = aims[0.0], aims[0.5]
    lateral = _turn(tau) @ np.array([0.0, error[1], 0.0])
    np.testing.assert_allclose(com_on - com_off, -0.5 * lateral[:2], atol=1e-9)
    assert np.linalg.norm(lateral[:2] - [0.0, error[1]]) > 1e-3
    planned_swing = body.motion.feet((k + 1) * ts)[Side.LEFT]
    np.testing.assert_allclose(feet_on[Side.LEFT] - planned_swing, turned, atol=1e-9)
    assert np.linalg.norm(turned - error) > 1e-3  # the turn matters at this yaw
