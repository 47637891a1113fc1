"""The grasp pose from a sighting: the robot's own grasp geometry against the world's
stretcher, the goal's geometry exactly, and one look in physics against the truth."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from common.control.formation import Pose2
from common.perception.colour import ColourDetector
from common.perception.detection import Detection
from common.perception.grasp_goal import grasp_goal
from common.perception.ranging import RangedHandle, StretcherTarget, View
from common.perception.viewpoint import gaze_angles
from common.robot.camera import bottom_camera_intrinsics
from common.robot.grasp_geometry import grasp_geometry
from common.scenario import Scenario, load_scenario
from simhost.perception.scene import PerceptionWorld, Scene, ScenePose, handles_of

from .conftest import PAPER_SCENARIO


@pytest.fixture(scope="module")
def world() -> Iterator[PerceptionWorld]:
    scene_world = PerceptionWorld(load_scenario(PAPER_SCENARIO))
    yield scene_world
    scene_world.close()


@pytest.mark.parametrize("role", ["leader", "follower"])
def test_the_robots_grasp_geometry_is_where_the_world_puts_its_handles(
    paper: Scenario, role: str
) -> None:
    """Each robot's handles by its own kinematics (grasp arms, CoM over the ankles) against
    the world's handle sites in its stance frame at the start (where the world builds the
    stretcher at its hands): within 0.1 mm."""
    geometry = grasp_geometry(paper, role)
    scene_world = PerceptionWorld(paper, observer=role)
    try:
        to_stance = np.linalg.inv(scene_world.stance_in_world())
        data, model = scene_world.data, scene_world.model
        sites = [
            to_stance[:3, :3] @ data.site_xpos[model.site(h).id] + to_stance[:3, 3]
            for h in handles_of(role)
        ]
    finally:
        scene_world.close()
    assert np.array(geometry.handles_m()) == pytest.approx(np.array(sites), abs=1e-4)


def test_the_goal_puts_the_handles_where_the_grasp_pose_has_them(
    paper: Scenario, rng: np.random.Generator
) -> None:
    """Random grasp poses: handles placed at the pose's (reach, ±spacing/2) give back that
    pose (1e-12 m, rad)."""
    geometry = grasp_geometry(paper, "leader")
    view = View([], bottom_camera_intrinsics(), np.eye(4))
    detection = Detection(0, "handle", (0.0, 0.0, 1.0, 1.0), 1.0)
    for _ in range(20):
        pose = Pose2(rng.uniform(0.2, 1.0), rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0))
        handles = [
            pose.to_world(np.array([geometry.reach_m, side * geometry.spacing_m / 2]))
            for side in (1.0, -1.0)
        ]
        left, right = (RangedHandle(detection, (float(x), float(y)), view) for x, y in handles)
        goal = grasp_goal(StretcherTarget(left, right), geometry)
        assert (goal.x_m, goal.y_m, goal.theta_rad) == pytest.approx(
            (pose.x_m, pose.y_m, pose.theta_rad), abs=1e-12
        )


def test_one_look_after_standing_gives_the_grasp_pose_within_a_centimetre_and_3_degrees(
    world: PerceptionWorld,
) -> None:
    """0.7 m off, 20° around the stretcher's axis, the handles 20° to the left: stood 1 s in
    physics, ranged from the encoders with the robot's own grasp geometry, the grasp pose is
    within 1 cm and 3° of the truth (the stance the world built the stretcher at)."""
    grasp_in_world = world.stance_in_world()  # before any scene: at the grasp pose
    geometry = grasp_geometry(world.scenario, world.observer)
    bearing = math.radians(20.0)
    point = [0.7 * math.cos(bearing), 0.7 * math.sin(bearing), geometry.height_m]
    world.place(
        Scene(ScenePose(0.7, bearing, math.radians(20.0), *gaze_angles(point, world.torso)))
    )
    world.settle(1.0)
    target = world.look(ColourDetector(), geometry.height_m, geometry.spacing_m)
    assert target is not None
    goal = grasp_goal(target, geometry)
    truth = np.linalg.inv(world.stance_in_world()) @ grasp_in_world
    assert math.hypot(goal.x_m - truth[0, 3], goal.y_m - truth[1, 3]) < 0.01
    heading = math.atan2(truth[1, 0], truth[0, 0])
    assert abs((goal.theta_rad - heading + math.pi) % (2 * math.pi) - math.pi) < math.radians(3)
