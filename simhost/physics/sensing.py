"""What the MuJoCo world's sensors read, and what it knows that no sensor reads: the soles'
FSRs, the IMU, the contacts' true centre of pressure and the soles on the floor."""

from __future__ import annotations

from functools import lru_cache

import mujoco
import numpy as np

from common.control.lipm import Array
from common.robot.body import roll_pitch
from common.robot.body_mjcf import fsr_split, sole_extent
from common.robot.nao import FSR_ORDER, Side, fsr_positions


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
    of pressure are taken from the corners and spread over the four FSRs by their bilinear
    coordinates (fsr_shares): exact inside the FSRs' quadrilateral, pinned to its edge
    outside it, as a real sole's FSRs are."""
    loads = quarter_loads.tolist()
    total = loads[0] + loads[1] + loads[2] + loads[3]
    if total <= 0.0:
        return (0.0, 0.0, 0.0, 0.0)
    corners = _CORNERS[side]
    x = sum(f * cx for f, (cx, _) in zip(loads, corners, strict=True)) / total
    y = sum(f * cy for f, (_, cy) in zip(loads, corners, strict=True)) / total
    if cop_noise_m is not None:
        x, y = x + float(cop_noise_m[0]), y + float(cop_noise_m[1])
    a, b, c, e = fsr_shares(side, x, y)
    return (a * total, b * total, c * total, e * total)


_CORNERS = {side: tuple(tuple(c) for c in sole_corners(side).tolist()) for side in Side}
_FSR = {side: dict(zip(FSR_ORDER, fsr_positions(side), strict=True)) for side in Side}


def fsr_shares(side: Side, x_m: float, y_m: float) -> tuple[float, float, float, float]:
    """(4,) the FSRs' shares (FSR_ORDER) of a load at (x, y) in the ankle frame: the point's
    bilinear coordinates (u front–back, v left–right) in the FSRs' quadrilateral, found by
    Newton's method (exact to 1e-13 m), clamped to [0, 1] (a point outside is pinned to the
    quadrilateral's edge); the shares sum to 1 and put the load's centre there."""
    f = _FSR[side]
    left = 1.0 if side is Side.LEFT else -1.0  # v grows towards the foot's outer (+y) edge
    rear_in, front_in = (f["RR"], f["FR"]) if side is Side.LEFT else (f["RL"], f["FL"])
    rear_out, front_out = (f["RL"], f["FL"]) if side is Side.LEFT else (f["RR"], f["FR"])
    u, v = 0.5, 0.5
    for _ in range(8):
        px = (1 - u) * (1 - v) * rear_in[0] + u * (1 - v) * front_in[0]
        px += (1 - u) * v * rear_out[0] + u * v * front_out[0]
        py = (1 - u) * (1 - v) * rear_in[1] + u * (1 - v) * front_in[1]
        py += (1 - u) * v * rear_out[1] + u * v * front_out[1]
        ex, ey = px - x_m, py - y_m
        if abs(ex) < 1e-13 and abs(ey) < 1e-13:
            break
        dxu = (1 - v) * (front_in[0] - rear_in[0]) + v * (front_out[0] - rear_out[0])
        dyu = (1 - v) * (front_in[1] - rear_in[1]) + v * (front_out[1] - rear_out[1])
        dxv = (1 - u) * (rear_out[0] - rear_in[0]) + u * (front_out[0] - front_in[0])
        dyv = (1 - u) * (rear_out[1] - rear_in[1]) + u * (front_out[1] - front_in[1])
        det = dxu * dyv - dxv * dyu
        u -= (ex * dyv - ey * dxv) / det
        v -= (ey * dxu - ex * dyu) / det
    u, v = min(max(u, 0.0), 1.0), min(max(v, 0.0), 1.0)
    shares = {
        "FL" if left > 0 else "FR": u * v,  # front, outer
        "FR" if left > 0 else "FL": u * (1 - v),  # front, inner
        "RL" if left > 0 else "RR": (1 - u) * v,
        "RR" if left > 0 else "RL": (1 - u) * (1 - v),
    }
    return (shares["FL"], shares["FR"], shares["RL"], shares["RR"])


def imu_roll_pitch(quaternion_wxyz: Array, floor_rotation: Array) -> tuple[float, float]:
    """The IMU's roll and pitch against the true vertical, from its orientation in the floor's
    frame (MuJoCo's world) and the floor's rotation in the true one (simhost/floor.py)."""
    in_floor = np.empty(9)
    mujoco.mju_quat2Mat(in_floor, quaternion_wxyz)
    return roll_pitch(floor_rotation @ in_floor.reshape(3, 3))


def contacts(
    model: mujoco.MjModel, data: mujoco.MjData, owners: dict[str, Array]
) -> tuple[set[int], dict[str, Array]]:
    """MuJoCo's contacts at once: the geoms in contact now, and each robot's true centre of
    pressure (x, y), world frame, from the contact forces on its bodies (`owners`: role → a
    mask over body ids; NaN when nothing touches it). With elliptic cones a contact's first
    three constraint forces are its force in its own frame (what mj_contactForce gives)."""
    n = data.ncon
    if n == 0:
        return set(), {role: np.full(2, np.nan) for role in owners}
    found = data.contact
    geoms = np.stack([found.geom1[:n], found.geom2[:n]])
    touching = set(np.unique(geoms).tolist())
    bodies = model.geom_bodyid[geoms]
    if model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and np.all(found.dim[:n] >= 3):
        rows = found.efc_address[:n, None] + np.arange(3)
        local = data.efc_force[rows]  # (n, 3)
    else:
        local = np.zeros((n, 3))
        force = np.zeros(6)
        for i in range(n):
            mujoco.mj_contactForce(model, data, i, force)
            local[i] = force[:3]
    frames = found.frame[:n].reshape(n, 3, 3)
    f = np.einsum("nji,nj->ni", frames, local)  # frameᵀ · local: the world-frame force
    p = found.pos[:n]
    moments = np.stack(
        [f[:, 2], p[:, 1] * f[:, 2] - p[:, 2] * f[:, 1], p[:, 2] * f[:, 0] - p[:, 0] * f[:, 2]],
        axis=1,
    )
    cops = {}
    for role, mask in owners.items():
        mine = mask[bodies[0]] | mask[bodies[1]]
        fz, mx, my = moments[mine].sum(axis=0).tolist()
        cops[role] = np.full(2, np.nan) if fz <= 1e-9 else np.array([-my / fz, mx / fz])
    return touching, cops


def sole_corners_on_floor(
    model: mujoco.MjModel, data: mujoco.MjData, soles: tuple[int, ...], touching: set[int]
) -> Array:
    """(n, 2) the bottom corners of the sole geoms that touch something now, world frame (the
    support polygon is their hull)."""
    down = [geom for geom in soles if geom in touching]
    if not down:
        return np.zeros((0, 2))
    hx, hy, hz = model.geom_size[down].T[:, :, None]  # (n, 1) each
    signs = np.array([(1, 1), (1, -1), (-1, 1), (-1, -1)], dtype=float)
    local = np.stack(  # (n, 4, 3): each sole box's bottom corners in its frame
        [signs[None, :, 0] * hx, signs[None, :, 1] * hy, -hz * np.ones((1, 4))], axis=2
    )
    frames = data.geom_xmat[down].reshape(-1, 3, 3)
    world = data.geom_xpos[down][:, None, :] + np.einsum("nij,ncj->nci", frames, local)
    return world[:, :, :2].reshape(-1, 2)
