"""What one tick's sensors say of the body, as pure functions of them and of the robot's own
model: the soles' ZMP from the FSRs, the whole-body CoM placed from the loaded soles, the ZMP
shift of a load held in the hands, and that load as the arms' servos read it.

common/robot/body_control.py calls them once per tick (its `measure`); they hold no state but
`HeldLoad`'s low-pass."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from common.control.gait import lateral_offset_m
from common.control.lipm import Array
from common.protocol.messages import Sensors
from common.robot.body import fsr_sites_world
from common.robot.hand_load import SHOULDER_PITCH, hand_load_kg
from common.robot.model import BodyPose
from common.robot.nao import SIDES, Side

LOADED_N = 1.0  # a sole carrying less than this does not locate the body
AIRBORNE_N = 1.0  # soles carrying less than this in all: the robot is not on the ground
LOAD_FILTER_S = 0.03  # low-pass of the load the arms' servos read
LOAD_LIMIT_KG = (-1.0, 5.0)  # a read load outside this is clipped (a collision, a fall)
FSR_SITES = {  # each sole's four FSR sites (x, y) in its ankle frame, as plain floats
    side: tuple((float(x), float(y)) for x, y in fsr_sites_world(side, np.zeros(2)))
    for side in SIDES
}


def _sites(side: Side, yaw_rad: float) -> tuple[tuple[float, float], ...]:
    """A sole's four FSR sites (x, y) about its ankle, turned with the foot."""
    if not yaw_rad:
        return FSR_SITES[side]
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return tuple((c * x - s * y, s * x + c * y) for x, y in FSR_SITES[side])


def soles_zmp(
    sensors: Sensors, feet: Mapping[Side, Sequence[float]], yaws: Mapping[Side, float]
) -> Array | None:
    """The ZMP the soles measure: Σ fᵢ·rᵢ / Σ fᵢ over every FSR, each sole's sensors where
    its foot stood (ankle (x, y), yaw) at the FSRs' tick; None when the soles carry less
    than AIRBORNE_N."""
    total = mx = my = 0.0
    for side, forces in ((Side.LEFT, sensors.fsr_left), (Side.RIGHT, sensors.fsr_right)):
        ax, ay, _ = feet[side]
        for (sx, sy), force in zip(_sites(side, yaws[side]), forces, strict=True):
            f = force if force > 0.0 else 0.0
            total += f
            mx += f * (sx + ax)
            my += f * (sy + ay)
    if total < AIRBORNE_N:
        return None
    return np.array([mx / total, my / total])


def load_zmp_shift(
    pose: BodyPose, load_kg: float, com_in_torso: Array, torso_yaw_rad: float = 0.0
) -> Array:
    """(2,) how far a load held in the hands (load_kg shared by both, hanging still) moves the
    ZMP from the body's own: m_L·(x_hands − x_CoM) / (M + m_L), torso upright, in the robot's
    frame: the torso-frame lever turned by the torso's yaw in it (the yawed IK's); a
    negative load: the hands pushed up, the shift points back."""
    if load_kg == 0:
        return np.zeros(2)
    (lx, ly, _), (rx, ry, _) = (pose.hand(side).tolist() for side in SIDES)
    cx, cy, _ = com_in_torso.tolist()
    share = load_kg / (pose.total_mass_kg + load_kg)
    return turned_xy(torso_yaw_rad, share * ((lx + rx) / 2 - cx), share * ((ly + ry) / 2 - cy))


def turned_xy(yaw_rad: float, x: float, y: float) -> Array:
    """(2,) the vector (x, y) turned by yaw_rad about z."""
    if not yaw_rad:
        return np.array([x, y])
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([c * x - s * y, s * x + c * y])


def com_from_soles(
    pose: BodyPose,
    com_in_torso: Array,
    feet: Mapping[Side, Sequence[float]],
    yaws: Mapping[Side, float],
    loads: Mapping[Side, float],
    stance: Side,
) -> Array:
    """The whole-body CoM (x, y) in the robot's frame from the sensed pose, given its place in
    the torso frame and each sole's FSR load (N): from each loaded sole, flat where its foot
    stands (turned by its yaw), weighted by its load; from the `stance` sole alone when
    neither carries LOADED_N."""
    if loads[Side.LEFT] < LOADED_N and loads[Side.RIGHT] < LOADED_N:
        loads = {side: float(side is stance) for side in SIDES}
    weights = {side: max(load, 0.0) if load >= LOADED_N else 0.0 for side, load in loads.items()}
    total = weights[Side.LEFT] + weights[Side.RIGHT]
    cx, cy, cz = com_in_torso.tolist()
    x = y = 0.0
    for side, weight in weights.items():
        if weight > 0:
            (r00, r01, _, r10, r11, _, r20, r21, _), (ox, oy, oz) = pose.sole_floats(side)
            dx, dy, dz = cx - ox, cy - oy, cz - oz
            # the torso placed from the flat sole: CoM = foot + Rz(ψ)·Rᵀ·(c − p), the sole
            # turned ψ in the robot frame
            lx, ly = r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz
            if yaws[side]:
                c, s = math.cos(yaws[side]), math.sin(yaws[side])
                lx, ly = c * lx - s * ly, s * lx + c * ly
            share = weight / total
            fx, fy, _ = feet[side]
            x += share * (fx + lx)
            y += share * (fy + ly)
    return np.array([x, y])


class HeldLoad:
    """The load the hands hold as the arms' servos read it (hand_load_kg: the shoulders'
    tracking error against the targets sent), clipped and low-passed over LOAD_FILTER_S."""

    def __init__(self, ts_s: float) -> None:
        self.ts_s = ts_s
        self._previous: Sequence[float] | None = None
        self._held_kg: float | None = None

    def read(
        self, angles: Sequence[float], targets: Sequence[float] | None, pose: BodyPose
    ) -> float | None:
        """This tick's reading (None until two ticks' angles and a target are known). Once
        per tick: it keeps the angles for the next tick's rates."""
        previous, self._previous = self._previous, angles
        if previous is None or targets is None:
            return None
        rates = [0.0] * len(angles)
        for i in SHOULDER_PITCH.values():  # all the reading needs of the rates
            rates[i] = (angles[i] - previous[i]) / self.ts_s
        read = hand_load_kg(angles, targets, rates, pose)
        read = min(max(read, LOAD_LIMIT_KG[0]), LOAD_LIMIT_KG[1])
        alpha = self.ts_s / (self.ts_s + LOAD_FILTER_S)
        held = read if self._held_kg is None else self._held_kg + alpha * (read - self._held_kg)
        self._held_kg = held
        return held

    def kg(
        self,
        angles: Sequence[float],
        targets: Sequence[float] | None,
        pose: BodyPose,
        planned_kg: float,
    ) -> float:
        """What the hands hold: this tick's reading, or the plan's load until it starts."""
        read = self.read(angles, targets, pose)
        return planned_kg if read is None else read


def low_passed(value: Array, sample: Array, ts_s: float, filter_s: float) -> Array:
    """One tick of a first-order low-pass of time constant `filter_s` towards `sample`."""
    alpha = ts_s / (ts_s + filter_s)
    return np.asarray(value + alpha * (sample - value))


def feet_points(
    feet: Mapping[Side, Sequence[float]],
    yaws: Mapping[Side, float],
    inset_m: float,
    load_shift: tuple[float, float],
) -> tuple[dict[Side, tuple[float, float]], dict[Side, tuple[float, float]]]:
    """Each foot's ankle (x, y) and its ZMP point (inset along the foot's own lateral axis,
    moved by the held load's shift: the stabiliser works on the soles' ZMP)."""
    sx, sy = load_shift
    ankles: dict[Side, tuple[float, float]] = {}
    feet_zmp: dict[Side, tuple[float, float]] = {}
    for side in SIDES:
        x, y, _ = feet[side]
        ankles[side] = (x, y)
        if yaws[side]:
            ix, iy = lateral_offset_m(yaws[side], side.sign * inset_m).tolist()
            feet_zmp[side] = (x - ix + sx, y - iy + sy)
        else:
            feet_zmp[side] = (x + sx, y - side.sign * inset_m + sy)
    return ankles, feet_zmp


def extrapolated(
    offsets: Sequence[tuple[float, float, float]], last: tuple[float, float, float] | None
) -> tuple[float, float, float] | None:
    """The CoM's offset in the torso frame a tick on, extrapolated from its last three (it
    moves smoothly with the legs): the IK's first guess (`last` until there are three)."""
    if len(offsets) < 3:
        return last
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = offsets
    return (3 * (c0 - b0) + a0, 3 * (c1 - b1) + a1, 3 * (c2 - b2) + a2)
