"""Where a robot starts with `[approach]`: a seeded draw some distance from its grasp pose (the
pose it stands in without an approach), and how far from that pose it stood when the grasp
began (the world's truth, in its report)."""

from __future__ import annotations

import math

import numpy as np

from common.control.formation import Pose2
from common.control.lipm import Array
from common.scenario import Scenario

ROLE_STREAMS = {"leader": 0, "follower": 1}


def start_offset(scenario: Scenario, role: str) -> Pose2:
    """The start in the grasp pose's frame: `distance` from it, in a direction up to
    ±`bearing_deg` off straight behind it, turned up to ±`heading_deg` from its heading
    (uniform draws, a stream per robot from `[approach] seed`)."""
    a = scenario.approach
    rng = np.random.default_rng([a.seed, ROLE_STREAMS[role]])
    distance = float(rng.uniform(*a.distance_m))
    bearing = math.radians(float(rng.uniform(-a.bearing_deg, a.bearing_deg)))
    heading = math.radians(float(rng.uniform(-a.heading_deg, a.heading_deg)))
    return Pose2(-distance * math.cos(bearing), -distance * math.sin(bearing), heading)


def start_pose(grasp: Pose2, scenario: Scenario, role: str) -> Pose2:
    """The robot's start frame in the world, from its grasp pose's frame there."""
    offset = start_offset(scenario, role)
    x, y = grasp.to_world(offset.origin)
    return Pose2(float(x), float(y), grasp.theta_rad + offset.theta_rad)


def stance_error(
    feet_m: Array, feet_yaw_rad: Array, grasp_xy_m: Array, grasp_heading_rad: float
) -> tuple[float, float]:
    """How far (m, rad) the ankles' midpoint and their mean heading are from the grasp's."""
    middle = np.mean(np.asarray(feet_m), axis=0)
    heading = math.atan2(float(np.sum(np.sin(feet_yaw_rad))), float(np.sum(np.cos(feet_yaw_rad))))
    turn = math.remainder(heading - grasp_heading_rad, math.tau)
    return float(np.linalg.norm(middle - np.asarray(grasp_xy_m))), abs(turn)
