"""One robot tick: IK failures hold the last targets and are reported, not raised."""

from __future__ import annotations

import numpy as np

from common.clock import SIM_EPOCH, from_datetime
from common.control.controller import ControlOutput
from common.control.gains import improved_gains
from common.control.leader import LeaderController
from common.control.lipm import rest_state
from common.control.preview import LoopMode, ReferenceTrack
from common.robot.body_control import BodyControl
from common.robot.motion import Motion
from common.scenario import Scenario


def _body(paper: Scenario) -> BodyControl:
    model = paper.model
    gains = improved_gains(model, paper.controller.weights, 20)
    track = ReferenceTrack(np.zeros((10, 2)), 20)
    controller = LeaderController(model, gains, track, LoopMode.CLOSED, rest_state(np.zeros(2)))
    motion = Motion(paper.leader_gait, from_datetime(SIM_EPOCH))
    return BodyControl(model, motion, controller, np.zeros(2))


def _output(com_x: float) -> ControlOutput:
    state = rest_state(np.array([com_x, 0.0]))
    return ControlOutput(np.zeros(2), np.zeros(2), np.zeros(2), state)


def test_unreachable_com_target_holds_the_last_targets(paper: Scenario) -> None:
    """A CoM target the legs cannot reach: the last joint targets are sent again and the
    reason is kept for the process, which stops the robot (never a crash mid-walk)."""
    body = _body(paper)
    reachable = body.command(0, _output(0.0))
    assert body.ik_failure is None and len(reachable) == 22
    held = body.command(1, _output(0.5))  # half a metre ahead of both feet
    assert held == reachable
    assert body.ik_failure is not None
    assert "mm from the hip" in body.ik_failure or "outside" in body.ik_failure
