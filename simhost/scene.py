"""What the world's recording draws once: the frame convention, the floor tilted as the
scenario's slope, every body's shapes in its owner's colour, both robots' planned walks
(simhost/walk_view.py), the plotted series' names and colours, and the viewer's layout.

The world's frame is the floor's (simhost/floor.py): `world` carries the floor's rotation into
the true vertical, so the floor, the robots and everything on it lean as the slope does, and the
view's camera and grid stand in the true frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from common.viz.blueprint import RunLayout, camera_for
from common.viz.recorder import RunRecorder
from common.viz.style import FLOOR_COLOUR, body_colour, world_series
from simhost.floor import floor_rotation
from simhost.walk_view import log_walks
from simhost.world import ROLES, World

if TYPE_CHECKING:
    import mujoco

FLOOR_MARGIN_M = 0.6  # the floor drawn this far beyond the robots' feet
FLOOR_THICKNESS_M = 0.01


def log_scene(world: World, recorder: RunRecorder, physical: bool) -> None:
    """Everything that does not move (see the module docstring); `physical`: the world keeps
    the stretcher's books (its plots are laid out)."""
    if not recorder.enabled:
        return
    scenario = world.scenario
    recorder.static("/", "ViewCoordinates.RIGHT_HAND_Z_UP")
    recorder.static("world", "Transform3D", mat3x3=floor_rotation(scenario.world.floor_slope_deg))
    walks = {role: (scenario.gait_of(role), world.pose(role)) for role in ROLES}
    feet = log_walks(recorder, walks)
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
    layout = RunLayout(recorder.run, physical, eye, target, scenario.world.camera_hz > 0)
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
