"""A cart-table plant with the mismatches a real NAO has against its controller's model.

The plant moves its CoM by the commanded jerk (a position-controlled robot follows its CoM
target) and reports the ZMP its own physics gives: true CoM height, an unmodelled ZMP offset
(e.g. a load held at the hands), a sloped floor, pushes, and FSR noise (on its one contact's
centre of pressure: a cart-table has one sole), under standard gravity whatever the
controllers' model says.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from common.control.formation import Pose2
from common.control.lipm import STANDARD_GRAVITY_MPS2, Array, CartTableModel
from common.control.preview import Measurement
from common.scenario.schema import BodySettings, WorldSettings

NAO_MASS_KG = 5.305
"""Total mass of a NAO V5 (URDF), for converting push impulses into velocity changes."""


def push_tick(time_s: float, ts_s: float) -> int:
    """The tick (from the walk's start) in which a push at `time_s` acts: the nearest (every
    world counts a push's time so, whatever the rounding of its seconds)."""
    return round(time_s / ts_s)


@dataclass
class LipmPlant:
    """One robot's body as a cart-table with mismatch, in the robot's own frame."""

    model: CartTableModel
    pose: Pose2
    robot: BodySettings
    world: WorldSettings
    state: Array
    stream: int = 0  # its noise stream of the world's seed (one per robot)
    rng: np.random.Generator = field(init=False)
    _bias_m: Array = field(init=False)
    _true_height_m: float = field(init=False)

    def __post_init__(self) -> None:
        self.state = np.array(self.state, dtype=float)
        self._true_height_m = self.robot.com_height_m or self.model.com_height_m
        self.rng = np.random.default_rng([self.world.seed, self.stream])
        slope = np.deg2rad(np.asarray(self.world.floor_slope_deg))
        # On a floor rising towards +x the ZMP sits zc·tan(α) behind the CoM projection of the
        # flat-floor model: p = x − (zc/g)·ẍ − zc·tan α. Carried into the robot's own frame.
        slope_world = -self._true_height_m * np.tan(slope)
        slope_own = slope_world @ self.pose.rotation
        self._bias_m = slope_own + np.asarray(self.robot.zmp_offset_m)

    def true_zmp(self) -> Array:
        """The ZMP the body really has now (2,)."""
        g = STANDARD_GRAVITY_MPS2
        return self.state[0] - self._true_height_m / g * self.state[2] + self._bias_m

    def measure(self) -> Measurement:
        """The CoM state and the FSR ZMP (with noise)."""
        zmp = self.true_zmp()
        if self.world.zmp_noise_std_m > 0:
            zmp = zmp + self.rng.normal(0.0, self.world.zmp_noise_std_m, size=2)
        return Measurement(self.state.copy(), zmp)

    def apply(self, jerk: Array, t0_s: float, t1_s: float) -> None:
        """Move by one tick's jerk (the tick from t0 to t1, walk time); a push due in it
        (push_tick) changes the CoM velocity."""
        self.state = self.model.step(self.state, jerk)
        ts = t1_s - t0_s
        for push in self.robot.pushes:
            if push_tick(push.time_s, ts) == round(t0_s / ts):
                impulse_own = np.asarray(push.impulse_ns) @ self.pose.rotation
                self.state[1] += impulse_own / self.robot.mass_kg
