"""What the MuJoCo world's sensors read, and what it knows that no sensor reads: the soles'
FSRs, the IMU, the contacts' true centre of pressure and the soles on the floor."""

from __future__ import annotations

from functools import lru_cache

import mujoco
import numpy as np

from common.control.lipm import Array
from common.robot.body import roll_pitch, sole_shares
from common.robot.body_mjcf import fsr_split, sole_extent
from common.robot.nao import Side, fsr_positions


@lru_cache(maxsize=2)
def sole_corners(side: Side) -> Array:
    """(4, 2) the sole box's bottom corner in each FSR's quarter (FSR_ORDER), ankle frame:
    where MuJoCo's box–plane contact puts that quarter's force (read-only: it is shared)."""
    (x0, x1), (y0, y1) = sole_extent(side)
    split_x, split_y = fsr_split(side)
    corners = np.array(
        [(x1 if x > split_x else x0, y1 if y > split_y else y0) for x, y in fsr_positions(side)]
    )
    corners.flags.writeable = False
    return corners


def fsr_readings(
    side: Side, quarter_loads: Array, cop_noise_m: Array | None = None
) -> tuple[float, float, float, float]:
    """A sole's four FSR readings (FSR_ORDER) from the normal loads on its quarters (with
    `cop_noise_m`, the centre of pressure they read that far off: [world] zmp_noise_std_m).

    MuJoCo puts a box's contact forces at its corners, so a quarter's load acts at its corner
    of the sole, not at its FSR: read as-is the FSRs would see the centre of pressure move
    only (FSR spacing / sole length ≈ 0.64) as far as it does. The sole's load and true centre
    of pressure are taken from the corners and spread over the four FSRs as a rigid plate on
    four load cells does (common.robot.body.sole_shares): exact inside the FSRs' polygon,
    pinned to its edge outside it, as a real sole's FSRs are."""
    total = float(quarter_loads.sum())
    if total <= 0.0:
        return (0.0, 0.0, 0.0, 0.0)
    cop = quarter_loads @ sole_corners(side) / total
    if cop_noise_m is not None:
        cop = cop + cop_noise_m
    a, b, c, e = (float(v) for v in sole_shares(side, cop) * total)
    return (a, b, c, e)


def imu_roll_pitch(quaternion_wxyz: Array, floor_rotation: Array) -> tuple[float, float]:
    """The IMU's roll and pitch against the true vertical, from its orientation in the floor's
    frame (MuJoCo's world) and the floor's rotation in the true one (simhost/floor.py)."""
    in_floor = np.empty(9)
    mujoco.mju_quat2Mat(in_floor, quaternion_wxyz)
    return roll_pitch(floor_rotation @ in_floor.reshape(3, 3))


def contacts(
    model: mujoco.MjModel, data: mujoco.MjData, owners: dict[str, Array]
) -> tuple[set[int], dict[str, Array]]:
    """One walk over MuJoCo's contacts: the geoms in contact now, and each robot's true centre
    of pressure (x, y), world frame, from the contact forces on its bodies (`owners`: role →
    a mask over body ids; NaN when nothing touches it)."""
    touching: set[int] = set()
    sums = {role: np.zeros(3) for role in owners}  # Σ f_z, Σ (p × f)_x, Σ (p × f)_y
    local = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        touching.update((int(contact.geom1), int(contact.geom2)))
        body1, body2 = model.geom_bodyid[contact.geom1], model.geom_bodyid[contact.geom2]
        roles = [r for r, mask in owners.items() if mask[body1] or mask[body2]]
        if not roles:
            continue
        mujoco.mj_contactForce(model, data, i, local)
        f = contact.frame.reshape(3, 3).T @ local[:3]
        x, y, z = contact.pos
        moment = np.array([f[2], y * f[2] - z * f[1], z * f[0] - x * f[2]])
        for role in roles:
            sums[role] += moment
    cops = {
        role: np.full(2, np.nan) if fz <= 1e-9 else np.array([-my / fz, mx / fz])
        for role, (fz, mx, my) in sums.items()
    }
    return touching, cops


def sole_corners_on_floor(
    model: mujoco.MjModel, data: mujoco.MjData, soles: tuple[int, ...], touching: set[int]
) -> Array:
    """(n, 2) the bottom corners of the sole geoms that touch something now, world frame (the
    support polygon is their hull)."""
    corners = []
    for geom in soles:
        if geom in touching:
            hx, hy, hz = model.geom_size[geom]
            frame = data.geom_xmat[geom].reshape(3, 3)
            for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                corners.append((data.geom_xpos[geom] + frame @ (sx * hx, sy * hy, -hz))[:2])
    return np.array(corners).reshape(-1, 2)
