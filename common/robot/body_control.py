"""One robot's tick: sensors in → CoM and ZMP estimates → DMPC → leg IK → joint targets out.

Robot-side only (no simulator): it reads what a NAO's hardware gives (joint angles, the four
FSRs of each sole, the IMU) and writes joint position targets. Forward kinematics and the
whole-body CoM come from the robot's own body model in MuJoCo (common/robot/model.py): one pass
for the sensed angles, one per IK round, one for the targets sent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from common.control.controller import ControlOutput, LeaderSample, TickController
from common.control.leader import after_stop_tracker
from common.control.lipm import Array, CartTableModel, rest_state
from common.control.preview import Measurement
from common.protocol.messages import Sensors
from common.robot import whole_body
from common.robot.body import CoMObserver
from common.robot.body_estimates import (
    HeldLoad,
    com_from_soles,
    extrapolated,
    feet_points,
    load_zmp_shift,
    soles_zmp,
)
from common.robot.floor_tilt import FloorTilt
from common.robot.leg_ik import KinematicsError, Mat3, Vec3
from common.robot.model import BodyPose
from common.robot.motion import Motion
from common.robot.nao import SIDES, Side
from common.robot.odometry import FootOdometry
from common.robot.stabiliser import Corrections, Stabiliser, StabiliserConfig
from common.robot.swing_aims import SentPose, SwingAims
from common.robot.zmp_estimate import ZmpEstimate
from common.timing import TickProfile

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
        self.zmp_estimate = (  # what Eq. 13 sums on a physical body (None: the soles' ZMP)
            None
            if stabiliser is None
            else ZmpEstimate(model, stabiliser.zmp_bias_filter_s, stabiliser.standing_y_filter_s)
        )
        self.measured = BodyPose()  # the sensed angles, this tick
        self.working = BodyPose()  # the IK's rounds
        self.sent = SentPose()  # the targets sent last
        self.sent_before = SentPose()  # the targets sent before them
        self._sensors: Sensors | None = None
        self.floor = FloorTilt(model.ts_s)  # what the swing sole is levelled against
        self._zmp: Array = np.zeros(2)  # the soles' ZMP
        self._load_shift: Array = np.zeros(2)
        sensing = stabiliser is not None and stabiliser.load_sensing > 0
        self.held_load = HeldLoad(model.ts_s) if sensing else None  # None: the plan's load
        self._last_jerk: Array = np.zeros(2)
        self._started = False
        self.airborne_ticks = 0  # consecutive ticks with no weight on the soles
        self.ik_failure: str | None = None
        self._lag = 0  # ticks this tick's sample is old (Sensors.command_lead)
        self._com_in_torso: tuple[float, float, float] | None = None  # the last IK's offset
        self._offsets: list[tuple[float, float, float]] = []  # the IK's last three offsets
        self._newton = whole_body.OffsetNewton()
        self.torso_yaw = whole_body.TorsoYaw()  # the yawed IK's warm start
        self.swing = SwingAims(model.ts_s)  # the swing leg's aims (sag, touchdown)
        odometry = stabiliser is not None and stabiliser.leg_odometry > 0
        self.odometry = FootOdometry() if odometry else None  # None: the plan's feet
        self._feet: dict[float, dict[Side, Vec3]] = {}  # feet(t) until the odometry moves
        self.profile = TickProfile("body", directory="")  # the loop's, when it profiles

    def feet(self, t_s: float) -> dict[Side, Vec3]:
        """Where the feet stand and swing at t, (x, y, z) each: the plan's, placed by the leg
        odometry when it runs (FootOdometry). Kept until the odometry next learns something
        (shared: never change it)."""
        found = self._feet.get(t_s)
        if found is None:
            at = self.motion.at(t_s)
            if self.odometry is None:
                found = {side: _floats3(xyz) for side, xyz in at.feet.items()}
            else:
                found = self.odometry.feet(at.feet, at.swing, at.travel)
            self._feet[t_s] = found
        return found

    # --- estimation ---------------------------------------------------------------------
    def measure(self, k: int, sensors: Sensors) -> Measurement:
        """CoM state from the joint angles (the whole-body CoM placed from each loaded sole,
        flat, weighted by the sole's load; observer); the body's ZMP: the FSRs' less what the
        held load adds (load_zmp_shift), so that the DMPC keeps the body's CoM on its plan and
        the soles carry the load's moment; on a physical body the law gets its slow part only
        (ZmpEstimate). A pipelined world's sample is a tick old (`Sensors.command_lead`): it is
        placed at its own tick, and the observer's state predicted on to tick k with the jerk
        already sent."""
        ts = self.model.ts_s
        self._lag = lag = sensors.command_lead
        t = (k - lag) * ts  # the sample's time
        self.measured.set(sensors.joint_angles)
        com_in_torso = self.measured.com()
        left, right = sensors.fsr_left, sensors.fsr_right
        loads = {Side.LEFT: left[0] + left[1] + left[2] + left[3]}
        loads[Side.RIGHT] = right[0] + right[1] + right[2] + right[3]
        motion = self.motion
        now = motion.at(t)
        support = now.support
        if self.odometry is not None:
            self.odometry.update(support, now.feet, self.measured, loads, sensors.gyro[2], ts)
        self._feet.clear()  # the feet as the odometry now places them
        stance = Side.RIGHT if support == "right" else Side.LEFT
        com = com_from_soles(self.measured, com_in_torso, self.feet(t), now.yaws, loads, stance)
        state = self.observer.update(self._last_jerk if self._started and not lag else None, com)
        self._started = True
        if lag:
            state = self.observer.predict(self._last_jerk)
        t_fsr = sensors.fsr_tick * ts
        zmp = soles_zmp(sensors, self.feet(t_fsr), motion.at(t_fsr).yaws)
        if zmp is None:
            # no weight on the soles (a fall, or a world still settling): the model's ZMP
            # stands in, and the robot stops if it lasts
            self.airborne_ticks += 1
            zmp = self.model.zmp(state)
        else:
            self.airborne_ticks = 0
        self._sensors, self._zmp = sensors, zmp
        if self.stabiliser is not None and self.stabiliser.config.swing_level > 0:
            self.floor.update(sensors.torso_angle, self.measured, loads)  # for _level
        planned_kg = motion.load_kg(t)  # the lift's load, ramped over the lift and place
        held = planned_kg
        if self.held_load is not None:  # read from the arms' servos (`load_sensing`)
            targets = self.applied().targets
            held = self.held_load.kg(sensors.joint_angles, targets, self.measured, held)
        torso_yaw = self.torso_yaw.yaw_rad  # the lever turned into the robot frame
        self._load_shift = load_zmp_shift(self.measured, held, com_in_torso, torso_yaw)
        body_zmp: Array = zmp - self._load_shift
        standing = motion.walked(t)
        if self.zmp_estimate is not None:
            links = self.controller.offset_at(sensors.fsr_tick)
            body_zmp = self.zmp_estimate.update(state, body_zmp, links, standing)
        return Measurement(state.copy(), body_zmp, sensors.fsr_tick, standing)

    # --- control ------------------------------------------------------------------------
    def command(self, k: int, output: ControlOutput) -> list[float]:
        """Joint targets reaching the controller's CoM target at tick k+1; if the legs cannot
        reach it, the last targets are held and `ik_failure` says why (the caller stops)."""
        t_next = (k + 1) * self.model.ts_s
        target, feet, corrections = self._aims(k, output)
        then = self.motion.at(t_next)
        arms = {side: a.tolist() for side, a in self.motion.arm_angles(t_next).items()}
        try:
            legs, offset = whole_body.solve(
                self.working,
                target,
                self.model.com_height_m,
                feet,
                arms,
                sole_rotations=self._level(then.swing),
                start_offset=extrapolated(self._offsets, self._com_in_torso),
                swing=then.swing,
                newton=self._newton,
                yaws=then.yaws,
                torso_yaw=self.torso_yaw,
            )
            self._com_in_torso = offset
            self._offsets = [*self._offsets[-2:], offset]
        except KinematicsError as exc:
            placed = {side: np.array(xyz) for side, xyz in feet.items()}
            self.ik_failure = _unreachable(exc, np.array(target), placed, then.support)
            if self.last_targets is None:
                raise
            return self.last_targets
        targets = whole_body.joined(_ankles_turned(legs, corrections), arms)
        self.sent, self.sent_before = self.sent_before, self.sent
        self.sent.send(targets)
        return targets

    @property
    def last_targets(self) -> list[float] | None:
        """The joint targets sent last (None before the first)."""
        return self.sent.targets

    def applied(self) -> SentPose:
        """The targets the servos were moving to when this tick's sample was taken: the last
        sent; a pipelined world's sample's, the ones before."""
        return self.sent_before if self._lag else self.sent

    def ik_targets(
        self, k: int, output: ControlOutput
    ) -> tuple[Array, dict[Side, Array], Corrections | None]:
        """What the IK aims at for tick k+1: the CoM (x, y) and each ankle (x, y, z), with the
        stabiliser's corrections (also returned: the ankles' turns) and in single support the
        swing leg's (common/robot/swing_aims.py)."""
        target, feet, corrections = self._aims(k, output)
        return np.array(target), {side: np.array(xyz) for side, xyz in feet.items()}, corrections

    def _aims(
        self, k: int, output: ControlOutput
    ) -> tuple[tuple[float, float], dict[Side, Vec3], Corrections | None]:
        """ik_targets() on plain floats (the same sums, to the bit: the tick's path)."""
        t_next = (k + 1) * self.model.ts_s
        jx, jy = output.jerk.tolist()
        planned = self.model.step_rows(output.state.tolist(), jx, jy)  # X(k+1) (Eq. 10)
        tx, ty = self._led(planned, jx, jy)[0]
        then = self.motion.at(t_next)
        feet = dict(self.feet(t_next))
        self.profile.mark("control")
        corrections = self._stabilise(k, planned)
        self.profile.mark("stabiliser")
        if corrections is not None:
            cx, cy = corrections.com_m.tolist()
            tx, ty = tx + cx, ty + cy
            lifts = corrections.sole_z_m
            feet = {side: (x + 0.0, y + 0.0, z + lifts[side]) for side, (x, y, z) in feet.items()}
        swing = then.swing
        if swing is not None and self.stabiliser is not None:
            error = self._stance_error(swing.other).tolist()  # torso frame
            yaw = self.torso_yaw.yaw_rad
            config = self.stabiliser.config
            feet[swing], (tx, ty) = self.swing.follow(config, error, yaw, feet[swing], (tx, ty))
        if swing is None:
            self.swing.touchdown.standing()
        elif self.stabiliser is not None and self._sensors is not None:
            down = then.travel >= 1.0
            feet[swing] = self.swing.land(swing, feet[swing], self._sensors, down)
        return (tx, ty), feet, corrections

    def _led(self, planned: list[list[float]], jx: float, jy: float) -> list[list[float]]:
        """The planned state's rows `command_lead_s` further on, this tick's jerk held (the
        stabiliser's; none without it): the servos reach a target about a tick after it is
        sent."""
        if self.stabiliser is None:
            return planned
        ticks = round(self.stabiliser.config.command_lead_s / self.model.ts_s)
        for _ in range(ticks):
            planned = self.model.step_rows(planned, jx, jy)
        return planned

    def _stance_error(self, stance: Side) -> Array:
        """(3,) the stance sole's error in the torso frame (SwingAims.stance_error); zero
        without the stabiliser, a sample or targets sent."""
        sent = self.applied()
        if self.stabiliser is None or self._sensors is None or sent.targets is None:
            return np.zeros(3)
        return self.swing.stance_error(self.stabiliser.config, self.measured, sent, stance)

    def _level(self, swing: Side | None) -> dict[Side, Mat3] | None:
        """The `swing` sole's turn keeping it parallel to the floor (SwingAims.level)."""
        if self.stabiliser is None or self._sensors is None:
            return None
        share = self.stabiliser.config.swing_level
        return self.swing.level(self.floor, self._sensors, share, swing)

    def _stabilise(self, k: int, planned: list[list[float]]) -> Corrections | None:
        """The stabiliser's corrections for the next targets (None when it is off); `planned`:
        the rows of X(k+1)."""
        if self.stabiliser is None or self._sensors is None:
            return None
        t = k * self.model.ts_s
        now = self.motion.at(t)
        sx, sy = self._load_shift.tolist()  # the stabiliser works on the soles' ZMP
        inset = self.motion.gait.zmp_inset_m
        ankles, feet_zmp = feet_points(self.feet(t), now.yaws, inset, (sx, sy))
        (px, py), _, (ax, ay) = planned
        tilt = -self.model.com_height_m / self.model.gravity_mps2  # p = x − (zc/g)·ẍ
        sensors = self._sensors
        return self.stabiliser.step(
            (px + tilt * ax + sx, py + tilt * ay + sy),
            self._zmp.tolist(),
            now.support,
            ankles,
            feet_zmp,
            {Side.LEFT: sensors.fsr_left, Side.RIGHT: sensors.fsr_right},
            sensors.gyro,
            now.yaws,
            self._lag,
        )

    def step(self, k: int, sensors: Sensors, leader: LeaderSample | None) -> TickResult:
        profile = self.profile
        measured = self.measure(k, sensors)
        profile.mark("estimation")
        output = self.controller.control(k, measured, leader)
        self._last_jerk = output.jerk
        profile.mark("control")
        targets = self.command(k, output)
        profile.mark("kinematics")
        return TickResult(
            output.jerk, output, self._zmp, sensors.fsr_tick, targets, self._load_shift.copy()
        )

    # --- stopping and reporting ---------------------------------------------------------
    def take_over(self, before: BodyControl) -> None:
        """Carry on from another body control of the same robot that stood where this one
        starts (common/robot/segment.py): what it has learnt that does not depend on its
        frame — the stabiliser's corrections, the servos' sag, the floor's tilt, the IK's warm
        starts, the hands' load, the last targets and angles."""
        self.stabiliser, self.floor = before.stabiliser, before.floor
        self.swing.sag, self.held_load = before.swing.sag, before.held_load
        self._com_in_torso, self._offsets = before._com_in_torso, list(before._offsets)
        self._newton, self.torso_yaw = before._newton, before.torso_yaw
        self.sent, self.sent_before = before.sent, before.sent_before

    def stop(self, k: int) -> None:
        """A safety stop at tick k: the walk brought to a stand as soon as it safely can, the
        arms held (the load), this robot's own stopped walk tracked from now."""
        self.motion.stop(k * self.model.ts_s)
        self._feet.clear()
        self.track_own_stop(k, horizon_ticks=round(STOP_HORIZON_S / self.model.ts_s))

    def track_own_stop(self, k: int, horizon_ticks: int) -> None:
        """After a stop: track this robot's own (stopped) walk with Eq. 13, keeping the
        cumulative error (bumpless; common/control/leader.py after_stop_tracker)."""
        samples = self.motion.zmp_reference(np.arange(k, k + horizon_ticks), self.model.ts_s)
        state = self.observer.state
        self.controller = after_stop_tracker(self.controller, self.model, samples, k, state)


def _floats3(xyz: Array) -> Vec3:
    x, y, z = xyz.tolist()
    return x, y, z


def _unreachable(exc: KinematicsError, target: Array, feet: dict[Side, Array], support: str) -> str:
    """Why the legs cannot reach their targets, with the targets (mm)."""
    placed = ", ".join(
        f"{side.value} {np.round(xyz * 1e3, 1).tolist()}" for side, xyz in feet.items()
    )
    return (
        f"{exc} (CoM target {np.round(target * 1e3, 1).tolist()} mm, feet {placed} mm, "
        f"{support} support)"
    )


def _ankles_turned(legs: dict[Side, Any], corrections: Corrections | None) -> dict[Side, Any]:
    """Each leg's ankle pitch and roll turned by the stabiliser's corrections (none: as is)."""
    if corrections is None:
        return legs
    turned = dict(legs)
    for side in SIDES:
        pitch, roll = corrections.ankle_rad[side].tolist()
        angles = legs[side]
        turned[side] = (*angles[:4], angles[4] + pitch, angles[5] + roll)
    return turned
