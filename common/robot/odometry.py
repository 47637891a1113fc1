"""Leg odometry: where each foot stands, from the legs' forward kinematics in double support.

A foot lands off its plan by a fraction of a millimetre (the servos' lag and give). A body
that places its CoM from the plan's feet does not see it, and one that puts its next foot a
planned step from the misplaced one carries the error on: over the paper's walk the
follower's feet went 4.6 mm beyond their plan, one landing at a time, where no estimate saw
it (docs/physics.md). Here each landing is measured in double support, by both legs' FK from
the sole that stood through the step before, turned by that sole's yaw (the gyro's yaw rate
integrated, and the sole's yaw under the torso by FK). A foot on the ground is then taken
where it was measured — the CoM placed from it, the ZMP measured on it, the IK aimed at it —
and a swing foot travels from where it stood to where the plan puts it, so the errors do not
add up. A sole that creeps while both feet stand is taken as the landed one's error; one that
creeps alone carrying the body is not seen (no encoder sees it).
"""

from __future__ import annotations

import math

import numpy as np

from common.control.lipm import Array
from common.robot.body import both_soles_loaded
from common.robot.model import BodyPose
from common.robot.nao import SIDE_NAMED, SIDES, Side

MEASURE_FILTER = 0.1  # per tick: the landing's measurement low-passed over double support


def sole_in_sole(stance: Side, other: Side, pose: BodyPose) -> Array:
    """(x, y) of the `other` sole in the `stance` sole's frame, and the stance sole's yaw under
    the torso (rad): (3,), from both legs' FK (the measured angles' pose)."""
    return np.array(_sole_in_sole(stance, other, pose))


def _sole_in_sole(stance: Side, other: Side, pose: BodyPose) -> tuple[float, float, float]:
    """sole_in_sole on plain floats: Rᵀ·(o_other − o_stance) written out."""
    r, (sx, sy, sz) = pose.sole_floats(stance)
    ox, oy, oz = pose.sole_floats(other)[1]
    dx, dy, dz = ox - sx, oy - sy, oz - sz
    return (
        r[0] * dx + r[3] * dy + r[6] * dz,
        r[1] * dx + r[4] * dy + r[7] * dz,
        math.atan2(r[3], r[0]),
    )


class FootOdometry:
    """Each foot's offset (x, y) from its planned place, in the robot's frame."""

    def __init__(self) -> None:
        self.offsets: dict[Side, Array] = {side: np.zeros(2) for side in SIDES}
        self.torso_yaw_rad = 0.0  # the gyro's yaw rate integrated
        self._lifted_from: Array = np.zeros(2)  # the swinging foot's offset at lift-off
        self._swinging: Side | None = None
        self._stood: Side | None = None  # the foot that stood through the last single support

    def update(
        self,
        support: str,
        planned: dict[Side, Array],
        pose: BodyPose,
        loads: dict[Side, float],
        yaw_rate_rps: float,
        ts_s: float,
    ) -> None:
        """One tick: in single support the swing foot is sent to its planned landing; in
        double support after a step, with both feet loaded (each a quarter of the weight:
        both_soles_loaded), the landed foot is measured."""
        self.torso_yaw_rad += ts_s * yaw_rate_rps
        stance = SIDE_NAMED.get(support)  # None: double support
        if stance is not None:
            swing = stance.other
            if self._swinging is not swing:
                self._swinging, self._stood = swing, swing.other
                self._lifted_from = self.offsets[swing].copy()
                self.offsets[swing] = np.zeros(2)  # aimed at its planned place
            return
        self._swinging = None
        if self._stood is None or not both_soles_loaded(loads):
            return
        stood, landed = self._stood, self._stood.other
        x, y, sole_yaw = _sole_in_sole(stood, landed, pose)
        yaw = self.torso_yaw_rad + sole_yaw
        c, s = math.cos(yaw), math.sin(yaw)
        sx, sy = x * c - y * s, x * s + y * c
        px, py, _ = planned[stood].tolist()
        qx, qy, _ = planned[landed].tolist()
        (ax, ay), (bx, by) = self.offsets[stood].tolist(), self.offsets[landed].tolist()
        mx, my = px + ax + sx - qx, py + ay + sy - qy
        self.offsets[landed] = np.array(
            [bx + MEASURE_FILTER * (mx - bx), by + MEASURE_FILTER * (my - by)]
        )

    def feet(
        self, planned: dict[Side, Array], swing: Side | None, travel: float
    ) -> dict[Side, tuple[float, float, float]]:
        """The feet (x, y, z): planned, moved by their offsets; the swing foot's offset goes
        from its lift-off value (`travel` 0) to none (1: landed where planned)."""
        out = {}
        for side, xyz in planned.items():
            if side is swing and self._swinging is side:
                ox, oy = ((1.0 - travel) * self._lifted_from).tolist()
            else:
                ox, oy = self.offsets[side].tolist()
            x, y, z = xyz.tolist()
            out[side] = (x + ox, y + oy, z + 0.0)
        return out
