"""The floor's tilt under a robot, from its IMU and its legs (robot-side: no simulator).

While both soles carry weight they lie flat on the floor, so each sole's orientation — the
torso's (the IMU's roll and pitch) composed with the leg's forward kinematics — is the floor's.
The estimate is that, averaged over both soles and low-passed, updated in double support only
and held through single support. The stabiliser levels the swing sole against this floor, not
against the horizon: on a sloped floor the torso's measured tilt is mostly the floor's, and a
sole turned to the horizon lands on its heel or toe.
"""

from __future__ import annotations

import math

import numpy as np

from common.control.lipm import Array
from common.robot.body import both_soles_loaded
from common.robot.leg_ik import Mat3
from common.robot.model import BodyPose
from common.robot.nao import SIDES, Side

FLOOR_FILTER_S = 0.5  # low-pass of the double-support samples


class FloorTilt:
    """Roll and pitch (rad) of the floor under the robot against the true vertical."""

    def __init__(self, ts_s: float, filter_s: float = FLOOR_FILTER_S) -> None:
        self.alpha = ts_s / (ts_s + filter_s)
        self._roll, self._pitch = 0.0, 0.0

    @property
    def roll_pitch(self) -> Array:
        """The estimate (2,): roll, pitch."""
        return np.array([self._roll, self._pitch])

    def update(
        self,
        torso_angle: tuple[float, float],
        pose: BodyPose,
        loads_n: dict[Side, float],
    ) -> None:
        """One tick's IMU roll and pitch, the measured angles' pose and each sole's FSR load
        (N)."""
        if not both_soles_loaded(loads_n):
            return
        roll, pitch = torso_angle
        # the third row of the torso's rotation Ry(pitch)·Rx(roll): all a tilt needs
        cp = math.cos(pitch)
        up = (-math.sin(pitch), cp * math.sin(roll), cp * math.cos(roll))
        u0, u1, u2 = up
        rolls, pitches = 0.0, 0.0
        for side in SIDES:
            r = pose.sole_floats(side)[0]
            row0 = u0 * r[0] + u1 * r[3] + u2 * r[6]
            row1 = u0 * r[1] + u1 * r[4] + u2 * r[7]
            row2 = u0 * r[2] + u1 * r[5] + u2 * r[8]
            rolls += math.atan2(row1, row2)
            pitches += math.asin(min(max(-row0, -1.0), 1.0))
        self._roll += self.alpha * (rolls / 2 - self._roll)
        self._pitch += self.alpha * (pitches / 2 - self._pitch)

    def torso_against_floor(self, torso_angle: tuple[float, float]) -> tuple[float, float]:
        """The torso's roll and pitch against the floor (the IMU's, less the floor's tilt):
        those of Fᵀ·T, F and T the floor's and the torso's Ry(pitch)·Rx(roll); its third row
        is F's third column (sp·cr, −sr, cp·cr) times T."""
        fr, fp = self._roll, self._pitch
        f0, f1, f2 = math.sin(fp) * math.cos(fr), -math.sin(fr), math.cos(fp) * math.cos(fr)
        tr, tp = torso_angle
        cr, sr, cp, sp = math.cos(tr), math.sin(tr), math.cos(tp), math.sin(tp)
        row0 = f0 * cp - f2 * sp
        row1 = f0 * sp * sr + f1 * cr + f2 * cp * sr
        row2 = f0 * sp * cr - f1 * sr + f2 * cp * cr
        return math.atan2(row1, row2), math.asin(min(max(-row0, -1.0), 1.0))

    def level_turn(self, torso_angle: tuple[float, float], share: float) -> Mat3:
        """The sole's turn in the torso frame (row-major) that keeps it parallel to the floor
        under the torso's measured tilt against it (`share` of it: stabiliser `swing_level`):
        (Ry(pitch)·Rx(roll))ᵀ of the tilt."""
        roll, pitch = self.torso_against_floor(torso_angle)
        ca, sa = math.cos(share * roll), math.sin(share * roll)
        cb, sb = math.cos(share * pitch), math.sin(share * pitch)
        return (cb, 0.0, -sb, sb * sa, ca, cb * sa, sb * ca, -sa, cb * ca)
