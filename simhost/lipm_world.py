"""A kinematic LIPM world that plays both robots' hardware (`tandem plant`).

Each robot's joints take their targets exactly (ideal position control). The world finds each
torso from a foot in contact and the leg's forward kinematics, lands a swing foot when it
reaches the ground, and computes the ZMP the body really has — from its CoM trajectory with
the scenario's mismatch (true CoM height, floor slope, unmodelled offsets) — and the four FSR
forces per sole that produce it. The ZMP needs the CoM acceleration, which it takes as the
central difference around the previous tick: the FSRs therefore report the previous tick
(`Sensors.fsr_tick`), like a sensor pipeline one cycle behind. While the hands hold the load
(the plan's lift to its place) the soles also carry the load's static moment
(load_zmp_shift). The tick protocol is simhost/lockstep.py's.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from common.clock import from_datetime
from common.control.formation import Pose2
from common.control.lipm import Array
from common.protocol.messages import Sensors
from common.robot.body import (
    distribute_weight,
    load_zmp_shift,
    sole_from_torso,
    sole_pose,
    split_joints,
    whole_body_com,
)
from common.robot.body_control import standing_joints
from common.robot.kinematics import leg_fk
from common.robot.motion import Motion
from common.robot.nao import Side
from common.scenario.schema import BodySettings
from simhost.lockstep import LockstepWorld, WorldRobot

CONTACT_M = 1e-4  # a sole this close to the ground is on it


@dataclass
class SimulatedRobot(WorldRobot):
    """One robot's kinematic body in its own frame; `pose` places that frame in the world."""

    mismatch: BodySettings = field(default_factory=BodySettings)
    slope_bias_own: Array = field(default_factory=lambda: np.zeros(2))
    model_height_m: float = 0.26
    feet: dict[Side, Array] = field(default_factory=dict)  # ankle (x, y, z), own frame
    joints: list[float] = field(default_factory=list)
    gravity: float = 9.80665
    mass_kg: float = 5.305
    com_history: deque[Array] = field(default_factory=lambda: deque(maxlen=3))
    contacts: dict[Side, bool] = field(default_factory=lambda: {s: True for s in Side})

    def __post_init__(self) -> None:
        com = self.com_now()
        for _ in range(3):
            self.com_history.append(com)

    def _leg(self, side: Side) -> Array:
        q = split_joints(self.joints)
        return q["left_leg"] if side is Side.LEFT else q["right_leg"]

    def _torso_on(self, stance: Side) -> Array:
        return sole_pose(self.feet[stance]) @ np.linalg.inv(leg_fk(stance, self._leg(stance)))

    def _stance(self) -> Side:
        """The foot the body stands on: of the feet on the ground, the one that leaves the
        other sole above ground (no foot may go through the floor)."""
        grounded = [s for s in (Side.LEFT, Side.RIGHT) if self.contacts[s]] or [Side.LEFT]
        for stance in grounded:
            torso = self._torso_on(stance)
            other = stance.other
            if sole_from_torso(torso, other, self._leg(other))[2, 3] >= -CONTACT_M:
                return stance
        return grounded[0]

    def com_now(self) -> Array:
        torso = self._torso_on(self._stance())
        return (torso @ np.append(whole_body_com(self.joints), 1.0))[:2]

    def com(self) -> Array:
        return np.asarray(self.com_history[-1])

    def hold(self) -> None:
        self.apply(self.joints)

    def apply(self, positions: list[float]) -> None:
        """Joints take their targets; the body pivots on its stance foot; the other foot
        follows its leg, landing when it reaches the ground and lifting when it leaves it."""
        self.joints = list(positions)
        stance = self._stance()
        torso = self._torso_on(stance)
        other = stance.other
        sole = sole_from_torso(torso, other, self._leg(other))[:3, 3]
        self.contacts[stance] = True
        self.contacts[other] = bool(sole[2] <= CONTACT_M)
        self.feet[other] = np.array([sole[0], sole[1], max(sole[2], 0.0)])
        self.com_history.append((torso @ np.append(whole_body_com(self.joints), 1.0))[:2])

    def true_zmp_previous(self, ts_s: float) -> Array:
        """ZMP of the previous tick from the central difference of the CoM."""
        older, previous, now = self.com_history
        acceleration = (now - 2 * previous + older) / ts_s**2
        height = self.mismatch.com_height_m or self.model_height_m
        offset = np.asarray(self.mismatch.zmp_offset_m)
        return previous - height / self.gravity * acceleration + self.slope_bias_own + offset


class LipmWorld(LockstepWorld[SimulatedRobot]):
    """The kinematic LIPM world (see the module's docstring)."""

    def advance(self) -> None:
        """Nothing moves between ticks: the bodies took their targets when commanded."""

    def _robot(self, role: str, pose: Pose2, mismatch: BodySettings) -> SimulatedRobot:
        scenario = self.scenario
        gait = scenario.gait_of(role)
        motion = Motion(gait, self.epoch_ns)
        start = gait.start_zmp_m
        slope = np.deg2rad(np.asarray(scenario.world.floor_slope_deg))
        height = mismatch.com_height_m or scenario.model.com_height_m
        slope_bias_own = (-height * np.tan(slope)) @ pose.rotation
        return SimulatedRobot(
            role=role,
            pose=pose,
            mismatch=mismatch,
            slope_bias_own=slope_bias_own,
            model_height_m=scenario.model.com_height_m,
            feet={side: xyz.copy() for side, xyz in motion.feet(0.0).items()},
            joints=standing_joints(motion, start, scenario.model.com_height_m),
            gravity=scenario.model.gravity_mps2,
            mass_kg=mismatch.mass_kg,
        )

    @cached_property
    def load_timeline(self) -> Motion:
        """The plan's lift and place replayed: the load each robot's hands hold over time."""
        motion = Motion(self.scenario.leader_gait, self.epoch_ns)
        for action in self.scenario.task_actions(self.epoch_ns):
            motion.on_action(action, motion.seconds(from_datetime(action.execute_at)))
        return motion

    def sensors(self, robot: SimulatedRobot, k: int) -> Sensors:
        held = self.load_timeline.load_kg(max(k - 1, 0) * self.ts_s)
        zmp = robot.true_zmp_previous(self.ts_s) + load_zmp_shift(robot.joints, held)
        contacts = {s: robot.feet[s][:2] for s in Side if robot.contacts[s]}
        forces, _ = distribute_weight(zmp, contacts, robot.mass_kg * robot.gravity)
        return Sensors(
            **self.stamper.header(),
            tick=k,
            joint_angles=robot.joints,
            fsr_left=tuple(float(f) for f in forces[Side.LEFT]),  # type: ignore[arg-type]
            fsr_right=tuple(float(f) for f in forces[Side.RIGHT]),  # type: ignore[arg-type]
            gyro=(0.0, 0.0, 0.0),
            accelerometer=(0.0, 0.0, robot.gravity),
            torso_angle=(0.0, 0.0),
            sim_ns=self.clock.now_ns(),
            fsr_tick=max(k - 1, 0),
        )
