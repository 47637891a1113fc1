"""The floor's tilt under a robot, from its IMU and its legs (robot-side: no simulator).

While both soles carry weight they lie flat on the floor, so each sole's orientation — the
torso's (the IMU's roll and pitch) composed with the leg's forward kinematics — is the floor's.
The estimate is that, averaged over both soles and low-passed, updated in double support only
and held through single support. The stabiliser levels the swing sole against this floor, not
against the horizon: on a sloped floor the torso's measured tilt is mostly the floor's, and a
sole turned to the horizon lands on its heel or toe.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.control.lipm import Array
from common.robot.body import both_soles_loaded, roll_pitch, split_joints, torso_rotation
from common.robot.kinematics import leg_fk
from common.robot.nao import Side

FLOOR_FILTER_S = 0.5  # low-pass of the double-support samples


class FloorTilt:
    """Roll and pitch (rad) of the floor under the robot against the true vertical."""

    def __init__(self, ts_s: float, filter_s: float = FLOOR_FILTER_S) -> None:
        self.alpha = ts_s / (ts_s + filter_s)
        self.roll_pitch = np.zeros(2)

    def update(
        self,
        torso_angle: tuple[float, float],
        joint_angles: Sequence[float] | Array,
        loads_n: dict[Side, float],
    ) -> None:
        """One tick's IMU roll and pitch, joint angles and each sole's FSR load (N)."""
        if not both_soles_loaded(loads_n):
            return
        torso = torso_rotation(*torso_angle)
        legs = split_joints(joint_angles)
        sample = np.mean(
            [roll_pitch(torso @ leg_fk(side, legs[f"{side.value}_leg"])[:3, :3]) for side in Side],
            axis=0,
        )
        self.roll_pitch += self.alpha * (sample - self.roll_pitch)

    def torso_against_floor(self, torso_angle: tuple[float, float]) -> tuple[float, float]:
        """The torso's roll and pitch against the floor (the IMU's, less the floor's tilt)."""
        floor = torso_rotation(*self.roll_pitch)
        return roll_pitch(floor.T @ torso_rotation(*torso_angle))
