"""Where a robot's handles are when it stands at its grasp pose, by its own kinematics: standing
at its walk's start, its CoM over the ankles' midpoint at the model's height, its arms in the
grasp pose (common/robot/arm.py). The stretcher is built so that its handles are there (the
world puts them at the hands: simhost/physics/placement.py), so these are the stretcher's facts
a robot ranges and walks by: the handles' height (the plane monocular ranging meets), their
spacing (which two detections are a pair), and how far ahead of the stance their midpoint lies
(where to stand)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.control.gait import Foot
from common.robot import whole_body
from common.robot.arm import grasp_pose, mirrored
from common.robot.model import BodyPose
from common.robot.nao import Side
from common.scenario import Scenario

SIDE_OF = {Foot.LEFT: Side.LEFT, Foot.RIGHT: Side.RIGHT}


@dataclass(frozen=True)
class GraspGeometry:
    """The handles in the stance frame of the grasp pose (m): their midpoint `reach_m` ahead
    of the ankles' midpoint (on its axis), `height_m` above the floor, `spacing_m` apart."""

    reach_m: float
    height_m: float
    spacing_m: float

    def handles_m(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """The left and the right handle (x, y, z) in the grasp pose's stance frame."""
        half = self.spacing_m / 2
        return (self.reach_m, half, self.height_m), (self.reach_m, -half, self.height_m)


def grasp_geometry(scenario: Scenario, role: str) -> GraspGeometry:
    """The robot's handles at its grasp pose (see the module docstring)."""
    gait = scenario.gait_of(role)
    ankles = {SIDE_OF[foot]: xyz for foot, xyz in gait.feet_at(0.0).items()}
    middle = (ankles[Side.LEFT] + ankles[Side.RIGHT]) / 2
    arms = {side: mirrored(grasp_pose(scenario.task.lift_height_m), side) for side in Side}
    height = scenario.model.com_height_m
    pose = BodyPose()
    _, offset = whole_body.solve(
        pose,
        middle[:2],
        height,
        {side: xyz.tolist() for side, xyz in ankles.items()},
        {side: arm.tolist() for side, arm in arms.items()},
    )
    torso = np.array([middle[0], middle[1], height]) - np.asarray(offset)
    hands = [torso + pose.hand(side) for side in Side]
    left, right = hands
    return GraspGeometry(
        reach_m=float((left[0] + right[0]) / 2 - middle[0]),
        height_m=float((left[2] + right[2]) / 2),
        spacing_m=float(np.linalg.norm(left[:2] - right[:2])),
    )
