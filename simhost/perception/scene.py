"""Scenes for the cameras: the MuJoCo world's two robots and the stretcher on its stands, posed
by kinematics alone (no physics step), with the lighting, the floor's shade and a few distractor
boxes set per scene; the truth a camera's detections are measured against.

The observer stands at its pose around the midpoint of its two handles (`ScenePose`); the other
robot stands where the scenario places it. Truth is given in the observer's stance frame (on
the floor midway between its soles, x their heading: common/perception/viewpoint.py), from
MuJoCo's sole sites.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from common.control.lipm import Array
from common.perception.detection import Detector
from common.perception.ranging import StretcherTarget, View, stretcher_target
from common.perception.viewpoint import optical_in_stance, pose_on_floor, torso_in_stance
from common.robot.nao import HEAD_JOINTS, JOINT_ORDER, Side
from common.scenario import Scenario
from simhost.physics.camera import CameraRenderer, RenderOptions
from simhost.physics.model import StretcherSpec, WorldSpec, grip_geom_name, world_xml
from simhost.physics.placement import GRIPS, lower_onto_floor, stance, world_spec

HIDDEN_Z_M = -10.0  # an unused distractor waits under the floor


def handles_of(robot: str) -> tuple[str, str]:
    """The robot's two handles (the sites its left and right hands grasp)."""
    by_hand = dict(GRIPS)
    return by_hand[f"{robot}_left_hand"], by_hand[f"{robot}_right_hand"]


@dataclass(frozen=True)
class ScenePose:
    """The observer relative to the midpoint of its handles: its stance origin `distance_m`
    from it, seeing it at `bearing_rad` (left > 0), from `around_rad` about it (0: on the
    stretcher's axis behind its end; > 0: to the stretcher's left as the observer faces it).
    Head angles in rad."""

    distance_m: float
    bearing_rad: float = 0.0
    around_rad: float = 0.0
    head_yaw_rad: float = 0.0
    head_pitch_rad: float = 0.0


@dataclass(frozen=True)
class Distractor:
    """A box on the floor: centre (x, y) in the world, half sizes, yaw, colour."""

    xy_m: tuple[float, float]
    half_size_m: tuple[float, float, float]
    yaw_rad: float
    rgb: tuple[float, float, float]


@dataclass(frozen=True)
class Lighting:
    light_pos_m: tuple[float, float, float] = (0.0, 0.0, 3.0)
    light_dir: tuple[float, float, float] = (0.0, 0.0, -1.0)
    diffuse: float = 0.7
    ambient: float = 0.0
    headlight_diffuse: float = 0.4
    headlight_ambient: float = 0.1
    shadows: bool = False


@dataclass(frozen=True)
class Scene:
    pose: ScenePose
    lighting: Lighting = field(default_factory=Lighting)
    distractors: tuple[Distractor, ...] = ()
    floor_rgb: tuple[float, float, float] = (0.5, 0.5, 0.5)


def _model_with_distractors(spec: WorldSpec, slots: int) -> mujoco.MjModel:
    """The world's model with `slots` hidden boxes a scene may place as clutter."""
    mj_spec = mujoco.MjSpec.from_string(world_xml(spec))
    for i in range(slots):
        mj_spec.worldbody.add_geom(
            name=f"distractor_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.05, 0.05, 0.05],
            pos=[0.0, 0.0, HIDDEN_Z_M],
            contype=0,
            conaffinity=0,
        )
    return mj_spec.compile()


class PerceptionWorld:
    """The world posed for one scene at a time, with its observer's camera."""

    def __init__(
        self,
        scenario: Scenario,
        observer: str = "leader",
        distractor_slots: int = 6,
        options: RenderOptions | None = None,
    ) -> None:
        self.scenario = scenario
        spec = world_spec(scenario)
        assert spec.stretcher is not None
        self.stretcher: StretcherSpec = spec.stretcher
        self.model = _model_with_distractors(spec, distractor_slots)
        self.model.vis.quality.shadowsize = 1024  # shadows when a scene asks: 4096² is slow
        self.data = mujoco.MjData(self.model)
        self.observer = observer
        other = next(p for p in spec.robots if p.name != observer)
        self.other_xy_m = np.array([other.x_m, other.y_m])
        self.distractors = [self.model.geom(f"distractor_{i}").id for i in range(distractor_slots)]
        self.floor = self.model.geom("floor").id
        self.joints: dict[str, list[float]] = {}
        for placement in spec.robots:
            self.joints[placement.name] = stance(scenario, placement.name)
            for name, value in zip(JOINT_ORDER, self.joints[placement.name], strict=True):
                self.data.qpos[self.model.joint(f"{placement.name}_{name}").qposadr[0]] = value
        self.root = self.model.joint(f"{observer}_root").qposadr[0]
        self.head = [self.model.joint(f"{observer}_{name}").qposadr[0] for name in HEAD_JOINTS]
        self.observer_joints = [
            self.model.joint(f"{observer}_{name}").qposadr[0] for name in JOINT_ORDER
        ]
        self.soles = [self.model.site(f"{observer}_{s.value}_sole_frame").id for s in Side]
        lower_onto_floor(self.model, self.data, [p.name for p in spec.robots])
        self.rest_qpos = self.data.qpos.copy()  # every scene starts from the stances
        self.servos = {  # each robot's actuators and their targets: its stance, head level
            p.name: (
                [self.model.actuator(f"{p.name}_{j}").id for j in (*JOINT_ORDER, *HEAD_JOINTS)],
                [*self.joints[p.name], 0.0, 0.0],
            )
            for p in spec.robots
        }
        self._measure_handles(observer)
        self.camera = CameraRenderer(self.model, observer, options)

    def _measure_handles(self, observer: str) -> None:
        """The observer's handles: their sites, the grips' geoms, and where they stand (their
        midpoint, height, spacing and the stretcher's axis) in the posed world."""
        self.handle_names = handles_of(observer)
        self.handle_sites = {h: self.model.site(h).id for h in self.handle_names}
        self.grip_geoms = {
            h: self.model.geom(grip_geom_name(h)).id
            for h in (*handles_of("leader"), *handles_of("follower"))
        }
        mujoco.mj_kinematics(self.model, self.data)
        own = np.array([self.data.site_xpos[self.handle_sites[h]] for h in self.handle_names])
        self.midpoint_xy_m = own[:, :2].mean(axis=0)
        self.handle_height_m = float(own[:, 2].mean())
        self.handle_spacing_m = float(np.linalg.norm(own[0] - own[1]))
        across = own[0, :2] - own[1, :2]  # left − right
        self.axis_rad = math.atan2(-across[0], across[1])  # the stretcher away from the observer

    @property
    def torso(self) -> Array:
        """The observer's torso pose in its stance frame as its legs measure it."""
        return torso_in_stance(self.joints[self.observer])

    def place(self, scene: Scene) -> None:
        """Pose the observer, set the lights, the floor and the distractors, and run the
        kinematics (and the cameras' and lights' poses)."""
        m, d = self.model, self.data
        d.qpos[:] = self.rest_qpos
        d.qvel[:] = 0.0
        pose = scene.pose
        toward = self.axis_rad + math.pi + pose.around_rad  # from the midpoint to the observer
        wanted = self.midpoint_xy_m + pose.distance_m * np.array(
            [math.cos(toward), math.sin(toward)]
        )
        heading = toward - math.pi - pose.bearing_rad
        d.qpos[self.root + 3 : self.root + 7] = (
            math.cos(heading / 2),
            0.0,
            0.0,
            math.sin(heading / 2),
        )
        d.qpos[self.head] = (pose.head_yaw_rad, pose.head_pitch_rad)
        mujoco.mj_kinematics(m, d)
        d.qpos[self.root : self.root + 2] += wanted - self.stance_in_world()[:2, 3]
        light = scene.lighting
        m.light_pos[0] = light.light_pos_m
        m.light_dir[0] = np.asarray(light.light_dir) / np.linalg.norm(light.light_dir)
        m.light_diffuse[0] = light.diffuse
        m.light_ambient[0] = light.ambient
        m.vis.headlight.diffuse[:] = light.headlight_diffuse
        m.vis.headlight.ambient[:] = light.headlight_ambient
        m.geom_rgba[self.floor, :3] = scene.floor_rgb
        for i, geom in enumerate(self.distractors):
            if i < len(scene.distractors):
                box = scene.distractors[i]
                m.geom_size[geom] = box.half_size_m
                m.geom_pos[geom] = (*box.xy_m, box.half_size_m[2])
                m.geom_quat[geom] = (math.cos(box.yaw_rad / 2), 0.0, 0.0, math.sin(box.yaw_rad / 2))
                m.geom_rgba[geom] = (*box.rgb, 1.0)
            else:
                m.geom_pos[geom] = (0.0, 0.0, HIDDEN_Z_M)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)  # the cameras' and lights' poses
        self.camera.options = RenderOptions(self.camera.options.size_px, light.shadows)

    def settle(self, seconds: float) -> None:
        """Physics for `seconds` from the placed scene: every robot's servos hold its stance
        (the observer's head at the scene's angles), the soles sink into the floor's contact
        and the joints sag under their load, as a standing robot's do."""
        m, d = self.model, self.data
        for actuators, targets in self.servos.values():
            d.ctrl[actuators] = targets
        d.ctrl[self.servos[self.observer][0][-2:]] = d.qpos[self.head]
        mujoco.mj_forward(m, d)
        for _ in range(round(seconds / m.opt.timestep)):
            mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)

    def sensed(self) -> tuple[Array, float, float]:
        """What the observer's encoders give: its torso's pose in its stance frame from its
        legs' joint angles, and its head's yaw and pitch."""
        joints = self.data.qpos[self.observer_joints].tolist()
        yaw, pitch = (float(v) for v in self.data.qpos[self.head])
        return torso_in_stance(joints), yaw, pitch

    def look(self, detector: Detector, height_m: float, spacing_m: float) -> StretcherTarget | None:
        """The observer's handles in what its camera sees now, ranged from its encoders on
        the plane `height_m` high, a pair `spacing_m` apart (common/perception/ranging.py)."""
        torso, yaw, pitch = self.sensed()
        optical = optical_in_stance(torso, yaw, pitch)
        view = View(detector.detect(self.render()), self.camera.intrinsics, optical)
        return stretcher_target([view], height_m, spacing_m)

    def stance_in_world(self) -> Array:
        """4×4 pose of the observer's stance frame in the world: midway between its sole
        sites, their mean heading (the floor is the world's plane)."""
        d = self.data
        origin = np.mean([d.site_xpos[s] for s in self.soles], axis=0)
        forward = np.sum([d.site_xmat[s].reshape(3, 3)[:, 0] for s in self.soles], axis=0)
        pose = pose_on_floor(float(origin[0]), float(origin[1]), math.atan2(forward[1], forward[0]))
        pose[2, 3] = origin[2]
        return pose

    def handles_m(self) -> dict[str, Array]:
        """Each of the observer's handle sites (x, y, z) in its stance frame (the truth)."""
        to_stance = np.linalg.inv(self.stance_in_world())
        return {
            name: to_stance[:3, :3] @ self.data.site_xpos[site] + to_stance[:3, 3]
            for name, site in self.handle_sites.items()
        }

    def midpoint_m(self) -> Array:
        """The observer's target, the midpoint of its two handles, (x, y) in its stance frame."""
        return np.mean([xyz[:2] for xyz in self.handles_m().values()], axis=0)

    def render(self) -> Array:
        return self.camera.render(self.data)

    def visible_grips(
        self, min_pixels: int = 6
    ) -> dict[str, tuple[tuple[float, float, float, float], int]]:
        """Each grip the camera sees: its visible pixels' box (x_min, y_min, x_max, y_max) and
        their count, by handle (segmentation: occlusion and the image's edges are counted)."""
        ids = self.camera.geom_ids(self.data)
        out = {}
        for handle, geom in self.grip_geoms.items():
            rows, cols = np.nonzero(ids == geom)
            if rows.size >= min_pixels:
                box = (
                    float(cols.min()),
                    float(rows.min()),
                    float(cols.max() + 1),
                    float(rows.max() + 1),
                )
                out[handle] = (box, int(rows.size))
        return out

    def close(self) -> None:
        self.camera.close()
