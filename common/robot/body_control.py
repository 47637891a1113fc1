"""One robot's tick: sensors in → CoM and ZMP estimates → DMPC → leg IK → joint targets out.

Robot-side only (no simulator): it reads what a NAO's hardware gives (joint angles, the four
FSRs of each sole) and writes joint position targets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.control.controller import ControlOutput, PreviewController
from common.control.follower import FollowerController, LeaderSample
from common.control.leader import LeaderController
from common.control.lipm import Array, CartTableModel, rest_state
from common.control.preview import LoopMode, Measurement, ReferenceTrack
from common.protocol.messages import Sensors
from common.robot.body import (
    CoMObserver,
    HardwareError,
    SensorError,
    centre_of_pressure,
    com_from_stance,
    join_joints,
    legs_ik,
    sole_pose,
    split_joints,
)
from common.robot.leg_ik import KinematicsError
from common.robot.motion import Motion
from common.robot.nao import Side


def standing_joints(motion: Motion, com_m: Array, com_height_m: float) -> list[float]:
    """Joint angles of the initial stand: CoM over com_m, feet where the gait starts."""
    return join_joints(legs_ik(com_m, com_height_m, motion.feet(0.0)), motion.arm_angles(0.0))


@dataclass
class TickResult:
    jerk: Array
    output: ControlOutput
    zmp_measured: Array
    zmp_tick: int
    joint_targets: list[float]


class BodyControl:
    """Estimation, control and IK for one robot, one tick at a time (sim time k·Ts)."""

    def __init__(
        self,
        model: CartTableModel,
        motion: Motion,
        controller: PreviewController,
        start_com_m: Array,
    ) -> None:
        self.model = model
        self.motion = motion
        self.controller = controller
        self.observer = CoMObserver(model, rest_state(start_com_m))
        self._last_jerk: Array = np.zeros(2)
        self._started = False
        self.airborne_ticks = 0  # consecutive ticks with no weight on the soles
        self.ik_failure: str | None = None
        self.last_targets: list[float] | None = None

    def measure(self, k: int, sensors: Sensors) -> Measurement:
        """CoM state from the joint angles (stance leg FK + observer); ZMP from the FSRs."""
        ts = self.model.ts_s
        t = k * ts
        joints = split_joints(sensors.joint_angles)
        support = self.motion.support(t)
        stance = Side.RIGHT if support == "right" else Side.LEFT
        feet = self.motion.feet(t)
        leg = joints["left_leg"] if stance is Side.LEFT else joints["right_leg"]
        com = com_from_stance(sole_pose(feet[stance]), stance, leg)[:2]
        if self._started:
            self.observer.predict(self._last_jerk)
        self._started = True
        state = self.observer.correct(com)
        fsr_feet = self.motion.feet(sensors.fsr_tick * ts)
        try:
            zmp = centre_of_pressure(
                {Side.LEFT: sensors.fsr_left, Side.RIGHT: sensors.fsr_right},
                {side: fsr_feet[side][:2] for side in Side},
            )
            self.airborne_ticks = 0
        except SensorError:
            # no weight on the soles (a fall, or a world still settling): the model's ZMP
            # stands in, and the caller stops the robot if it lasts
            self.airborne_ticks += 1
            zmp = self.model.zmp(state)
        return Measurement(state.copy(), zmp, sensors.fsr_tick)

    def command(self, k: int, output: ControlOutput) -> list[float]:
        """Joint targets reaching the controller's CoM target at tick k+1; if the legs cannot
        reach it, the last targets are held and `ik_failure` says why (the caller stops)."""
        t_next = (k + 1) * self.model.ts_s
        target = output.next_state(self.model)[0]
        try:
            legs = legs_ik(target, self.model.com_height_m, self.motion.feet(t_next))
        except KinematicsError as exc:
            self.ik_failure = str(exc)
            if self.last_targets is None:
                raise
            return self.last_targets
        self.last_targets = join_joints(legs, self.motion.arm_angles(t_next))
        return self.last_targets

    def step(self, k: int, sensors: Sensors, leader: LeaderSample | None) -> TickResult:
        measured = self.measure(k, sensors)
        if isinstance(self.controller, FollowerController):
            if leader is None:
                raise HardwareError("the follower's controller needs a leader sample")
            output = self.controller.step(k, leader, measured)
        else:
            assert isinstance(self.controller, LeaderController)
            output = self.controller.step(k, measured)
        self._last_jerk = output.jerk
        targets = self.command(k, output)
        return TickResult(output.jerk, output, measured.zmp_m, sensors.fsr_tick, targets)

    def track_own_stop(self, k: int, horizon_ticks: int) -> None:
        """After a stop: track this robot's own (stopped) walk with Eq. 13, keeping the
        cumulative error (bumpless)."""
        ticks = np.arange(k, k + horizon_ticks)
        samples = self.motion.zmp_reference(ticks, self.model.ts_s)
        law = self.controller.law
        if isinstance(self.controller, LeaderController):
            self.controller.reference.replace_from(k, samples)
            return
        own = ReferenceTrack(np.zeros((k, 2)), law.gains.preview_steps)
        own.replace_from(k, samples)
        replacement = LeaderController(
            self.model, law.gains, own, LoopMode.CLOSED, self.observer.state
        )
        replacement.law = law
        self.controller = replacement
