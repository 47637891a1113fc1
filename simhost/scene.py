"""What the world's recording draws once: the frame convention, the floor tilted as the
scenario's slope, every body's shapes in its owner's colour, both robots' planned footsteps,
the plotted series' names and colours, and the viewer's layout.

The world's frame is the floor's (simhost/floor.py): `world` carries the floor's rotation into
the true vertical, so the floor, the robots and everything on it lean as the slope does, and the
view's camera and grid stand in the true frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from common.control.gait import Foot, GaitPlan, PhaseKind
from common.control.lipm import Array
from common.control.support import sole_corners_m
from common.viz.blueprint import RunLayout, camera_for
from common.viz.recorder import RunRecorder
from common.viz.style import (
    FLOOR_COLOUR,
    REFERENCE_COLOUR,
    ROBOT_COLOURS,
    body_colour,
    lighter,
    world_series,
)
from simhost.floor import floor_rotation
from simhost.world import ROLES, World

if TYPE_CHECKING:
    import mujoco

FLOOR_MARGIN_M = 0.6  # the floor drawn this far beyond the robots' feet
FLOOR_THICKNESS_M = 0.01
LIFT_M = 0.001  # lines on the floor drawn this far above it


def planned_soles(gait: GaitPlan) -> list[tuple[Foot, Array, float]]:
    """Every place a foot stands in a walk, own frame: each foot at the start, then each
    landing — (foot, ankle (x, y) m, yaw rad)."""
    start = gait.feet_at(0.0)
    yaws = gait.feet_yaw_at(0.0)
    soles = [(foot, start[foot][:2], yaws[foot]) for foot in Foot]
    for phase in gait.phases:
        if phase.kind is PhaseKind.SINGLE:
            assert phase.swing is not None and phase.swing_to is not None
            soles.append((phase.swing, phase.swing_to, phase.swing_yaw_to_rad))
    return soles


def sole_strip(foot: Foot, ankle_xy: Array, yaw_rad: float) -> Array:
    """(5, 3) a sole's outline as a closed strip on the floor (the frame of ankle_xy)."""
    corners = sole_corners_m(foot, ankle_xy, yaw_rad)
    closed = np.vstack([corners, corners[:1]])
    return np.column_stack([closed, np.full(len(closed), LIFT_M)])


def log_scene(world: World, recorder: RunRecorder, physical: bool) -> None:
    """Everything that does not move (see the module docstring); `physical`: the world keeps
    the stretcher's books (its plots are laid out)."""
    if not recorder.enabled:
        return
    scenario = world.scenario
    recorder.static("/", "ViewCoordinates.RIGHT_HAND_Z_UP")
    recorder.static("world", "Transform3D", mat3x3=floor_rotation(scenario.world.floor_slope_deg))
    feet: list[Array] = []
    for role in ROLES:
        pose = world.pose(role)
        soles = planned_soles(scenario.gait_of(role))
        strips = [
            sole_strip(foot, pose.to_world(ankle), pose.theta_rad + yaw)
            for foot, ankle, yaw in soles
        ]
        feet.extend(strip[:, :2] for strip in strips)
        recorder.static(
            f"world/{role}/footsteps/planned",
            "LineStrips3D",
            strips=strips,
            colors=[lighter(ROBOT_COLOURS[role], 0.6)],
            radii=0.0015,
        )
        targets = pose.to_world(np.array([step.point for step in scenario.gait_of(role).footsteps]))
        recorder.static(
            f"world/{role}/footsteps/zmp_targets",
            "Points3D",
            positions=np.column_stack([targets, np.full(len(targets), LIFT_M)]),
            colors=[REFERENCE_COLOUR],
            radii=0.004,
        )
    everything = np.concatenate(feet)
    low, high = everything.min(axis=0) - FLOOR_MARGIN_M, everything.max(axis=0) + FLOOR_MARGIN_M
    recorder.static(
        "world/floor",
        "Boxes3D",
        centers=[[*((low + high) / 2), -FLOOR_THICKNESS_M / 2]],
        half_sizes=[[*((high - low) / 2), FLOOR_THICKNESS_M / 2]],
        colors=[FLOOR_COLOUR],
        fill_mode="solid",
    )
    drawn = getattr(world, "log_scene", None)
    if drawn is not None:
        drawn(recorder)
    recorder.styles(world_series(physical))
    eye, target = camera_for(everything)
    layout = RunLayout(recorder.run, physical, eye, target)
    recorder.blueprint(layout)


def log_model(recorder: RunRecorder, model: mujoco.MjModel) -> None:
    """Each geom of a MuJoCo model as a solid primitive in its body's colour: a moving body's
    under `world/bodies/<body>` (its pose logged per tick), a fixed one's (the stands) under
    `world/fixed`; planes are left out (the floor is drawn on its own)."""
    import mujoco

    kinds = mujoco.mjtGeom
    for geom in range(model.ngeom):
        kind, size = model.geom_type[geom], model.geom_size[geom]
        body = int(model.geom_bodyid[geom])
        colour = [body_colour(model.body(body).name if body else "stand")]
        shape: tuple[str, dict[str, Any]]
        if kind == kinds.mjGEOM_BOX:
            shape = "Boxes3D", {"half_sizes": [size]}
        elif kind == kinds.mjGEOM_SPHERE:
            shape = "Ellipsoids3D", {"half_sizes": [[size[0]] * 3]}
        elif kind == kinds.mjGEOM_CAPSULE:
            shape = (
                "Capsules3D",
                {
                    "lengths": [2 * size[1]],
                    "radii": [size[0]],
                    "translations": [[0.0, 0.0, -size[1]]],
                },
            )
        else:
            continue
        w, x, y, z = model.geom_quat[geom]
        parent = f"world/bodies/{model.body(body).name}" if body else "world/fixed"
        path = f"{parent}/geom_{geom}"
        recorder.static(
            path, "Transform3D", translation=model.geom_pos[geom], quaternion=[x, y, z, w]
        )
        recorder.static(f"{path}/shape", shape[0], **shape[1], colors=colour, fill_mode="solid")
