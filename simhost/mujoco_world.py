"""simhost's MuJoCo world: both robots and the stretcher in physics, playing the robots' hardware
over the lockstep protocol (simhost/lockstep.py).

The robots are free-floating and stand by contact on their box soles (the FSRs read each sole's
true centre of pressure: fsr_readings); position servos take the joint targets, each tick's
moved to linearly over the tick's physics steps as NAO's DCM interpolates its timed commands
(MujocoRobot.ramp). Each tick the world steps ⌈Ts / 1 ms⌉ physics steps. A target beyond a
joint's limit is clamped to it and counted (it never reaches the physics as is); a NaN cannot
arrive (the decoder refuses it). No assistance force exists.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from common.clock import from_datetime
from common.control.formation import Pose2
from common.control.lipm import Array
from common.plant import NAO_MASS_KG
from common.protocol.messages import Sensors
from common.robot.arm import grasp_pose, mirrored
from common.robot.body import (
    join_joints,
    roll_pitch,
    sole_shares,
    solve_whole_body,
    whole_body_com,
)
from common.robot.body_control import standing_joints
from common.robot.motion import Motion
from common.robot.nao import FSR_ORDER, JOINT_ORDER, Side
from common.scenario import Scenario
from common.scenario.schema import BodySettings
from common.transport.config import SessionConfig
from common.viz.recorder import RunRecorder
from simhost.floor import (
    floor_rotation,
    gravity_in_floor,
    tilt_from_vertical,
    up_in_floor,
)
from simhost.lockstep import LockstepWorld, WorldRobot
from simhost.mjcf import (
    HANDLE_AXES,
    TIMESTEP_S,
    RobotPlacement,
    StretcherSpec,
    WorldSpec,
    grip_name,
    handle_joint_name,
    sole_corners,
    world_xml,
)
from simhost.support import convex_hull, margin_inside

FALL_TORSO_HEIGHT_M = 0.18  # the torso origin stands ≈ 0.30 m high
FALL_TILT_RAD = 0.6
SETTLE_S = 0.5  # physics-notes: a robot placed on its soles settles in < 0.5 s


@dataclass
class MujocoRobot(WorldRobot):
    """A robot's handles into the shared MuJoCo model."""

    model: mujoco.MjModel | None = None
    data: mujoco.MjData | None = None
    actuators: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    qpos: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    low: np.ndarray = field(default_factory=lambda: np.zeros(0))
    high: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torso: int = 0
    feet: dict[Side, int] = field(default_factory=dict)  # the foot (ankle) bodies
    bodies: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # by body id
    soles: tuple[int, ...] = ()  # the sole geoms
    fsr: dict[Side, list[int]] = field(default_factory=dict)
    gyro: int = 0
    accelerometer: int = 0
    orientation: int = 0
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))  # true vertical
    clamped: int = 0
    fell_at_tick: int | None = None
    target_from: np.ndarray | None = None  # the servos' targets at the tick's start …
    target_to: np.ndarray | None = None  # … and at its end (apply)

    def apply(self, positions: list[float]) -> None:
        """This tick's targets, clamped to the joints' limits: the servos move to them over
        the tick (ramp), from where the last tick left them."""
        assert self.data is not None
        target = np.asarray(positions, dtype=float)
        clipped = np.clip(target, self.low, self.high)
        if np.any(np.abs(clipped - target) > 1e-9):
            self.clamped += 1
        self.target_from = self.data.ctrl[self.actuators].copy()
        self.target_to = clipped

    def hold(self) -> None:
        """The servos keep their last targets."""
        self.target_from = self.target_to = None

    def ramp(self, fraction: float) -> None:
        """The servos' targets `fraction` (0 … 1) of the way through this tick: linear from
        the last targets to this tick's. A target that jumps at each tick instead rocks a
        loaded sole at the tick rate: its load swung ±25 % within each tick in single
        support, and an FSR read at the tick's end saw the swing's peak (docs/physics.md)."""
        if self.target_from is None or self.target_to is None:
            return
        assert self.data is not None
        self.data.ctrl[self.actuators] = self.target_from + fraction * (
            self.target_to - self.target_from
        )

    def com(self) -> Array:
        assert self.data is not None
        return self.pose.to_local(self.data.subtree_com[self.torso][:2])

    def torso_z_axis(self) -> Array:
        """The torso's up axis in the world (x, y: its lean)."""
        assert self.data is not None
        return np.asarray(self.data.xmat[self.torso].reshape(3, 3)[:, 2].copy())

    def tilt_rad(self) -> float:
        return tilt_from_vertical(self.torso_z_axis(), self.up)


def fsr_readings(side: Side, quarter_loads: Array) -> tuple[float, float, float, float]:
    """A sole's four FSR readings (FSR_ORDER) from the normal loads on its quarters.

    MuJoCo puts a box's contact forces at its corners, so a quarter's load acts at its corner
    of the sole, not at its FSR: read as-is the FSRs would see the centre of pressure move
    only (FSR spacing / sole length ≈ 0.64) as far as it does. The sole's load and true centre
    of pressure are taken from the corners and spread over the four FSRs as a rigid plate on
    four load cells does (common.robot.body.sole_shares): exact inside the FSRs'
    polygon, pinned to its edge outside it, as a real sole's FSRs are."""
    total = float(quarter_loads.sum())
    if total <= 0.0:
        return (0.0, 0.0, 0.0, 0.0)
    cop = quarter_loads @ sole_corners(side) / total
    a, b, c, e = (float(v) for v in sole_shares(side, cop) * total)
    return (a, b, c, e)


def grip_ticks(scenario: Scenario, epoch_ns: int) -> tuple[int, int]:
    """Ticks at which the hands close on the handles (the grasp's end) and open (release)."""
    actions = scenario.task_actions(epoch_ns)
    by_command = {a.command: a for a in actions}
    ts_ns = scenario.model.ts_s * 1e9
    grasp = by_command["grasp"]
    grasp_end = from_datetime(grasp.execute_at) + grasp.params.get("duration_s", 0.0) * 1e9
    release = from_datetime(by_command["release"].execute_at)
    return round((grasp_end - epoch_ns) / ts_ns), round((release - epoch_ns) / ts_ns)


def lower_onto_floor(model: mujoco.MjModel, data: mujoco.MjData, robots: list[str]) -> None:
    """Lower each robot until the bottom of its lower (flat) sole touches the floor (physics-notes
    pitfall 5: it then settles in < 0.5 s without bouncing)."""
    mujoco.mj_kinematics(model, data)
    for role in robots:
        soles = [model.geom(f"{role}_{s.value}_sole").id for s in Side]
        lowest = min(data.geom_xpos[g][2] - model.geom_size[g][2] for g in soles)
        data.qpos[model.joint(f"{role}_root").qposadr[0] + 2] -= lowest


def torso_placement(scenario: Scenario, role: str, pose: Pose2) -> RobotPlacement:
    """Where a robot's torso stands so that its feet are where its gait starts: the start
    pose puts the whole-body CoM (not the torso) over the start ZMP."""
    gait = scenario.gait_of(role)
    joints = standing_joints(Motion(gait, 0), gait.start_zmp_m, scenario.model.com_height_m)
    own = np.asarray(gait.start_zmp_m) - whole_body_com(joints)[:2]
    x, y = pose.to_world(own)
    return RobotPlacement(role, float(x), float(y), pose.theta_rad)


def robot_placements(scenario: Scenario) -> tuple[RobotPlacement, ...]:
    """Both robots' torsos: the leader's frame is the world's, the follower at its pose."""
    return (
        torso_placement(scenario, "leader", Pose2(0.0, 0.0, 0.0)),
        torso_placement(scenario, "follower", scenario.follower_pose),
    )


def stretcher_at_the_hands(
    scenario: Scenario, placements: tuple[RobotPlacement, ...], friction: float | None = None
) -> WorldSpec:
    """A world whose stretcher handles sit where the hands are when grasping (physics-notes
    pitfall 7: build once, read the hands, put the handles exactly there)."""
    probe_spec = WorldSpec(placements)
    model = mujoco.MjModel.from_xml_string(world_xml(probe_spec))
    data = mujoco.MjData(model)
    for placement in placements:
        role = placement.name
        gait = scenario.gait_of(role)
        zc = scenario.model.com_height_m
        rest = standing_joints(Motion(gait, 0), gait.start_zmp_m, zc)
        # at the grasp's end the arms reach and the whole-body IK has moved the torso back
        # to keep the CoM over the start: the hands are where that pose puts them
        pose = grasp_pose(scenario.task.lift_height_m)
        reach = {side: np.array(mirrored(pose, side)) for side in Side}
        feet = Motion(gait, 0).feet(0.0)
        legs, _ = solve_whole_body(gait.start_zmp_m, zc, feet, reach)
        joints = join_joints(legs, reach)
        shift_own = whole_body_com(rest)[:2] - whole_body_com(joints)[:2]
        heading = placement.yaw_rad
        rotation = np.array(
            [[np.cos(heading), -np.sin(heading)], [np.sin(heading), np.cos(heading)]]
        )
        root = model.joint(f"{role}_root").qposadr[0]
        data.qpos[root : root + 2] += rotation @ shift_own
        for name, value in zip(JOINT_ORDER, joints, strict=True):
            data.qpos[model.joint(f"{role}_{name}").qposadr[0]] = value
    lower_onto_floor(model, data, [p.name for p in placements])  # as the world will put them
    mujoco.mj_kinematics(model, data)
    hands = {
        f"{p.name}_{s.value}_hand": data.site_xpos[model.site(f"{p.name}_{s.value}_hand").id]
        for p in placements
        for s in Side
    }
    leader = [hands["leader_left_hand"], hands["leader_right_hand"]]
    follower = [hands["follower_left_hand"], hands["follower_right_hand"]]
    near_x = float(np.mean([h[0] for h in leader]))
    far_x = float(np.mean([h[0] for h in follower]))
    width = float(np.mean([abs(a[1] - b[1]) for a, b in (leader, follower)]))
    height = float(np.mean([h[2] for h in hands.values()]))
    length = scenario.world.stretcher_length_m
    center = np.array([(near_x + far_x) / 2, 0.0])
    gait = scenario.leader_gait  # the leader's frame is the world's
    walked = np.mean(list(gait.final_feet_zmp.values()), axis=0) - np.asarray(gait.start_zmp_m)
    stretcher = StretcherSpec(
        length_m=length,
        mass_kg=scenario.world.stretcher_mass_kg,
        width_m=width,
        center_xy=(float(center[0]), float(center[1])),
        height_m=height,
        handle_inset_m=(length - (far_x - near_x)) / 2,
        destination_xy=(float(center[0] + walked[0]), float(center[1] + walked[1])),
    )
    grips = (
        ("leader_left_hand", "stretcher_handle_near_left"),
        ("leader_right_hand", "stretcher_handle_near_right"),
        ("follower_left_hand", "stretcher_handle_far_right"),
        ("follower_right_hand", "stretcher_handle_far_left"),
    )
    gravity = gravity_in_floor(scenario.world.floor_slope_deg)
    return WorldSpec(
        placements,
        stretcher,
        friction=scenario.world.friction if friction is None else friction,
        grips=grips,
        gravity_mps2=tuple(gravity),
    )


class MujocoWorld(LockstepWorld[MujocoRobot]):
    """Both robots and the stretcher in MuJoCo, lockstep."""

    def __init__(
        self,
        scenario: Scenario,
        run: str,
        session: SessionConfig,
        command_timeout_s: float | None = None,
        max_sim_s: float | None = None,
        metrics_out: Path | None = None,
        recorder: RunRecorder | None = None,
        grasp: bool = True,
        friction: float | None = None,
        real_time: bool = False,
    ) -> None:
        self.grasp = grasp  # the hands hold the stretcher between grasp and release
        slope = scenario.world.floor_slope_deg
        self.floor_rotation = floor_rotation(slope)  # the floor's frame (MuJoCo's) in the true
        self.up = up_in_floor(slope)  # … and the true vertical in it (simhost/floor.py)
        spec = stretcher_at_the_hands(scenario, robot_placements(scenario), friction)
        self.model = mujoco.MjModel.from_xml_string(world_xml(spec))
        self._scale_masses(scenario)
        self.data = mujoco.MjData(self.model)
        self.grips = [self.model.equality(grip_name(hand)).id for hand, _ in spec.grips]
        self.grip_sites = [
            (self.model.site(hand).id, self.model.site(handle).id) for hand, handle in spec.grips
        ]
        self.stretcher = self.model.body("stretcher").id
        assert spec.stretcher is not None and spec.stretcher.destination_xy is not None
        self.destination_xy = spec.stretcher.destination_xy
        self.handle_bodies = [self.model.body(handle).id for _, handle in spec.grips]
        self.handle_joints = np.array(
            [
                self.model.joint(handle_joint_name(handle, axis)).id
                for _, handle in spec.grips
                for axis in HANDLE_AXES
            ]
        )
        self.handle_qpos = self.model.jnt_qposadr[self.handle_joints]
        self.handle_dofs = self.model.jnt_dofadr[self.handle_joints]
        self.feet_series: dict[str, list[list[Array]]] = {"leader": [], "follower": []}
        self.true_cop_series: dict[str, list[Array]] = {"leader": [], "follower": []}
        self.torso_series: dict[str, list[Array]] = {"leader": [], "follower": []}
        self.support_series: dict[str, list[Array]] = {"leader": [], "follower": []}
        self.stretcher_series: dict[str, list[Any]] = {
            k: [] for k in ("held", "tilt_rad", "internal_force_n", "hand_force_n", "height_m")
        }
        self.grasp_tick, self.release_tick = grip_ticks(scenario, self.epoch_ns_of())
        self.tick = 0
        self.substeps = max(1, round(scenario.model.ts_s / TIMESTEP_S))
        super().__init__(
            scenario, run, session, command_timeout_s, max_sim_s, metrics_out, recorder, real_time
        )
        self._place_on_floor()
        for _ in range(round(SETTLE_S / TIMESTEP_S)):  # stand on the soles before tick 0
            mujoco.mj_step(self.model, self.data)

    def _robot(self, role: str, pose: Pose2, mismatch: BodySettings) -> MujocoRobot:
        m, d = self.model, self.data
        scenario = self.scenario
        gait = scenario.gait_of(role)
        joints = standing_joints(
            Motion(gait, self.epoch_ns), gait.start_zmp_m, scenario.model.com_height_m
        )
        names = [f"{role}_{j}" for j in JOINT_ORDER]
        actuators = np.array([m.actuator(n).id for n in names])
        qpos = np.array([m.joint(n).qposadr[0] for n in names])
        low = np.array([m.jnt_range[m.joint(n).id][0] for n in names])
        high = np.array([m.jnt_range[m.joint(n).id][1] for n in names])
        d.qpos[qpos] = joints
        d.ctrl[actuators] = joints
        fsr = {
            side: [int(m.sensor(f"{role}_fsr_{side.value}_{c}").adr[0]) for c in FSR_ORDER]
            for side in Side
        }
        return MujocoRobot(
            role=role,
            pose=pose,
            model=m,
            data=d,
            actuators=actuators,
            qpos=qpos,
            low=low,
            high=high,
            torso=m.body(f"{role}_torso").id,
            feet={side: m.body(f"{role}_{side.value}_foot").id for side in Side},
            bodies=np.array([m.body(b).name.startswith(f"{role}_") for b in range(m.nbody)]),
            soles=tuple(m.geom(f"{role}_{side.value}_sole").id for side in Side),
            fsr=fsr,
            gyro=int(m.sensor(f"{role}_gyro").adr[0]),
            accelerometer=int(m.sensor(f"{role}_accelerometer").adr[0]),
            orientation=int(m.sensor(f"{role}_orientation").adr[0]),
            up=self.up,
        )

    def _place_on_floor(self) -> None:
        lower_onto_floor(self.model, self.data, list(self.robots))
        mujoco.mj_forward(self.model, self.data)

    def sensors(self, robot: MujocoRobot, k: int) -> Sensors:
        d = self.data
        q = d.qpos[robot.qpos]
        in_floor = np.empty(9)
        mujoco.mju_quat2Mat(in_floor, d.sensordata[robot.orientation : robot.orientation + 4])
        roll, pitch = roll_pitch(self.floor_rotation @ in_floor.reshape(3, 3))
        forces = {
            side: fsr_readings(side, np.maximum(d.sensordata[robot.fsr[side]], 0.0))
            for side in Side
        }
        gyro = d.sensordata[robot.gyro : robot.gyro + 3]
        accelerometer = d.sensordata[robot.accelerometer : robot.accelerometer + 3]
        return Sensors(
            **self.stamper.header(),
            tick=k,
            joint_angles=[float(v) for v in q],
            fsr_left=forces[Side.LEFT],
            fsr_right=forces[Side.RIGHT],
            gyro=tuple(float(v) for v in gyro),  # type: ignore[arg-type]
            accelerometer=tuple(float(v) for v in accelerometer),  # type: ignore[arg-type]
            torso_angle=(roll, pitch),
            sim_ns=self.clock.now_ns(),
            fsr_tick=k,
        )

    def epoch_ns_of(self) -> int:
        from common.clock import SIM_EPOCH, from_datetime

        return from_datetime(SIM_EPOCH)

    def advance(self) -> None:
        self.tick += 1
        if self.grasp and self.tick in (self.grasp_tick, self.release_tick):
            held = self.tick == self.grasp_tick
            if held:
                self._stretcher_to_the_hands()
            self.data.eq_active[self.grips] = 1 if held else 0
            logging.getLogger("tandem.world").info(
                "tick %d: stretcher %s", self.tick, "grasped" if held else "released"
            )
        pushed = self._push_forces(self.tick - 1)
        for step in range(self.substeps):
            for robot in self.robots.values():
                robot.ramp((step + 1) / self.substeps)
            mujoco.mj_step(self.model, self.data)
            if step == 0 and pushed:
                self.data.xfrc_applied[:] = 0.0  # an impulse: one physics step long

    def record_tick(self) -> None:
        """The tick's world series (_record_tick) and each robot's fall (torso height, tilt)."""
        self._record_tick()
        for robot in self.robots.values():
            if robot.fell_at_tick is None and (
                self.data.xpos[robot.torso][2] < FALL_TORSO_HEIGHT_M
                or robot.tilt_rad() > FALL_TILT_RAD
            ):
                robot.fell_at_tick = len(self.com_world[robot.role])
                self.log_fall(robot)

    def _scale_masses(self, scenario: Scenario) -> None:
        """`[plant.<role>] mass_kg`: the body is that heavy (every link scaled, the CoM where it
        was) while the robot's own model keeps NAO's mass. `com_raise_m`: the whole body's
        CoM sits that much higher (lower, < 0) than the robot's link table puts it — the
        torso's and the head's CoMs are moved up by raise · M / (m_torso + m_head).
        `zmp_offset_m` (x, y, the robot's frame): the whole body's CoM sits that far from where
        the link table puts it, so that standing, its ZMP does — the LIPM world's unmodelled
        ZMP offset, made by mass (the torso's and head's CoMs moved the same way)."""
        m = self.model
        for role, body in (("leader", scenario.leader_body), ("follower", scenario.follower_body)):
            scale = body.mass_kg / NAO_MASS_KG
            ids = [b for b in range(m.nbody) if m.body(b).name.startswith(f"{role}_")]
            if abs(scale - 1.0) > 1e-9:
                m.body_mass[ids] *= scale
                m.body_inertia[ids] *= scale
            shift = np.array([*body.zmp_offset_m, body.com_raise_m])
            if np.any(shift != 0.0):
                upper = [m.body(f"{role}_{name}").id for name in ("torso", "head")]
                share = m.body_mass[ids].sum() / m.body_mass[upper].sum()
                m.body_ipos[upper] += shift * share
        mujoco.mj_setConst(m, mujoco.MjData(m))

    def _stretcher_to_the_hands(self) -> None:
        """The hands close on the handles where the hands are: the stretcher (resting on its
        stands) is moved by the handles' mean miss (millimetres: the robots sink into the
        floor's soft contact), then each handle's mount is rested where its hand is, so that
        the grips close with no force."""
        m, d = self.model, self.data
        miss = np.mean(
            [d.site_xpos[hand] - d.site_xpos[handle] for hand, handle in self.grip_sites], axis=0
        )
        root = m.joint("stretcher_root").qposadr[0]
        d.qpos[root : root + 3] += miss
        mujoco.mj_forward(m, d)
        frame = d.xmat[self.stretcher].reshape(3, 3)
        for (hand, handle), body in zip(self.grip_sites, self.handle_bodies, strict=True):
            m.body_pos[body] += frame.T @ (d.site_xpos[hand] - d.site_xpos[handle])
        mujoco.mj_forward(m, d)

    def contacts(self) -> tuple[set[int], dict[str, Array]]:
        """One walk over MuJoCo's contacts: the geoms in contact now, and each robot's true
        centre of pressure (x, y), world frame, from the contact forces on its bodies (what no
        sensor clips; NaN when nothing touches it)."""
        m, d = self.model, self.data
        touching: set[int] = set()
        sums = {role: np.zeros(3) for role in self.robots}  # Σ f_z, Σ (p × f)_x, Σ (p × f)_y
        local = np.zeros(6)
        for i in range(d.ncon):
            contact = d.contact[i]
            touching.update((int(contact.geom1), int(contact.geom2)))
            body1, body2 = m.geom_bodyid[contact.geom1], m.geom_bodyid[contact.geom2]
            roles = [
                r for r, robot in self.robots.items() if robot.bodies[body1] or robot.bodies[body2]
            ]
            if not roles:
                continue
            mujoco.mj_contactForce(m, d, i, local)
            f = contact.frame.reshape(3, 3).T @ local[:3]
            x, y, z = contact.pos
            moment = np.array([f[2], y * f[2] - z * f[1], z * f[0] - x * f[2]])
            for role in roles:
                sums[role] += moment
        cops = {
            role: np.full(2, np.nan) if fz <= 1e-9 else np.array([-my / fz, mx / fz])
            for role, (fz, mx, my) in sums.items()
        }
        return touching, cops

    def true_cop(self, robot: MujocoRobot) -> Array:
        """The robot's true centre of pressure (x, y), world frame (contacts)."""
        return self.contacts()[1][robot.role]

    def _record_tick(self) -> None:
        """This tick's world series: the stretcher's state and forces; each robot's feet, true
        centre of pressure, torso lean and support polygon."""
        held = bool(self.grasp) and self.grasp_tick <= self.tick < self.release_tick
        forces = self.grip_forces()
        self.stretcher_series["held"].append(float(held))
        self.stretcher_series["tilt_rad"].append(self.stretcher_tilt_rad())
        self.stretcher_series["internal_force_n"].append(self.internal_force_n(forces))
        self.stretcher_series["hand_force_n"].append(np.linalg.norm(forces, axis=1))
        self.stretcher_series["height_m"].append(float(self.data.xpos[self.stretcher][2]))
        touching, cops = self.contacts()
        for role, robot in self.robots.items():
            self.feet_series[role].append(
                [self.data.xpos[robot.feet[side]][:2].copy() for side in Side]
            )
            self.true_cop_series[role].append(robot.pose.to_local(cops[role]))
            self.torso_series[role].append(robot.torso_z_axis())
            self.support_series[role].append(self.support_polygon(robot, touching))

    def support_polygon(self, robot: MujocoRobot, touching: set[int] | None = None) -> Array:
        """(m, 2) the convex hull of the bottom corners of the robot's soles that touch the
        floor now (`touching`: the geoms in contact, when known), world frame."""
        m, d = self.model, self.data
        touching = self.contacts()[0] if touching is None else touching
        corners = []
        for geom in robot.soles:
            if geom in touching:
                hx, hy, hz = m.geom_size[geom]
                frame = d.geom_xmat[geom].reshape(3, 3)
                for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                    corners.append((d.geom_xpos[geom] + frame @ (sx * hx, sy * hy, -hz))[:2])
        return convex_hull(np.array(corners).reshape(-1, 2))

    def support_metrics(self) -> dict[str, Any]:
        """Per robot, against the soles' true support polygon: the reported (FSR) ZMP's
        smallest margin inside it and the ticks it lay outside (by > 1 mm); the true centre
        of pressure's smallest margin (0: on the edge, the foot about to roll)."""
        out: dict[str, Any] = {}
        for role, robot in self.robots.items():
            hulls = self.support_series[role]
            if not hulls:
                continue
            margins = []
            for state in self.states[role].values():
                hull = hulls[min(max(state.zmp_tick - 1, 0), len(hulls) - 1)]
                zmp = robot.pose.to_world(np.asarray(state.zmp_measured))
                margins.append(margin_inside(hull, zmp))
            cops = [
                margin_inside(hull, robot.pose.to_world(cop))
                for hull, cop in zip(hulls, self.true_cop_series[role], strict=True)
                if not np.isnan(cop).any()
            ]
            finite = [v for v in margins if np.isfinite(v)]
            out[role] = {
                "zmp_min_margin_m": min(finite, default=None),
                "zmp_outside_ticks": sum(1 for v in margins if v < -0.001),
                "true_cop_min_margin_m": min((v for v in cops if np.isfinite(v)), default=None),
            }
        return {"support": out}

    def world_metrics(self) -> dict[str, Any]:
        """The stretcher while it is held (tilt, internal force, the hands' forces, the lift)
        and where it ends: how far from the place's stands (x, y), above them, and tilted."""
        series = {k: np.asarray(v) for k, v in self.stretcher_series.items()}
        held = series["held"] > 0
        if not held.any():
            return {"stretcher": {"held_ticks": 0}, **self.support_metrics()}
        d = self.data
        miss = d.xpos[self.stretcher][:2] - np.asarray(self.destination_xy)
        return {
            "stretcher": {
                "held_ticks": int(held.sum()),
                "final_miss_m": {"x": float(miss[0]), "y": float(miss[1])},
                "final_height_m": float(series["height_m"][-1] - series["height_m"][0]),
                "final_tilt_deg": float(np.degrees(series["tilt_rad"][-1])),
                "tilt_max_deg": float(np.degrees(series["tilt_rad"][held].max())),
                "internal_force_max_n": float(np.abs(series["internal_force_n"][held]).max()),
                "hand_force_max_n": float(series["hand_force_n"][held].max()),
                "lift_max_m": float(series["height_m"][held].max() - series["height_m"][0]),
            },
            **self.support_metrics(),
        }

    def world_trace(self) -> dict[str, Array]:
        series = {f"stretcher_{k}": np.asarray(v) for k, v in self.stretcher_series.items()}
        for role, feet in self.feet_series.items():
            series[f"{role}_feet_world"] = np.asarray(feet)  # (ticks, left/right, xy)
            series[f"{role}_true_cop"] = np.asarray(self.true_cop_series[role])  # own frame
            series[f"{role}_torso_z_axis"] = np.asarray(self.torso_series[role])  # world
        return series

    def grip_forces(self) -> Array:
        """(4, 3): each hand's force on the stretcher (world frame, N), in grip order: the
        spring–damper force of its handle's mount (simhost/mjcf.py GripCompliance)."""
        m, d = self.model, self.data
        frame = d.xmat[self.stretcher].reshape(3, 3)
        q = d.qpos[self.handle_qpos]
        v = d.qvel[self.handle_dofs]
        k = m.jnt_stiffness[self.handle_joints]
        b = m.dof_damping[self.handle_dofs]
        local = (k * q + b * v).reshape(4, 3)
        return np.asarray(local @ frame.T)

    def stretcher_tilt_rad(self) -> float:
        """The stretcher's bed from level: the angle of its normal from the vertical."""
        return tilt_from_vertical(self.data.xmat[self.stretcher].reshape(3, 3)[:, 2], self.up)

    def internal_force_n(self, forces: Array | None = None) -> float:
        """The stretcher's internal force along its poles: half the difference of the two
        robots' pushes toward the other end (> 0 compression, < 0 tension); from the hands'
        forces (grip_forces) when given, else this step's."""
        forces = self.grip_forces() if forces is None else forces
        axis = self.data.xmat[self.stretcher].reshape(3, 3)[:, 0]  # near (leader) → far
        leader, follower = forces[:2].sum(axis=0), forces[2:].sum(axis=0)
        return float((leader - follower) @ axis / 2)

    def _push_forces(self, k: int) -> bool:
        """Pushes of the scenario (`[world.<role>] pushes`, time from the walk's start, impulse
        in the leader's frame) due in tick k: each as a force on its robot's torso for one
        physics step (F = J / dt). True when one is applied."""
        t0 = k * self.ts_s - self.walk_start_s
        t1 = t0 + self.ts_s
        bodies = {"leader": self.scenario.leader_body, "follower": self.scenario.follower_body}
        pushed = False
        for role, robot in self.robots.items():
            for push in bodies[role].pushes:
                if t0 <= push.time_s < t1:
                    force = np.array([*push.impulse_ns, 0.0]) / TIMESTEP_S
                    self.data.xfrc_applied[robot.torso, :3] += force
                    pushed = True
                    logging.getLogger("tandem.world").info(
                        "tick %d: push of %s N·s on the %s's torso", k, push.impulse_ns, role
                    )
        return pushed

    def _logged_bodies(self) -> list[int]:
        """Every body but the world."""
        return list(range(1, self.model.nbody))

    def log_scene(self) -> None:
        """Each geom as its primitive, fixed in its body's entity."""
        super().log_scene()
        if not self.recorder.enabled:
            return
        import rerun as rr

        m = self.model
        for geom in range(m.ngeom):
            body = int(m.geom_bodyid[geom])
            if body == 0:
                continue
            size = m.geom_size[geom]
            kind = m.geom_type[geom]
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                shape: object = rr.Boxes3D(half_sizes=[size])
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                shape = rr.Ellipsoids3D(half_sizes=[[size[0]] * 3])
            elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                shape = rr.Capsules3D(
                    lengths=[2 * size[1]], radii=[size[0]], translations=[[0.0, 0.0, -size[1]]]
                )
            else:
                continue
            w, x, y, z = m.geom_quat[geom]
            path = f"world/bodies/{m.body(body).name}/geom_{geom}"
            self.recorder.static(
                path,
                rr.Transform3D(
                    translation=m.geom_pos[geom], quaternion=rr.Quaternion(xyzw=[x, y, z, w])
                ),
            )
            self.recorder.static(f"{path}/shape", shape)

    def log_bodies(self, k: int) -> None:
        if not self.recorder.enabled:
            return
        d = self.data
        for body in self._logged_bodies():
            w, x, y, z = d.xquat[body]
            self.recorder.pose(
                k, f"world/bodies/{self.model.body(body).name}", d.xpos[body].copy(), [x, y, z, w]
            )
        for role, robot in self.robots.items():
            self.recorder.scalar(k, f"world/{role}/tilt_rad", robot.tilt_rad())
        series = self.stretcher_series
        self.recorder.scalar(k, "world/stretcher/tilt_deg", np.degrees(series["tilt_rad"][-1]))
        self.recorder.scalar(k, "world/stretcher/internal_force_n", series["internal_force_n"][-1])

    def log_fall(self, robot: MujocoRobot) -> None:
        logging.getLogger("tandem.world").error(
            "the %s FELL at tick %s: torso at %.3f m, tilt %.2f rad",
            robot.role,
            robot.fell_at_tick,
            self.data.xpos[robot.torso][2],
            robot.tilt_rad(),
        )
