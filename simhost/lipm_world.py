"""A kinematic LIPM world that plays both robots' hardware (`tandem simhost --world lipm`):
the fast stand-in for the MuJoCo world.

Each robot's joints take their targets exactly (ideal position control). The world finds each
torso from a foot in contact and the leg's forward kinematics (the body's nominal MuJoCo model,
common/robot/model.py: in C, equal to the D-H chains to 1e-15), lands a swing foot when it
reaches the ground, and computes the ZMP the body really has — from its CoM trajectory with
the scenario's mismatch (true CoM height, floor slope, unmodelled offsets) — and the four FSR
forces per sole that produce it (with the scenario's FSR noise). The ZMP needs the CoM
acceleration, which it takes as the central difference around the previous tick: the FSRs
therefore report the previous tick (`Sensors.fsr_tick`), like a sensor pipeline one cycle
behind. While the hands hold the load (the plan's lift to its place) the soles also carry the
load's static moment. The FSR noise is each sole's, as in MuJoCo: its centre of pressure read
off by the scenario's noise, so that the soles' ZMP is off by the soles' load-weighted sum. The
floor's friction is checked, not played: the feet cannot slide, so the world records the
friction the walk needs (the horizontal ground force over the normal one) and the first tick
at which it exceeds the floor's (`slipped_at_tick`). A kinematic body cannot be pushed (it
would take the impulse in its joints and its soles at once): a scenario with pushes is
refused. Gravity is the standard one, whatever the controllers' model says. For the recording
its bodies are posed in the MuJoCo world's model as they stand (simhost/lipm_bodies.py).
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from common.clock import SIM_EPOCH, from_datetime
from common.control.formation import Pose2
from common.control.lipm import STANDARD_GRAVITY_MPS2, Array
from common.protocol.codec import Header
from common.protocol.messages import Sensors
from common.robot.body import distribute_weight, sole_pose
from common.robot.body_estimates import load_zmp_shift
from common.robot.kinematics import rot_z, transform
from common.robot.model import BodyPose
from common.robot.motion import Motion
from common.robot.nao import Side
from common.scenario import Scenario
from common.scenario.schema import BodySettings
from simhost.lipm_bodies import KinematicBodies
from simhost.physics.placement import SIDE_OF, robot_pose, stance
from simhost.world import ROLES, RobotSnapshot, Shot, TickSnapshot, Timeline, WorldRefusalError

log = logging.getLogger("tandem.world")

CONTACT_M = 1e-4  # a sole this close to the ground is on it

__all__ = ["LipmWorld", "WorldRefusalError", "refusals"]


def refusals(scenario: Scenario) -> list[str]:
    """What the kinematic world cannot play of a scenario, each naming its field."""
    refused = [
        f"world.{role}.pushes: the LIPM world is kinematic (its bodies take their joint "
        "targets exactly) and cannot be pushed; run it in MuJoCo (--world mujoco) or offline "
        "(tandem offline)"
        for role in ROLES
        if scenario.body_of(role).pushes
    ]
    if scenario.world.camera_hz > 0:
        refused.append(
            "world.camera_hz: the LIPM world renders nothing (it has no shapes to see); run "
            "the cameras in MuJoCo (--world mujoco)"
        )
    return refused


@dataclass
class KinematicBody:
    """One robot's kinematic body in its own frame; `pose` places that frame in the world."""

    pose: Pose2
    mismatch: BodySettings
    slope_bias_own: Array
    model_height_m: float
    feet: dict[Side, Array]  # ankle (x, y, z), own frame
    joints: list[float]
    gravity: float
    com_history: deque[Array] = field(default_factory=lambda: deque(maxlen=3))
    contacts: dict[Side, bool] = field(default_factory=lambda: {s: True for s in Side})
    yaws: dict[Side, float] = field(default_factory=lambda: {s: 0.0 for s in Side})
    torso: Array = field(init=False, repr=False)  # (4, 4) own frame, as the last move left it
    com: Array = field(init=False, repr=False)  # (3,) the whole body's CoM, own frame
    frames: BodyPose = field(init=False, repr=False)  # the joints' frames, torso frame (in C)

    def __post_init__(self) -> None:
        self.frames = BodyPose()
        self.frames.set(self.joints)
        self.torso = self._torso_on(self._stance())
        self.com = (self.torso @ np.append(self.frames.com(), 1.0))[:3]
        for _ in range(3):
            self.com_history.append(self.com[:2])

    def _sole_in_torso(self, side: Side) -> Array:
        """(4, 4) a sole's frame in the torso frame, from the joints as they stand."""
        return transform(*self.frames.sole(side))

    def _sole(self, side: Side) -> Array:
        """A sole's pose (4, 4), own frame: on its ankle, turned by its yaw."""
        pose = sole_pose(self.feet[side])
        if self.yaws[side]:
            pose[:3, :3] = rot_z(self.yaws[side])
        return pose

    def _torso_on(self, stance: Side) -> Array:
        return self._sole(stance) @ np.linalg.inv(self._sole_in_torso(stance))

    def _stance(self) -> Side:
        """The foot the body stands on: of the feet on the ground, the one that leaves the
        other sole above ground (no foot may go through the floor)."""
        grounded = [s for s in (Side.LEFT, Side.RIGHT) if self.contacts[s]] or [Side.LEFT]
        for stance_side in grounded:
            torso = self._torso_on(stance_side)
            other = stance_side.other
            if (torso @ self._sole_in_torso(other))[2, 3] >= -CONTACT_M:
                return stance_side
        return grounded[0]

    def torso_world(self) -> Array:
        """(4, 4) the torso's pose in the world, as the last move left it."""
        c, s = np.cos(self.pose.theta_rad), np.sin(self.pose.theta_rad)
        frame = np.eye(4)
        frame[:2, :2] = [[c, -s], [s, c]]
        frame[:2, 3] = self.pose.origin
        return frame @ self.torso

    def apply(self, positions: list[float]) -> None:
        """Joints take their targets; the body pivots on its stance foot; the other foot
        follows its leg, landing when it reaches the ground and lifting when it leaves it."""
        self.joints = list(positions)
        self.frames.set(self.joints)
        stance_side = self._stance()
        torso = self._torso_on(stance_side)
        other = stance_side.other
        frame = torso @ self._sole_in_torso(other)
        sole = frame[:3, 3]
        self.contacts[stance_side] = True
        self.contacts[other] = bool(sole[2] <= CONTACT_M)
        self.feet[other] = np.array([sole[0], sole[1], max(sole[2], 0.0)])
        self.yaws[other] = float(np.arctan2(frame[1, 0], frame[0, 0]))
        self.torso = torso
        self.com = (torso @ np.append(self.frames.com(), 1.0))[:3]
        self.com_history.append(self.com[:2])

    def acceleration_previous(self, ts_s: float) -> Array:
        """The CoM's acceleration at the previous tick (central difference), own frame."""
        older, previous, now = self.com_history
        return (now - 2 * previous + older) / ts_s**2

    def true_zmp_previous(self, ts_s: float) -> Array:
        """ZMP of the previous tick from the central difference of the CoM."""
        height = self.mismatch.com_height_m or self.model_height_m
        offset = np.asarray(self.mismatch.zmp_offset_m)
        acceleration = self.acceleration_previous(ts_s)
        previous = self.com_history[1]
        return previous - height / self.gravity * acceleration + self.slope_bias_own + offset

    def friction_needed(self, ts_s: float) -> float:
        """The friction coefficient the soles needed at the previous tick: |horizontal ground
        force| / normal force = |ẍ/g + tan α| (α the floor's slope along each axis, own frame;
        the ground holds the body against the slope and accelerates its CoM)."""
        height = self.mismatch.com_height_m or self.model_height_m
        tan_slope = -self.slope_bias_own / height
        return float(np.hypot(*(self.acceleration_previous(ts_s) / self.gravity + tan_slope)))


class LipmWorld:
    """The kinematic LIPM world (see the module docstring)."""

    def __init__(self, scenario: Scenario, drawn: bool = True) -> None:
        refused = refusals(scenario)
        if refused:
            raise WorldRefusalError(f"{scenario.source}: " + "; ".join(refused))
        self.scenario = scenario
        self.drawn = KinematicBodies(scenario) if drawn else None  # ≈ 0.1 ms a tick
        self.body_names: list[str] = self.drawn.body_names if self.drawn else []
        self.grasp_tick, self.release_tick = Timeline.of(scenario).grip_ticks or (-1, -1)
        self.destination_xy: tuple[float, float] | None = None
        self.ts_s = scenario.model.ts_s
        self.friction_max = {role: 0.0 for role in ROLES}
        self.slipped_at_tick: dict[str, int | None] = {role: None for role in ROLES}
        self.rngs = {  # the FSRs' noise: a stream per robot, whatever order they are read in
            role: np.random.default_rng([scenario.world.seed, i]) for i, role in enumerate(ROLES)
        }
        self.bodies = {role: self._body(role) for role in ROLES}
        epoch_ns = from_datetime(SIM_EPOCH)
        timeline = Motion(scenario.leader_gait, epoch_ns)
        for action in scenario.task_actions(epoch_ns):
            timeline.on_action(action, timeline.seconds(from_datetime(action.execute_at)))
        self.load_timeline = timeline  # the plan's lift and place: what the hands hold

    def _body(self, role: str) -> KinematicBody:
        scenario = self.scenario
        gait = scenario.gait_of(role)
        mismatch = scenario.body_of(role)
        pose = robot_pose(scenario, role)
        slope = np.deg2rad(np.asarray(scenario.world.floor_slope_deg))
        height = mismatch.com_height_m or scenario.model.com_height_m
        return KinematicBody(
            pose=pose,
            mismatch=mismatch,
            slope_bias_own=(-height * np.tan(slope)) @ pose.rotation,
            model_height_m=scenario.model.com_height_m,
            feet={SIDE_OF[foot]: xyz.copy() for foot, xyz in gait.feet_at(0.0).items()},
            joints=stance(scenario, role),
            gravity=STANDARD_GRAVITY_MPS2,
        )

    def pose(self, role: str) -> Pose2:
        return self.bodies[role].pose

    def sensors(self, role: str, k: int, header: Header, sim_ns: int) -> Sensors:
        body = self.bodies[role]
        held = self.load_timeline.load_kg(max(k - 1, 0) * self.ts_s)
        torso_yaw = float(np.arctan2(body.torso[1, 0], body.torso[0, 0]))  # own frame
        held_shift = load_zmp_shift(body.frames, held, body.frames.com(), torso_yaw)
        zmp = body.true_zmp_previous(self.ts_s) + held_shift
        contacts = {s: body.feet[s][:2] for s in Side if body.contacts[s]}
        weight = body.mismatch.mass_kg * body.gravity
        forces, _ = distribute_weight(zmp, contacts, weight, body.yaws)
        noise = self.scenario.world.zmp_noise_std_m
        if noise > 0:  # each sole's centre of pressure read off, as in MuJoCo (sensing.py)
            draws = {side: self.rngs[role].normal(0.0, noise, 2) for side in Side}
            loads = {side: float(forces[side].sum()) for side in Side}
            total = sum(loads.values())
            if total > 0:
                shift = sum(loads[side] / total * draws[side] for side in Side)
                forces, _ = distribute_weight(zmp + shift, contacts, weight, body.yaws)
        return Sensors(
            **header,
            tick=k,
            joint_angles=body.joints,
            fsr_left=tuple(float(f) for f in forces[Side.LEFT]),  # type: ignore[arg-type]
            fsr_right=tuple(float(f) for f in forces[Side.RIGHT]),  # type: ignore[arg-type]
            gyro=(0.0, 0.0, 0.0),
            accelerometer=(0.0, 0.0, body.gravity),
            torso_angle=(0.0, 0.0),
            sim_ns=sim_ns,
            fsr_tick=max(k - 1, 0),
        )

    def apply(
        self, role: str, positions: list[float], head: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        """The joints' targets (the kinematic world has no head)."""
        self.bodies[role].apply(positions)

    def camera_shots(self, k: int, stamp: Callable[[], Header]) -> dict[str, Shot]:
        """The kinematic world has no cameras (it refuses `[world] camera_hz`)."""
        return {}

    def hold(self, role: str) -> None:
        body = self.bodies[role]
        body.apply(body.joints)

    def advance(self) -> None:
        """Nothing moves between ticks: the bodies took their targets when commanded."""

    def snapshot(self, k: int) -> TickSnapshot:
        robots, torsos = {}, {}
        for role, body in self.bodies.items():
            self._check_friction(role, body, k)
            torsos[role] = body.torso_world()
            robots[role] = RobotSnapshot(
                com_m=body.pose.to_world(np.asarray(body.com_history[-1])),
                feet_m=np.array([body.pose.to_world(body.feet[s][:2]) for s in Side]),
                joint_targets=np.array(body.joints),
                feet_yaw_rad=np.array([body.pose.theta_rad + body.yaws[s] for s in Side]),
                com_height_m=float(body.com[2]),
            )
        if self.drawn is None:
            return TickSnapshot(k, robots)
        joints = {role: body.joints for role, body in self.bodies.items()}
        held = self.grasp_tick <= k < self.release_tick
        return TickSnapshot(k, robots, body_poses=self.drawn.poses(torsos, joints, held))

    def _check_friction(self, role: str, body: KinematicBody, k: int) -> None:
        """The friction the soles needed at tick k − 1, against the floor's."""
        if k < 2:
            return  # the central difference needs two ticks of commanded motion
        needed = body.friction_needed(self.ts_s)
        self.friction_max[role] = max(self.friction_max[role], needed)
        friction = self.scenario.world.friction
        if needed > friction and self.slipped_at_tick[role] is None:
            self.slipped_at_tick[role] = k - 1
            log.error(
                "the %s's soles SLIP at tick %d: the walk needs friction %.2f, the floor has "
                "%.2f (the kinematic world holds them)",
                role,
                k - 1,
                needed,
                friction,
            )

    def physics_track(self) -> None:
        """The kinematic world has no stretcher, contacts or soles."""
        return None

    def close(self) -> None:
        """The kinematic world holds nothing."""

    def report(self) -> dict[str, dict[str, Any]]:
        return {
            role: {
                "clamped_commands": 0,
                "fell_at_tick": None,
                "slipped_at_tick": self.slipped_at_tick[role],
                "friction_needed_max": self.friction_max[role],
            }
            for role in ROLES
        }

    def log_scene(self, recorder: Any) -> None:
        """The bodies' shapes, as the MuJoCo world's (simhost/lipm_bodies.py)."""
        from simhost.scene import log_model

        if self.drawn is not None:
            log_model(recorder, self.drawn.model)
