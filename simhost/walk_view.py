"""The walks in the Rerun recording, once at the start: each robot's footsteps as its soles'
outlines where they land, turned with the foot, and its planned path (the body's pose midway
between its ankles, sampled through the walk), in the world frame."""

from __future__ import annotations

from typing import Any

import numpy as np

from common.control.formation import Pose2
from common.control.gait import Foot, GaitPlan, ankle_xy_m
from common.control.support import sole_corners_m

PATH_SAMPLE_S = 0.05  # the planned path's sampling
COLOURS = {"leader": (66, 135, 245), "follower": (245, 130, 48)}


def sole_outlines(gait: GaitPlan, pose: Pose2) -> list[np.ndarray]:
    """(5, 2) each landing's sole outline (closed), world frame; the closing step's too."""
    outlines = []
    for step in gait.footsteps:
        ankle = ankle_xy_m(step.foot, step.point, step.heading_rad, gait.zmp_inset_m)
        corners = pose.to_world(sole_corners_m(step.foot, ankle, step.heading_rad))
        outlines.append(np.vstack([corners, corners[:1]]))
    return outlines


def planned_path(gait: GaitPlan, pose: Pose2) -> np.ndarray:
    """(n, 2) the midpoint of the ankles through the walk, world frame."""
    times = np.arange(0.0, gait.duration_s + PATH_SAMPLE_S, PATH_SAMPLE_S)
    middles = []
    for t in times:
        feet = gait.feet_at(float(t))
        middles.append((feet[Foot.LEFT][:2] + feet[Foot.RIGHT][:2]) / 2)
    return np.asarray(pose.to_world(np.array(middles)))


def log_walks(recorder: Any, walks: dict[str, tuple[GaitPlan, Pose2]]) -> None:
    """Each robot's (role → (its walk, its frame)) footsteps and planned path, static."""
    import rerun as rr

    for role, (gait, pose) in walks.items():
        colour = COLOURS.get(role, (200, 200, 200))
        strips = [np.column_stack([o, np.zeros(len(o))]) for o in sole_outlines(gait, pose)]
        recorder.static(f"world/{role}/footsteps", rr.LineStrips3D(strips, colors=colour))
        path = planned_path(gait, pose)
        recorder.static(
            f"world/{role}/planned_path",
            rr.LineStrips3D([np.column_stack([path, np.zeros(len(path))])], colors=colour),
        )
