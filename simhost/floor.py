"""The scenario's sloped floor (`[world] floor_slope_deg`) in MuJoCo.

MuJoCo's world frame is the floor's: the floor is the plane z = 0 and the robots, the stands and
the stretcher are built and placed on it as on a flat floor; gravity is tilted against it. On a
rigid plane under a uniform field the two are the same physics. What reads gravity's direction
is turned into the true vertical's frame: the IMU's roll and pitch, and every tilt the world
reports (a torso's, the stretcher's). The bias the slope gives the flat-floor model is the LIPM
world's (simhost/lipm_world.py): the ZMP sits zc·tan(α) downhill of the CoM's projection.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.control.lipm import Array

MUJOCO_GRAVITY_MPS2 = 9.81  # MuJoCo's default: a flat floor's world is what it always was


def floor_rotation(slope_deg: Sequence[float]) -> Array:
    """The floor frame's axes (columns) in the true frame, for a floor z = x·tan α + y·tan β
    rising by (α, β) towards +x and +y: z is its normal, x the true x carried onto it."""
    tan_x, tan_y = np.tan(np.deg2rad(np.asarray(slope_deg, dtype=float)))
    normal = np.array([-tan_x, -tan_y, 1.0])
    normal /= np.linalg.norm(normal)
    along = np.array([1.0, 0.0, tan_x])
    along /= np.linalg.norm(along)
    return np.column_stack([along, np.cross(normal, along), normal])


def up_in_floor(slope_deg: Sequence[float]) -> Array:
    """The true vertical in the floor's frame."""
    return np.asarray(floor_rotation(slope_deg)[2, :])


def gravity_in_floor(slope_deg: Sequence[float]) -> Array:
    """Gravity (m/s²) in the floor's frame: MuJoCo's `option gravity` for that floor."""
    return -MUJOCO_GRAVITY_MPS2 * up_in_floor(slope_deg)


def tilt_from_vertical(z_axis: Array, up: Array) -> float:
    """The angle (rad) of a body's up axis (its rotation matrix's third column) from the true
    vertical `up`, both in the world's (floor's) frame."""
    return float(np.arccos(np.clip(float(np.dot(z_axis, up)), -1.0, 1.0)))
