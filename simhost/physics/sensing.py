"""What the MuJoCo world's sensors read, and what it knows that no sensor reads: the soles'
FSRs, the IMU, the contacts' true centre of pressure and the soles on the floor."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt
import scipy.optimize  # noqa: F401  fsr_readings's least squares: loaded with the world

from common.control.lipm import Array
from common.robot.body import sole_shares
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
    side: Side, quarter_loads: Sequence[float], cop_noise_m: Array | None = None
) -> tuple[float, float, float, float]:
    """A sole's four FSR readings (FSR_ORDER) from the normal loads on its quarters (with
    `cop_noise_m`, the centre of pressure they read that far off: [world] zmp_noise_std_m).

    MuJoCo puts a box's contact forces at its corners, so a quarter's load acts at its corner
    of the sole, not at its FSR: read as-is the FSRs would see the centre of pressure move
    only (FSR spacing / sole length ≈ 0.64) as far as it does. The sole's load and true centre
    of pressure are taken from the corners and spread over the four FSRs by their bilinear
    coordinates (fsr_shares): exact inside the FSRs' quadrilateral; outside it (the foot
    rolling on an edge beyond its FSRs) the FSRs read the non-negative shares nearest to it
    (common/robot/body.py sole_shares: the least squares of the CoP and the sum), as a real
    sole's FSRs can only read a centre of pressure between them. sole_shares imports its
    solver (scipy.optimize, ≥ 0.2 s) when first called; this module imports it with the
    world, so that no tick of a run waits for it."""
    f0, f1, f2, f3 = (float(f) for f in quarter_loads)
    total = f0 + f1 + f2 + f3
    if total <= 0.0:
        return (0.0, 0.0, 0.0, 0.0)
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = _CORNERS[side]
    x = (f0 * x0 + f1 * x1 + f2 * x2 + f3 * x3) / total
    y = (f0 * y0 + f1 * y1 + f2 * y2 + f3 * y3) / total
    if cop_noise_m is not None:
        x, y = x + float(cop_noise_m[0]), y + float(cop_noise_m[1])
    shares = fsr_shares(side, x, y)
    if shares is None:
        shares = tuple(sole_shares(side, np.array([x, y])).tolist())
    a, b, c, e = shares
    return (a * total, b * total, c * total, e * total)


_FORCE_ROWS = np.arange(3)  # a contact's normal and tangential constraint forces
INSIDE_TOLERANCE = 1e-12  # bilinear coordinates this far beyond [0, 1] are on the edge
_CORNERS = {side: tuple(tuple(c) for c in sole_corners(side).tolist()) for side in Side}


def _quadrilateral(side: Side) -> tuple[float, ...]:
    """The FSRs' quadrilateral as fsr_shares walks it: (x, y) of the rear inner, front inner,
    rear outer and front outer FSR, then the edges front − rear (inner, outer) and outer −
    inner (rear, front), each (x, y)."""
    f = dict(zip(FSR_ORDER, fsr_positions(side), strict=True))
    inner, outer = (
        (("RR", "FR"), ("RL", "FL")) if side is Side.LEFT else (("RL", "FL"), ("RR", "FR"))
    )
    (rix, riy), (fix, fiy) = (f[n] for n in inner)
    (rox, roy), (fox, foy) = (f[n] for n in outer)
    corners = (rix, riy, fix, fiy, rox, roy, fox, foy)
    edges = (fix - rix, fiy - riy, fox - rox, foy - roy, rox - rix, roy - riy, fox - fix, foy - fiy)
    return tuple(float(v) for v in corners + edges)


_QUADRILATERAL = {side: _quadrilateral(side) for side in Side}


def fsr_shares(side: Side, x_m: float, y_m: float) -> tuple[float, float, float, float] | None:
    """(4,) the FSRs' shares (FSR_ORDER) of a load at (x, y) in the ankle frame: the point's
    bilinear coordinates (u front–back, v inner–outer) in the FSRs' quadrilateral, found by
    Newton's method (exact to 1e-13 m); the shares sum to 1 and put the load's centre there.
    None for a point outside the quadrilateral."""
    rix, riy, fix, fiy, rox, roy, fox, foy, iux, iuy, oux, ouy, rvx, rvy, fvx, fvy = _QUADRILATERAL[
        side
    ]
    u, v = 0.5, 0.5
    for _ in range(8):
        w00, w10, w01, w11 = (1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v
        ex = w00 * rix + w10 * fix + (w01 * rox + w11 * fox) - x_m
        ey = w00 * riy + w10 * fiy + (w01 * roy + w11 * foy) - y_m
        if abs(ex) < 1e-13 and abs(ey) < 1e-13:
            break
        dxu, dyu = (1 - v) * iux + v * oux, (1 - v) * iuy + v * ouy
        dxv, dyv = (1 - u) * rvx + u * fvx, (1 - u) * rvy + u * fvy
        det = dxu * dyv - dxv * dyu
        u -= (ex * dyv - ey * dxv) / det
        v -= (ey * dxu - ex * dyu) / det
    if not (-INSIDE_TOLERANCE <= u <= 1 + INSIDE_TOLERANCE) or not (
        -INSIDE_TOLERANCE <= v <= 1 + INSIDE_TOLERANCE
    ):
        return None
    u, v = min(max(u, 0.0), 1.0), min(max(v, 0.0), 1.0)
    outer_front, inner_front, outer_rear, inner_rear = (
        u * v,
        u * (1 - v),
        (1 - u) * v,
        (1 - u) * (1 - v),
    )
    if side is Side.LEFT:  # the outer edge is +y: FL, RL
        return (outer_front, inner_front, outer_rear, inner_rear)
    return (inner_front, outer_front, inner_rear, outer_rear)


def imu_roll_pitch(quaternion_wxyz: Sequence[float], floor_rotation: Array) -> tuple[float, float]:
    """The IMU's roll and pitch against the true vertical, from its orientation in the floor's
    frame (MuJoCo's world) and the floor's rotation in the true one (simhost/floor.py): those
    of common/robot/body.py roll_pitch, from the third row of floor · R(q) alone."""
    w, x, y, z = quaternion_wxyz
    f0, f1, f2 = floor_rotation[2].tolist()
    r20 = f0 * (1 - 2 * (y * y + z * z)) + f1 * 2 * (x * y + w * z) + f2 * 2 * (x * z - w * y)
    r21 = f0 * 2 * (x * y - w * z) + f1 * (1 - 2 * (x * x + z * z)) + f2 * 2 * (y * z + w * x)
    r22 = f0 * 2 * (x * z + w * y) + f1 * 2 * (y * z - w * x) + f2 * (1 - 2 * (x * x + y * y))
    return math.atan2(r21, r22), math.asin(min(max(-r20, -1.0), 1.0))


@dataclass(frozen=True)
class ContactFrame:
    """A tick's contacts and soles as MuJoCo left them, copied raw (cheap on the tick path;
    ContactReader derives the centres of pressure and the soles on the floor from them)."""

    geoms: Array  # (n, 2) the geoms in each contact
    position_m: Array  # (n, 3) world frame
    frame: Array  # (n, 9) each contact's frame, rows: normal, tangents
    local_force_n: Array  # (n, 3) its force in its own frame
    sole_position_m: Array  # (s, 3) every robot's sole geoms, ContactReader.soles order
    sole_frame: Array  # (s, 9)


class ContactReader:
    """What MuJoCo's contacts say of each robot: its true centre of pressure (world frame,
    from the contact forces on its bodies) and the bottom corners of its soles that touch
    something (its true support polygon is their hull). `read` copies a tick's contacts;
    the rest works on many ticks at once."""

    def __init__(
        self, model: mujoco.MjModel, owners: dict[str, Array], soles: dict[str, tuple[int, ...]]
    ) -> None:
        self.model = model
        self.roles = list(owners)
        body_robot = np.full(model.nbody, -1)
        for i, role in enumerate(self.roles):
            body_robot[owners[role]] = i
        self.geom_robot = body_robot[model.geom_bodyid]  # (ngeom,) the robot owning a geom, -1
        self.soles = np.array([g for role in self.roles for g in soles[role]])
        self.sole_robot = self.geom_robot[self.soles]
        # With elliptic cones and no contact of dimension < 3 a contact's first three
        # constraint forces are its force in its own frame (what mj_contactForce gives).
        self.elliptic = (
            model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
            and model.npair == 0
            and int(model.geom_condim.min()) >= 3
        )
        hx, hy, hz = model.geom_size[self.soles].T[:, :, None]  # (s, 1) each
        signs = np.array([(1, 1), (1, -1), (-1, 1), (-1, -1)], dtype=float)
        self._corners_local = np.stack(  # (s, 4, 3): each sole box's bottom corners, own frame
            [signs[None, :, 0] * hx, signs[None, :, 1] * hy, -hz * np.ones((1, 4))], axis=2
        )

    def read(self, data: mujoco.MjData) -> ContactFrame:
        n = data.ncon
        found = data.contact
        if self.elliptic:
            local = data.efc_force[found.efc_address[:n, None] + _FORCE_ROWS]
        else:
            local = np.zeros((n, 3))
            force = np.zeros(6)
            for i in range(n):
                mujoco.mj_contactForce(self.model, data, i, force)
                local[i] = force[:3]
        return ContactFrame(
            found.geom[:n].copy(),
            found.pos[:n].copy(),
            found.frame[:n].copy(),
            local,
            data.geom_xpos[self.soles],
            data.geom_xmat[self.soles],
        )

    def centres_of_pressure(self, frames: Sequence[ContactFrame]) -> Array:
        """(ticks, robots, 2): each robot's true centre of pressure (x, y), world frame, tick by
        tick (NaN when nothing touches it): the point about which its contact forces have no
        moment about x and y."""
        out = np.full((len(frames), len(self.roles), 2), np.nan)
        tick, geoms = _contacts_by_tick(frames)
        if not len(tick):
            return out
        p = np.concatenate([f.position_m for f in frames])
        frame = np.concatenate([f.frame for f in frames]).reshape(-1, 3, 3)
        local = np.concatenate([f.local_force_n for f in frames])
        f = np.einsum("nji,nj->ni", frame, local)  # frameᵀ · local: the world-frame force
        fx, fy, fz = f.T
        moments = (fz, p[:, 1] * fz - p[:, 2] * fy, p[:, 2] * fx - p[:, 0] * fz)
        owner = self.geom_robot[geoms]  # (n, 2)
        for i in range(len(self.roles)):
            mine = (owner[:, 0] == i) | (owner[:, 1] == i)
            load, mx, my = (
                np.bincount(tick[mine], weights=m[mine], minlength=len(frames)) for m in moments
            )
            loaded = load > 1e-9
            out[loaded, i, 0] = -my[loaded] / load[loaded]
            out[loaded, i, 1] = mx[loaded] / load[loaded]
        return out

    def soles_on_floor(self, frames: Sequence[ContactFrame], role: str) -> list[Array]:
        """Per tick, (n, 2): the bottom corners (world x, y) of the robot's sole geoms that
        touch something."""
        if not frames:
            return []
        mine = self.sole_robot == self.roles.index(role)
        position = np.stack([f.sole_position_m for f in frames])[:, mine]  # (T, s, 3)
        rotation = np.stack([f.sole_frame for f in frames])[:, mine].reshape(len(frames), -1, 3, 3)
        corners = (
            position[:, :, None, :2]
            + np.einsum("tsij,scj->tsci", rotation, self._corners_local[mine])[..., :2]
        )
        soles = self.soles[mine]
        slot = np.full(self.model.ngeom, -1)  # a geom → its place among the robot's soles
        slot[soles] = np.arange(len(soles))
        down = np.zeros((len(frames), len(soles)), dtype=bool)  # (T, s) the soles touching
        tick, geoms = _contacts_by_tick(frames)
        for column in geoms.T:
            touching = slot[column] >= 0
            down[tick[touching], slot[column[touching]]] = True
        return [corners[t, down[t]].reshape(-1, 2) for t in range(len(frames))]


def _contacts_by_tick(
    frames: Sequence[ContactFrame],
) -> tuple[npt.NDArray[np.integer[Any]], npt.NDArray[np.integer[Any]]]:
    """Every contact of the frames at once: (n,) the tick of each, (n, 2) its geoms."""
    counts = [len(f.geoms) for f in frames]
    tick = np.repeat(np.arange(len(frames)), counts)
    geoms = np.concatenate([f.geoms for f in frames]) if frames else np.zeros((0, 2), dtype=int)
    return tick, geoms.reshape(-1, 2)
