"""The shared MuJoCo world: both robots and the stretcher in physics, playing the robots'
hardware for simhost's tick protocol (simhost/lockstep.py, the World of simhost/world.py).

The robots are free-floating and stand by contact on their box soles (the FSRs read each
sole's true centre of pressure: simhost/physics/sensing.py); position servos take the joint
targets, each tick's moved to linearly over the tick's physics steps as NAO's DCM interpolates
its timed commands (a target that jumped once per tick rocked a loaded sole at the tick rate).
A target beyond a joint's limit is clamped to it and counted. The hands hold the stretcher
(`connect` equalities) from the grasp to the release. No assistance force exists.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from common.control.formation import Pose2
from common.control.lipm import Array
from common.plant import push_tick
from common.protocol.codec import Header
from common.protocol.messages import Sensors
from common.robot.nao import FSR_ORDER, HEAD_JOINTS, HEAD_LIMITS, JOINT_ORDER, Side
from common.scenario import Scenario
from simhost.approach import stance_error
from simhost.floor import floor_rotation, up_in_floor
from simhost.physics.cameras import Cameras
from simhost.physics.grips import StretcherGrips
from simhost.physics.mismatch import apply_body_mismatch
from simhost.physics.model import (
    TIMESTEP_S,
    WorldSpec,
    world_xml,
)
from simhost.physics.placement import lower_onto_floor, robot_pose, stance, world_spec
from simhost.physics.sensing import ContactReader, fsr_readings, imu_roll_pitch
from simhost.physics.track import PhysicsTrack
from simhost.world import (
    ROLES,
    RobotSnapshot,
    Shot,
    StretcherSnapshot,
    TickSnapshot,
    Timeline,
)

log = logging.getLogger("tandem.world")

FALL_TORSO_HEIGHT_M = 0.18  # the torso origin stands ≈ 0.30 m high
FALL_TILT_RAD = 0.6
SETTLE_S = 0.5  # a robot placed on its soles settles in < 0.5 s


@dataclass
class Body:
    """One robot's handles into the shared model, and its servos' targets over a tick."""

    role: str
    pose: Pose2
    actuators: Array
    qpos: Array
    low: Array
    high: Array
    torso: int
    feet: tuple[int, int]  # the foot (ankle) bodies, left, right
    feet_ids: Array  # the same, as an index
    owns: Array  # (nbody,) bool: its bodies
    soles: tuple[int, ...]  # the sole geoms
    readings: Array  # (18,) its sensordata: orientation 0–3, gyro 4–6, accelerometer 7–9,
    # FSRs left 10–13 and right 14–17 (FSR_ORDER)
    angles: Array  # (24,) its qpos: the joints (JOINT_ORDER), then the head's (HEAD_JOINTS)
    head_actuators: tuple[int, ...] = ()
    clamped: int = 0
    fell_at_tick: int | None = None
    approach_error: tuple[float, float] | None = None  # m, rad from the grasp pose at the grasp
    ramp_from: Array | None = None  # the servos' targets at the tick's start …
    ramp_to: Array | None = None  # … and at its end
    steps: Array | None = field(default=None, repr=False)  # (substeps, 22) the ramp


def _body(m: mujoco.MjModel, d: mujoco.MjData, scenario: Scenario, role: str) -> Body:
    """One robot's handles into the shared model, its joints put in their stance."""
    names = [f"{role}_{j}" for j in JOINT_ORDER]
    actuators = np.array([m.actuator(n).id for n in names])
    qpos = np.array([m.joint(n).qposadr[0] for n in names])
    joints = stance(scenario, role)
    d.qpos[qpos] = joints
    d.ctrl[actuators] = joints
    head = np.array([m.joint(f"{role}_{j}").qposadr[0] for j in HEAD_JOINTS])

    def address(sensor: str, size: int) -> list[int]:
        start = int(m.sensor(f"{role}_{sensor}").adr[0])
        return list(range(start, start + size))

    fsr = [f"fsr_{side.value}_{c}" for side in Side for c in FSR_ORDER]
    return Body(
        role=role,
        pose=robot_pose(scenario, role),
        actuators=actuators,
        qpos=qpos,
        low=np.array([m.jnt_range[m.joint(n).id][0] for n in names]),
        high=np.array([m.jnt_range[m.joint(n).id][1] for n in names]),
        torso=m.body(f"{role}_torso").id,
        feet=(m.body(f"{role}_left_foot").id, m.body(f"{role}_right_foot").id),
        feet_ids=np.array([m.body(f"{role}_{s}_foot").id for s in ("left", "right")]),
        owns=np.array([m.body(b).name.startswith(f"{role}_") for b in range(m.nbody)]),
        soles=tuple(m.geom(f"{role}_{side.value}_sole").id for side in Side),
        readings=np.array(
            address("orientation", 4)
            + address("gyro", 3)
            + address("accelerometer", 3)
            + [a for name in fsr for a in address(name, 1)]
        ),
        angles=np.concatenate([qpos, head]),
        head_actuators=tuple(m.actuator(f"{role}_{j}").id for j in HEAD_JOINTS),
    )


class MujocoWorld:
    """Both robots and the stretcher in MuJoCo (see the module docstring)."""

    def __init__(
        self, scenario: Scenario, grasp: bool = True, friction: float | None = None
    ) -> None:
        self.scenario = scenario
        self.grasp = grasp
        slope = scenario.world.floor_slope_deg
        self.floor_rotation = floor_rotation(slope)  # the floor's frame (MuJoCo's) in the true
        self.up = up_in_floor(slope)  # … and the true vertical in it (simhost/floor.py)
        self.spec: WorldSpec = world_spec(scenario, friction)
        self.model = mujoco.MjModel.from_xml_string(world_xml(self.spec))
        apply_body_mismatch(self.model, scenario)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.hands = StretcherGrips(m, self.data, self.spec)
        self.stretcher = self.hands.stretcher
        assert self.spec.stretcher is not None and self.spec.stretcher.destination_xy is not None
        self.destination_xy: tuple[float, float] | None = self.spec.stretcher.destination_xy
        self.timeline = Timeline.of(scenario)
        self.rngs = {  # the FSRs' noise: a stream per robot, whatever order they are read in
            role: np.random.default_rng([scenario.world.seed, i]) for i, role in enumerate(ROLES)
        }
        grip = self.timeline.grip_ticks
        self.grasp = grasp and grip is not None  # walking alone: the hands never close
        self.grasp_tick, self.release_tick = grip or (-1, -1)
        self.tick = 0
        self.ts_s = scenario.model.ts_s
        self.substeps = max(1, round(self.ts_s / TIMESTEP_S))
        self._fractions = (np.arange(self.substeps) + 1.0) / self.substeps  # of the ramp
        self.bodies = {role: _body(m, self.data, scenario, role) for role in ROLES}
        self._gathers = (  # what a snapshot reads of both robots: torsos, feet, servos
            np.array([b.torso for b in self.bodies.values()]),
            np.concatenate([b.feet_ids for b in self.bodies.values()]),
            np.concatenate([b.actuators for b in self.bodies.values()]),
        )
        hz = scenario.world.camera_hz
        self.cameras = Cameras(m, ROLES, hz, self.ts_s) if hz > 0 else None
        self.body_names = [m.body(b).name for b in range(1, m.nbody)]
        self.contacts = ContactReader(
            m,
            {role: b.owns for role, b in self.bodies.items()},
            {role: b.soles for role, b in self.bodies.items()},
        )
        self._up = tuple(self.up.tolist())
        lower_onto_floor(m, self.data, list(ROLES))
        mujoco.mj_forward(m, self.data)
        for _ in range(round(SETTLE_S / TIMESTEP_S)):  # stand on the soles before tick 0
            mujoco.mj_step(m, self.data)

    # --- the hardware -------------------------------------------------------------------
    def pose(self, role: str) -> Pose2:
        return self.bodies[role].pose

    def sensors(self, role: str, k: int, header: Header, sim_ns: int) -> Sensors:
        """The robot's sensors now: one gather of its joints, one of its sensors (Body)."""
        body, d = self.bodies[role], self.data
        angles = d.qpos[body.angles].tolist()
        r = d.sensordata[body.readings].tolist()
        roll, pitch = imu_roll_pitch(r[0:4], self.floor_rotation)
        noise, rng = self.scenario.world.zmp_noise_std_m, self.rngs[role]
        left, right = (
            fsr_readings(
                side,
                [max(f, 0.0) for f in r[start : start + 4]],
                rng.normal(0.0, noise, 2) if noise > 0 else None,
            )
            for side, start in ((Side.LEFT, 10), (Side.RIGHT, 14))
        )
        return Sensors(
            **header,
            tick=k,
            joint_angles=angles[: len(JOINT_ORDER)],
            fsr_left=left,
            fsr_right=right,
            gyro=(r[4], r[5], r[6]),
            accelerometer=(r[7], r[8], r[9]),
            torso_angle=(roll, pitch),
            sim_ns=sim_ns,
            fsr_tick=k,
            head_angles=(angles[-2], angles[-1]),
        )

    def apply(
        self, role: str, positions: list[float], head: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        """This tick's targets, clamped to the joints' limits: the servos move to them over the
        tick, from where the last tick left them (the head's servos: to its targets)."""
        body, ctrl = self.bodies[role], self.data.ctrl
        for actuator, joint, angle in zip(body.head_actuators, HEAD_JOINTS, head, strict=True):
            low, high = HEAD_LIMITS[joint]
            ctrl[actuator] = min(max(angle, low), high)
        target = np.asarray(positions, dtype=float)
        clipped = np.minimum(np.maximum(target, body.low), body.high)
        if float(np.abs(clipped - target).max()) > 1e-9:
            body.clamped += 1
        start = ctrl[body.actuators]
        body.steps = start + self._fractions[:, None] * (clipped - start)

    def camera_shots(self, k: int, stamp: Callable[[], Header]) -> dict[str, Shot]:
        if self.cameras is None:
            return {}
        return self.cameras.shots(k, stamp, self.data)

    def hold(self, role: str) -> None:
        """The servos keep their last targets."""
        self.bodies[role].steps = None

    def advance(self) -> None:
        """One tick of physics: the grasp or release if due, a push if due, the servos ramped
        over the tick's physics steps."""
        self.tick += 1
        if self.grasp and self.tick in (self.grasp_tick, self.release_tick):
            held = self.tick == self.grasp_tick
            if held:
                self._approach_errors()
                self.hands.to_the_hands()
            self.hands.close(held)
            log.info(
                "tick %d: stretcher %s",
                self.tick,
                "grasped" if held else "released",
                extra={"tick": self.tick},  # the run's event log puts it at its tick
            )
        pushed = self._push_forces(self.tick - 1)
        ctrl = self.data.ctrl
        ramp = np.repeat(ctrl[None], self.substeps, axis=0)  # (substeps, nu) every servo's
        for body in self.bodies.values():
            if body.steps is not None:
                ramp[:, body.actuators] = body.steps
        for step in range(self.substeps):
            ctrl[:] = ramp[step]
            mujoco.mj_step(self.model, self.data)
            if step == 0 and pushed:
                self.data.xfrc_applied[:] = 0.0  # an impulse: one physics step long
        for body in self.bodies.values():
            body.steps = None

    def _push_forces(self, k: int) -> bool:
        """Pushes of the scenario (`[world.<role>] pushes`, time from the walk's start, impulse
        in the leader's frame) due in tick k (the tick nearest the walk's start plus its time,
        common/plant.py push_tick): each as a force on its robot's torso for one physics step
        (F = J / dt). True when one is applied."""
        walk = self.timeline.tick(self.timeline.walk_start_s)
        pushed = False
        for role, body in self.bodies.items():
            for push in self.scenario.body_of(role).pushes:
                if walk + push_tick(push.time_s, self.ts_s) == k:
                    self.data.xfrc_applied[body.torso, :3] += (
                        np.array([*push.impulse_ns, 0.0]) / TIMESTEP_S
                    )
                    pushed = True
                    log.info(
                        "tick %d: push of %s N·s on the %s's torso",
                        k,
                        push.impulse_ns,
                        role,
                        extra={"tick": k},
                    )
        return pushed

    def _approach_errors(self) -> None:
        """Where each robot stands as the hands close, against its grasp pose (the world's
        truth of `[approach]`; without one, the start it was put at)."""
        d = self.data
        for role, body in self.bodies.items():
            gait = self.scenario.gait_of(role)
            ankles = np.mean([xyz[:2] for xyz in gait.feet_at(0.0).values()], axis=0)
            yaws = np.arctan2(d.xmat[body.feet_ids, 3], d.xmat[body.feet_ids, 0])
            body.approach_error = stance_error(
                d.xpos[body.feet_ids, :2], yaws, body.pose.to_world(ankles), body.pose.theta_rad
            )
            log.info(
                "the %s stands %.1f mm and %.2f° from its grasp pose as the hands close",
                role, 1e3 * body.approach_error[0], np.degrees(body.approach_error[1]),
            )  # fmt: skip

    # --- what a tick left ---------------------------------------------------------------
    def snapshot(self, k: int) -> TickSnapshot:
        """What the tick left, copied cheaply (the contacts raw: PhysicsTrack derives from them
        at the run's end); a fall is seen, and logged, at its tick."""
        d = self.data
        robots = self._robots(k)
        forces = self.hands.forces()
        held = self.grasp and self.grasp_tick <= self.tick < self.release_tick
        stretcher = StretcherSnapshot(
            held=bool(held),
            tilt_rad=self._tilt(d.xmat[self.stretcher, 2::3]),
            internal_force_n=self.hands.internal_force_n(forces),
            hand_forces_n=np.sqrt((forces * forces).sum(axis=1)),
            height_m=float(d.xpos[self.stretcher, 2]),
            position_m=d.xpos[self.stretcher].copy(),
        )
        poses = np.concatenate((d.xpos[1:], d.xquat[1:]), axis=1)
        return TickSnapshot(k, robots, stretcher, poses, self.contacts.read(d))

    def _robots(self, k: int) -> dict[str, RobotSnapshot]:
        """Each robot's body now, both robots' read in one gather per field."""
        d, (torsos, feet, actuators) = self.data, self._gathers
        z_axes = d.xmat[torsos, 2::3]  # (robots, 3) each torso rotation's third column
        heights = d.xpos[torsos, 2].tolist()
        coms = d.subtree_com[torsos]
        ankles = d.xpos[feet, :2]  # (2 robots, 2): left, right per robot
        rotations = d.xmat[feet]
        yaws = np.arctan2(rotations[:, 3], rotations[:, 0])
        targets = d.ctrl[actuators].reshape(len(torsos), -1)
        robots = {}
        for i, (role, body) in enumerate(self.bodies.items()):
            tilt = self._tilt(z_axes[i])
            _see_fall(body, k, heights[i], tilt)
            robots[role] = RobotSnapshot(
                com_m=coms[i, :2],
                feet_m=ankles[2 * i : 2 * i + 2],
                feet_yaw_rad=yaws[2 * i : 2 * i + 2],
                torso_z_axis=z_axes[i],
                tilt_rad=tilt,
                fell=body.fell_at_tick is not None,
                joint_targets=targets[i],
                com_height_m=float(coms[i, 2]),
            )
        return robots

    def _tilt(self, z_axis: Array) -> float:
        """A body's lean (rad) from the true vertical, from its up axis in the floor's frame
        (simhost/floor.py tilt_from_vertical, on floats)."""
        x, y, z = z_axis.tolist()
        ux, uy, uz = self._up
        return math.acos(min(max(x * ux + y * uy + z * uz, -1.0), 1.0))

    def true_cop(self, role: str) -> Array:
        """The robot's true centre of pressure (x, y), world frame, now."""
        cops = self.contacts.centres_of_pressure([self.contacts.read(self.data)])
        return np.asarray(cops[0, self.contacts.roles.index(role)])

    def physics_track(self) -> PhysicsTrack:
        """The books of what only this world has (the stretcher, contacts, soles)."""
        assert self.destination_xy is not None
        return PhysicsTrack(
            {role: b.pose for role, b in self.bodies.items()}, self.destination_xy, self.contacts
        )

    def close(self) -> None:
        """The cameras' renderers (an OpenGL context is its thread's: closed here, in the
        thread that rendered, not by the collector in another)."""
        if self.cameras is not None:
            self.cameras.close()

    def report(self) -> dict[str, dict[str, Any]]:
        return {
            role: {
                "clamped_commands": b.clamped,
                "fell_at_tick": b.fell_at_tick,
                **(
                    {}
                    if b.approach_error is None
                    else {
                        "grasp_pose_error_m": b.approach_error[0],
                        "grasp_pose_error_deg": float(np.degrees(b.approach_error[1])),
                    }
                ),
            }
            for role, b in self.bodies.items()
        }

    # --- the recording ------------------------------------------------------------------
    def log_scene(self, recorder: Any) -> None:
        """Each geom as its primitive, fixed in its body's entity (simhost/scene.py)."""
        from simhost.scene import log_model

        log_model(recorder, self.model)


def _see_fall(body: Body, k: int, height_m: float, tilt_rad: float) -> None:
    """A robot's fall, logged at its first tick: the torso too low or leaning too far."""
    if body.fell_at_tick is None and (height_m < FALL_TORSO_HEIGHT_M or tilt_rad > FALL_TILT_RAD):
        body.fell_at_tick = k
        log.error(
            "the %s FELL at tick %d: torso at %.3f m, tilt %.2f rad",
            body.role,
            k,
            height_m,
            tilt_rad,
            extra={"tick": k},
        )
