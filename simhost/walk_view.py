"""The walks in the Rerun recording, once at the start: each robot's footsteps as its soles'
outlines where they land (first the two it stands on, then every landing, the closing step's
too), turned with the foot, their ZMP targets, and its planned path (the body's pose midway
between its ankles, sampled through the walk); world frame, just above the floor."""

from __future__ import annotations

from typing import Any

import numpy as np

from common.control.formation import Pose2
from common.control.gait import Foot, GaitPlan, ankle_xy_m
from common.control.lipm import Array
from common.control.support import sole_corners_m
from common.viz.style import REFERENCE_COLOUR, ROBOT_COLOURS, lighter

PATH_SAMPLE_S = 0.05  # the planned path's sampling
LIFT_M = 0.001  # lines on the floor drawn this far above it


def on_floor(points_xy: Array) -> Array:
    """(n, 3) points (n, 2) just above the floor."""
    points = np.asarray(points_xy, dtype=float)
    return np.column_stack([points, np.full(len(points), LIFT_M)])


def sole_outline(foot: Foot, ankle_xy: Array, yaw_rad: float) -> Array:
    """(5, 2) a sole's outline, closed, for its ankle at `ankle_xy` turned `yaw_rad` (in the
    frame both are given in)."""
    corners = sole_corners_m(foot, ankle_xy, yaw_rad)
    return np.vstack([corners, corners[:1]])


def standing_outlines(gait: GaitPlan, pose: Pose2) -> list[Array]:
    """The two soles the walk starts on, world frame."""
    feet, yaws = gait.feet_at(0.0), gait.feet_yaw_at(0.0)
    return [pose.to_world(sole_outline(f, feet[f][:2], yaws[f])) for f in Foot]


def sole_outlines(gait: GaitPlan, pose: Pose2) -> list[Array]:
    """(5, 2) each landing's sole outline (closed), world frame; the closing step's too."""
    outlines = []
    for step in gait.footsteps:
        ankle = ankle_xy_m(step.foot, step.point, step.heading_rad, gait.zmp_inset_m)
        outlines.append(pose.to_world(sole_outline(step.foot, ankle, step.heading_rad)))
    return outlines


def planned_path(gait: GaitPlan, pose: Pose2) -> Array:
    """(n, 2) the midpoint of the ankles through the walk, world frame."""
    times = np.arange(0.0, gait.duration_s + PATH_SAMPLE_S, PATH_SAMPLE_S)
    middles = []
    for t in times:
        feet = gait.feet_at(float(t))
        middles.append((feet[Foot.LEFT][:2] + feet[Foot.RIGHT][:2]) / 2)
    return np.asarray(pose.to_world(np.array(middles)))


def log_walks(recorder: Any, walks: dict[str, tuple[GaitPlan, Pose2]]) -> list[Array]:
    """Each robot's (role → (its walk, its frame)) footsteps, ZMP targets and planned path,
    static, in its own colour lightened; every outline drawn (world frame)."""
    drawn = []
    for role, (gait, pose) in walks.items():
        colour = lighter(ROBOT_COLOURS[role], 0.6)
        outlines = standing_outlines(gait, pose) + sole_outlines(gait, pose)
        drawn.extend(outlines)
        recorder.static(
            f"world/{role}/footsteps/planned",
            "LineStrips3D",
            strips=[on_floor(o) for o in outlines],
            colors=[colour],
            radii=0.0015,
        )
        targets = pose.to_world(np.array([step.point for step in gait.footsteps]))
        recorder.static(
            f"world/{role}/footsteps/zmp_targets",
            "Points3D",
            positions=on_floor(targets),
            colors=[REFERENCE_COLOUR],
            radii=0.004,
        )
        recorder.static(
            f"world/{role}/planned_path",
            "LineStrips3D",
            strips=[on_floor(planned_path(gait, pose))],
            colors=[colour],
            radii=0.001,
        )
    return drawn
