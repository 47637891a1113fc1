"""One robot's tick: sensors in → CoM and ZMP estimates → DMPC → leg IK → joint targets out.

Robot-side only (no simulator): it reads what a NAO's hardware gives (joint angles, the four
FSRs of each sole) and writes joint position targets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.control.controller import ControlOutput, LawOptions, LeaderSample, TickController
from common.control.leader import LeaderController
from common.control.lipm import Array, CartTableModel, rest_state
from common.control.preview import LoopMode, Measurement, ReferenceTrack
from common.protocol.codec import Header
from common.protocol.messages import RobotState, Sensors
from common.robot.body import (
    CoMObserver,
    SensorError,
    centre_of_pressure,
    com_from_stance,
    join_joints,
    load_zmp_shift,
    sole_pose,
    solve_whole_body,
    split_joints,
    torso_rotation,
    whole_body_com,
)
from common.robot.floor_tilt import FloorTilt
from common.robot.hand_load import hand_load_kg
from common.robot.kinematics import leg_fk
from common.robot.leg_ik import KinematicsError
from common.robot.motion import Motion
from common.robot.nao import Side
from common.robot.odometry import FootOdometry
from common.robot.stabiliser import Corrections, Stabiliser, StabiliserConfig


def standing_joints(motion: Motion, com_m: Array, com_height_m: float) -> list[float]:
    """Joint angles of the initial stand: the whole-body CoM over com_m, feet where the gait
    starts."""
    arms = motion.arm_angles(0.0)
    legs, _ = solve_whole_body(com_m, com_height_m, motion.feet(0.0), arms)
    return join_joints(legs, arms)


LOADED_N = 1.0  # a sole carrying less than this does not locate the body
SAG_FILTER_S = 0.03  # low-pass of the stance leg's sag
LOAD_FILTER_S = 0.03  # low-pass of the load the arms' servos read
LOAD_LIMIT_KG = (-1.0, 5.0)  # a read load outside this is clipped (a collision, a fall)
STOP_HORIZON_S = 10.0  # a stopped robot's own walk is tracked this far ahead


@dataclass
class TickResult:
    jerk: Array
    output: ControlOutput
    zmp_measured: Array  # the soles' (FSR) ZMP
    zmp_tick: int
    joint_targets: list[float]
    load_shift: Array  # how far the held load moves the soles' ZMP from the body's own


class BodyControl:
    """Estimation, control and IK for one robot, one tick at a time (sim time k·Ts)."""

    def __init__(
        self,
        model: CartTableModel,
        motion: Motion,
        controller: TickController,
        start_com_m: Array,
        stabiliser: StabiliserConfig | None = None,
        observer_pole: float = CoMObserver.POLE,
    ) -> None:
        self.model = model
        self.motion = motion
        self.controller = controller
        self.observer = CoMObserver(model, rest_state(start_com_m), observer_pole)
        self.stabiliser = None if stabiliser is None else Stabiliser(stabiliser, model.ts_s)
        self._sensors: Sensors | None = None
        self.floor = FloorTilt(model.ts_s)  # what the swing sole is levelled against
        self._zmp: Array = np.zeros(2)  # the soles' ZMP
        self._load_shift: Array = np.zeros(2)
        self._sag: Array = np.zeros(3)
        self._held_kg: float | None = None  # the load the arms' servos read (low-passed)
        self._previous_angles: Array | None = None
        self._last_jerk: Array = np.zeros(2)
        self._started = False
        self.airborne_ticks = 0  # consecutive ticks with no weight on the soles
        self.ik_failure: str | None = None
        self.last_targets: list[float] | None = None
        self._com_in_torso: Array | None = None  # the last IK's, to warm-start the next
        odometry = stabiliser is not None and stabiliser.leg_odometry > 0
        self.odometry = FootOdometry() if odometry else None  # None: the plan's feet

    def feet(self, t_s: float) -> dict[Side, Array]:
        """Where the feet stand and swing at t: the plan's, placed by the leg odometry when it
        runs (FootOdometry)."""
        planned = self.motion.feet(t_s)
        if self.odometry is None:
            return planned
        swing = self.motion.swing_side(t_s)
        return self.odometry.feet(planned, swing, self.motion.swing_travel(t_s))

    def measure(self, k: int, sensors: Sensors) -> Measurement:
        """CoM state from the joint angles (the whole-body CoM placed from each loaded sole,
        flat, weighted by the sole's load; observer); the body's ZMP: the FSRs' less what the
        held load adds (load_zmp_shift), so that the DMPC keeps the body's CoM on its plan and
        the soles carry the load's moment. (Placing the CoM along the IMU's torso tilt instead
        was tried in physics and tracked worse: docs/physics.md.)"""
        ts = self.model.ts_s
        t = k * ts
        com_in_torso = whole_body_com(sensors.joint_angles)
        loads = {Side.LEFT: sum(sensors.fsr_left), Side.RIGHT: sum(sensors.fsr_right)}
        if self.odometry is not None:
            self.odometry.update(
                self.motion.support(t),
                self.motion.feet(t),
                sensors.joint_angles,
                loads,
                sensors.gyro[2],
                ts,
            )
        com = self.com_position(t, sensors, com_in_torso, loads)[:2]
        if self._started:
            self.observer.predict(self._last_jerk)
        self._started = True
        state = self.observer.correct(com)
        fsr_feet = self.feet(sensors.fsr_tick * ts)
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
        self._sensors, self._zmp = sensors, zmp
        if self.stabiliser is not None and self.stabiliser.config.swing_level > 0:
            self.floor.update(sensors.torso_angle, sensors.joint_angles, loads)  # for _level
        self._load_shift = load_zmp_shift(sensors.joint_angles, self._held_load_kg(t), com_in_torso)
        return Measurement(state.copy(), zmp - self._load_shift, sensors.fsr_tick)

    def _held_load_kg(self, t_s: float) -> float:
        """What the hands hold at t: read from the arms' servos (hand_load_kg, low-passed) with
        the stabiliser's `load_sensing`, else the plan's (the lift's load, ramped over the lift
        and the place). Once per tick, after the sensors are in: it keeps the angles for the
        next tick's rates."""
        sensors = self._sensors
        angles = None if sensors is None else np.asarray(sensors.joint_angles, dtype=float)
        previous, self._previous_angles = self._previous_angles, angles
        sensing = self.stabiliser is not None and self.stabiliser.config.load_sensing > 0
        if not sensing or angles is None or previous is None or self.last_targets is None:
            return self.motion.load_kg(t_s)
        rates = (angles - previous) / self.model.ts_s
        read = float(np.clip(hand_load_kg(angles, self.last_targets, rates), *LOAD_LIMIT_KG))
        alpha = self.model.ts_s / (self.model.ts_s + LOAD_FILTER_S)
        held = read if self._held_kg is None else self._held_kg + alpha * (read - self._held_kg)
        self._held_kg = held
        return held

    def com_position(
        self, t_s: float, sensors: Sensors, com_in_torso: Array, loads: dict[Side, float]
    ) -> Array:
        """The whole-body CoM (3,) in this robot's frame from its sensors at time t, given its
        place in the torso frame (whole_body_com of the sensed joint angles) and each sole's
        FSR load (N)."""
        joints = split_joints(sensors.joint_angles)
        feet = self.feet(t_s)
        support = self.motion.support(t_s)
        if loads[Side.LEFT] < LOADED_N and loads[Side.RIGHT] < LOADED_N:
            stance = Side.RIGHT if support == "right" else Side.LEFT
            loads = {side: float(side is stance) for side in Side}
        weights = {
            side: max(load, 0.0) if load >= LOADED_N else 0.0 for side, load in loads.items()
        }
        total = sum(weights.values())
        com = np.zeros(3)
        for side, weight in weights.items():
            if weight > 0:
                leg = joints[f"{side.value}_leg"]
                sole = sole_pose(np.append(feet[side][:2], 0.0))
                com += weight / total * com_from_stance(sole, side, leg, com_in_torso)
        return com

    def command(self, k: int, output: ControlOutput) -> list[float]:
        """Joint targets reaching the controller's CoM target at tick k+1; if the legs cannot
        reach it, the last targets are held and `ik_failure` says why (the caller stops)."""
        t_next = (k + 1) * self.model.ts_s
        target, feet, corrections = self.ik_targets(k, output)
        swing = self.motion.swing_side(t_next)
        try:
            arms = self.motion.arm_angles(t_next)
            legs, self._com_in_torso = solve_whole_body(
                target,
                self.model.com_height_m,
                feet,
                arms,
                sole_rotations=self._level(t_next),
                start_offset=self._com_in_torso,
                swing=swing,
            )
            if corrections is not None:
                legs = {
                    side: angles + np.r_[0, 0, 0, 0, corrections.ankle_rad[side]]
                    for side, angles in legs.items()
                }
        except KinematicsError as exc:
            self.ik_failure = (
                f"{exc} (CoM target {np.round(target * 1e3, 1).tolist()} mm, feet "
                + ", ".join(
                    f"{side.value} {np.round(xyz * 1e3, 1).tolist()}" for side, xyz in feet.items()
                )
                + f" mm, {self.motion.support(t_next)} support)"
            )
            if self.last_targets is None:
                raise
            return self.last_targets
        self.last_targets = join_joints(legs, arms)
        return self.last_targets

    def ik_targets(
        self, k: int, output: ControlOutput
    ) -> tuple[Array, dict[Side, Array], Corrections | None]:
        """What the IK aims at for tick k+1: the CoM (x, y) and each ankle (x, y, z), with the
        stabiliser's corrections (also returned: the ankles' turns). In single support the
        swing foot rides the stance leg's measured error (`swing_sag_compensation`) and the
        CoM moves laterally against it (`lateral_lag_feedback`)."""
        t_next = (k + 1) * self.model.ts_s
        planned = output.next_state(self.model)
        target = self._led(planned, output.jerk)[0]
        feet = self.feet(t_next)
        corrections = self._stabilise(k, planned)
        if corrections is not None:
            target = target + corrections.com_m
            feet = {
                side: xyz + np.array([0.0, 0.0, corrections.sole_z_m[side]])
                for side, xyz in feet.items()
            }
        swing = self.motion.swing_side(t_next)
        if swing is not None and self.stabiliser is not None:
            config = self.stabiliser.config
            error = self._stance_error(swing.other)
            feet[swing] = feet[swing] + config.swing_sag_compensation * error
            target = target - np.array([0.0, config.lateral_lag_feedback * error[1]])
        return target, feet, corrections

    def _led(self, planned: Array, jerk: Array) -> Array:
        """The planned state `command_lead_s` further on, this tick's jerk held (the stabiliser's;
        none without it): the servos reach a target about a tick after it is sent."""
        if self.stabiliser is None:
            return planned
        for _ in range(round(self.stabiliser.config.command_lead_s / self.model.ts_s)):
            planned = self.model.step(planned, jerk)
        return planned

    def _stance_error(self, stance: Side) -> Array:
        """(3,) how far the stance sole sits from where the last targets put it, in the torso
        frame (measured − commanded leg angles through the leg's FK), low-passed: the servos
        give under the body's weight (the torso rides lower, and a swing foot placed from the
        plan would land early and short) and lag behind its lateral sway (±2 mm with the
        sway's velocity: docs/physics.md). Zero without the stabiliser or with neither
        `swing_sag_compensation` nor `lateral_lag_feedback`."""
        if self.stabiliser is None or self._sensors is None or self.last_targets is None:
            return np.zeros(3)
        config = self.stabiliser.config
        if config.swing_sag_compensation <= 0 and config.lateral_lag_feedback <= 0:
            return np.zeros(3)
        key = f"{stance.value}_leg"
        measured = leg_fk(stance, split_joints(self._sensors.joint_angles)[key])[:3, 3]
        commanded = leg_fk(stance, split_joints(self.last_targets)[key])[:3, 3]
        alpha = self.model.ts_s / (self.model.ts_s + SAG_FILTER_S)
        self._sag = self._sag + alpha * ((measured - commanded) - self._sag)
        return self._sag

    def _level(self, t_s: float) -> dict[Side, Array] | None:
        """The swing sole's turn in the torso frame that keeps it parallel to the floor under
        the torso's measured tilt against it (stabiliser `swing_level`; FloorTilt); None in
        double support or when off."""
        if self.stabiliser is None or self._sensors is None:
            return None
        share = self.stabiliser.config.swing_level
        swing = self.motion.swing_side(t_s)
        if share <= 0 or swing is None:
            return None
        roll, pitch = self.floor.torso_against_floor(self._sensors.torso_angle)
        return {swing: torso_rotation(share * roll, share * pitch).T}

    def _stabilise(self, k: int, planned: Array) -> Corrections | None:
        """The stabiliser's corrections for the next targets (None when it is off)."""
        if self.stabiliser is None or self._sensors is None:
            return None
        t = k * self.model.ts_s
        feet = self.feet(t)
        inset = self.motion.gait.zmp_inset_m
        ankles = {side: xyz[:2] for side, xyz in feet.items()}
        feet_zmp: dict[Side, Array] = {
            side: ankles[side] - np.array([0.0, side.sign * inset]) for side in Side
        }
        sensors = self._sensors
        shift = self._load_shift  # the stabiliser works on the soles' ZMP
        feet_zmp = {side: point + shift for side, point in feet_zmp.items()}
        return self.stabiliser.step(
            self.model.zmp(planned) + shift,
            self._zmp,
            self.motion.support(t),
            ankles,
            feet_zmp,
            {Side.LEFT: sensors.fsr_left, Side.RIGHT: sensors.fsr_right},
            sensors.gyro,
        )

    def step(self, k: int, sensors: Sensors, leader: LeaderSample | None) -> TickResult:
        measured = self.measure(k, sensors)
        output = self.controller.control(k, measured, leader)
        self._last_jerk = output.jerk
        targets = self.command(k, output)
        return TickResult(
            output.jerk, output, self._zmp, sensors.fsr_tick, targets, self._load_shift.copy()
        )

    def stop(self, k: int) -> None:
        """A safety stop at tick k: the walk brought to a stand as soon as it safely can, the
        arms held (the load), this robot's own stopped walk tracked from now."""
        self.motion.stop(k * self.model.ts_s)
        self.track_own_stop(k, horizon_ticks=round(STOP_HORIZON_S / self.model.ts_s))

    def state_message(
        self, k: int, header: Header, result: TickResult, stopping: bool, done: bool
    ) -> RobotState:
        """This tick's RobotState (own frame): the CoM estimate, the soles' ZMP of its tick
        and the reference it should meet (the body's plus the held load's shift)."""
        x = self.observer.state
        shift = result.load_shift
        return RobotState(
            **header,
            tick=k,
            com_x=(float(x[0, 0]), float(x[1, 0]), float(x[2, 0])),
            com_y=(float(x[0, 1]), float(x[1, 1]), float(x[2, 1])),
            zmp_measured=(float(result.zmp_measured[0]), float(result.zmp_measured[1])),
            zmp_reference=(
                float(result.output.reference_m[0] + shift[0]),
                float(result.output.reference_m[1] + shift[1]),
            ),
            zmp_load_shift=(float(shift[0]), float(shift[1])),
            support=self.motion.support(k * self.model.ts_s),  # type: ignore[arg-type]
            zmp_tick=result.zmp_tick,
            stopping=stopping,
            finished=done,
        )

    def track_own_stop(self, k: int, horizon_ticks: int) -> None:
        """After a stop: track this robot's own (stopped) walk with Eq. 13, keeping the
        cumulative error (bumpless)."""
        ticks = np.arange(k, k + horizon_ticks)
        samples = self.motion.zmp_reference(ticks, self.model.ts_s)
        law = self.controller.law
        if isinstance(self.controller, LeaderController):
            self.controller.reference.replace_from(k, samples)
            return
        own = ReferenceTrack(samples, law.gains.preview_steps, first_tick=k)
        # the same error share; no multibody offset: it was planned for the walk that stopped
        share = getattr(self.controller, "options", LawOptions()).error_share
        replacement = LeaderController(
            self.model, law.gains, own, LoopMode.CLOSED, self.observer.state, LawOptions(share)
        )
        replacement.law = law  # the cumulative sum carries on (bumpless)
        self.controller = replacement
