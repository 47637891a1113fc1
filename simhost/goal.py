"""Where each robot ends against where its walk was planned to end, from the world's truth:
the feet's midpoint (the ankles') and their mean heading after the last tick."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from common.control.formation import Pose2
from common.control.gait import Foot, GaitPlan
from common.control.lipm import Array
from simhost.world import TickSnapshot


def planned_end(gait: GaitPlan, pose: Pose2) -> tuple[Array, float]:
    """The walk's final stance in the world (the robot's frame `pose`): the ankles' midpoint
    (2,) and the feet's mean heading (rad)."""
    ankles = gait.feet_at(gait.duration_s)
    middle = (ankles[Foot.LEFT][:2] + ankles[Foot.RIGHT][:2]) / 2
    heading = pose.theta_rad + 0.5 * sum(gait.final_feet_yaw.values())
    return np.asarray(pose.to_world(middle)), heading


class GoalMetrics:
    """The final pose's error per robot (an observer: simhost/observers.py's protocol)."""

    def __init__(self, ends: dict[str, tuple[Array, float]]) -> None:
        self.ends = ends
        self.last: TickSnapshot | None = None

    def on_tick(self, snapshot: TickSnapshot, states: Any) -> None:
        self.last = snapshot

    def finish(self, states: Any) -> dict[str, Any]:
        if self.last is None:
            return {}
        out: dict[str, Any] = {}
        for role, (middle, heading) in self.ends.items():
            robot = self.last.robots[role]
            if robot.feet_m is None or robot.feet_yaw_rad is None:
                continue
            reached = robot.feet_m.mean(axis=0)
            yaws = robot.feet_yaw_rad
            turned = float(math.atan2(np.sin(yaws).sum(), np.cos(yaws).sum()))
            out[role] = {
                "position_error_m": float(np.linalg.norm(reached - middle)),
                "heading_error_deg": math.degrees(math.remainder(turned - heading, 2 * math.pi)),
                "end_m": reached.tolist(),
                "end_heading_deg": math.degrees(turned),
            }
        return {"goal": out}
