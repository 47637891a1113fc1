"""What single support changes in the IK's aims for the swing leg.

- The swing foot rides the stance leg's measured error (`swing_sag_compensation`): the stance
  sole's position in the torso frame as sensed less where the sent targets put it, low-passed
  (SAG_FILTER_S). The servos give under the body's weight (the torso rides lower, and a swing
  foot placed from the plan would land early and short) and lag behind its lateral sway.
- The CoM moves against that error's lateral part, along the torso's y
  (`lateral_lag_feedback`). Both are turned from the torso frame into the robot frame by the
  torso's yaw in it (the yawed IK's; 0 on a straight walk).
- A swing foot that meets the floor before its plan lands it is held there (EarlyTouchdown).
- The swing sole is kept parallel to the floor under the torso's measured tilt against it
  (`swing_level`; FloorTilt).

All of it needs the stabiliser (common/robot/stabiliser.py); BodyControl asks for it tick by
tick.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from common.control.lipm import Array
from common.protocol.messages import Sensors
from common.robot.body_estimates import low_passed
from common.robot.floor_tilt import FloorTilt
from common.robot.leg_ik import Mat3, Vec3
from common.robot.model import BodyPose
from common.robot.nao import Side
from common.robot.stabiliser import StabiliserConfig
from common.robot.touchdown import EarlyTouchdown

SAG_FILTER_S = 0.03  # low-pass of the stance leg's sag


class SentPose:
    """The pose of targets sent, its frames computed when first read (only the stance error
    reads them, in single support: most ticks never do)."""

    def __init__(self) -> None:
        self._pose = BodyPose()
        self._targets: list[float] | None = None
        self._posed = True

    def send(self, targets: list[float]) -> None:
        self._targets, self._posed = targets, False

    @property
    def targets(self) -> list[float] | None:
        """The targets sent (None before the first)."""
        return self._targets

    def pose(self) -> BodyPose:
        """The targets' pose (frames; no CoM)."""
        if not self._posed and self._targets is not None:
            self._pose.set(self._targets, com=False)
            self._posed = True
        return self._pose


class SwingAims:
    """The swing leg's share of the IK's aims (module docstring), with what it keeps from tick
    to tick: the stance error's low-pass and the touchdown's hold."""

    def __init__(self, ts_s: float) -> None:
        self.ts_s = ts_s
        self.sag: Array = np.zeros(3)
        self.touchdown = EarlyTouchdown()

    def stance_error(
        self, config: StabiliserConfig, measured: BodyPose, sent: SentPose, stance: Side
    ) -> Array:
        """(3,) the stance sole's error in the torso frame, low-passed; zero with neither
        `swing_sag_compensation` nor `lateral_lag_feedback`."""
        if config.swing_sag_compensation <= 0 and config.lateral_lag_feedback <= 0:
            return np.zeros(3)
        sensed, commanded = measured.sole(stance)[1], sent.pose().sole(stance)[1]
        self.sag = low_passed(self.sag, sensed - commanded, self.ts_s, SAG_FILTER_S)
        return self.sag

    @staticmethod
    def follow(
        config: StabiliserConfig,
        error: Sequence[float],
        yaw_rad: float,
        foot: Vec3,
        com: tuple[float, float],
    ) -> tuple[Vec3, tuple[float, float]]:
        """The swing foot's and the CoM's aims (robot frame) moved by the stance leg's error
        (torso frame), turned by the torso's yaw."""
        ex, ey, ez = error
        share, lag = config.swing_sag_compensation, config.lateral_lag_feedback
        lx, ly = 0.0, ey  # its lateral part, along the torso's y
        if yaw_rad:  # into the robot frame the targets are in
            c, s = math.cos(yaw_rad), math.sin(yaw_rad)
            ex, ey, lx, ly = c * ex - s * ey, s * ex + c * ey, -s * ly, c * ly
        x, y, z = foot
        tx, ty = com
        return (x + share * ex, y + share * ey, z + share * ez), (tx - lag * lx, ty - lag * ly)

    def land(self, swing: Side, foot: Vec3, sensors: Sensors, coming_down: bool) -> Vec3:
        """The swing foot's aim once its sole's load says it met the floor (EarlyTouchdown)."""
        fsr = sensors.fsr_left if swing is Side.LEFT else sensors.fsr_right
        return self.touchdown.target(swing, foot, sum(fsr), coming_down)

    @staticmethod
    def level(
        floor: FloorTilt, sensors: Sensors, share: float, swing: Side | None
    ) -> dict[Side, Mat3] | None:
        """The swing sole's turn in the torso frame that keeps it parallel to the floor (`share`
        of the torso's tilt against it); None in double support or when off."""
        if share <= 0 or swing is None:
            return None
        return {swing: floor.level_turn(sensors.torso_angle, share)}
