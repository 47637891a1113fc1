"""Where a robot stands to grasp, from a sighting of its two handles: the grasp pose's stance
frame, whose x axis runs along the stretcher (away from the robot, normal to the line between
the handles) and which has the handles' midpoint `reach_m` straight ahead
(common/robot/grasp_geometry.py). In the stance frame the sighting was ranged in
(common/perception/viewpoint.py), so a walk to it is planned from where the robot stands
(common/control/footstep_planner.py walk_to)."""

from __future__ import annotations

import math

from common.control.formation import Pose2
from common.perception.ranging import StretcherTarget
from common.robot.grasp_geometry import GraspGeometry


def grasp_goal(target: StretcherTarget, geometry: GraspGeometry) -> Pose2:
    """The grasp pose (x, y, heading) in the stance frame of the sighting."""
    heading = target.axis_rad
    mid_x, mid_y = target.midpoint_xy_m
    return Pose2(
        mid_x - geometry.reach_m * math.cos(heading),
        mid_y - geometry.reach_m * math.sin(heading),
        heading,
    )
