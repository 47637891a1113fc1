"""The colour detector and the ranging on images rendered by the MuJoCo world's bottom camera,
against the world's truth (few renders: ≈ 10 ms each without shadows)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from common.perception.colour import ColourDetector, hull_centroid
from common.perception.detection import box_iou
from common.perception.ranging import View, stretcher_target
from common.perception.viewpoint import gaze_angles, optical_in_stance
from common.scenario import Scenario, load_scenario
from simhost.perception.dataset import random_scene
from simhost.perception.scene import PerceptionWorld, Scene, ScenePose

from .conftest import PAPER_SCENARIO

POSES = ((0.4, 0.0), (0.7, 0.25), (1.0, -0.2))  # distance m, bearing rad


@pytest.fixture(scope="module")
def world() -> Iterator[PerceptionWorld]:
    scene_world = PerceptionWorld(load_scenario(PAPER_SCENARIO))
    yield scene_world
    scene_world.close()


def _aim(world: PerceptionWorld, distance_m: float, bearing_rad: float) -> Scene:
    """The observer at that distance and bearing, its head turned half the bearing (the pair
    off the image's centre) and pitched onto the midpoint."""
    target = [distance_m * math.cos(bearing_rad), distance_m * math.sin(bearing_rad)]
    _, pitch = gaze_angles([*target, world.handle_height_m], world.torso)
    return Scene(ScenePose(distance_m, bearing_rad, 0.0, bearing_rad / 2, pitch))


def test_detections_are_the_grips_the_camera_sees(world: PerceptionWorld) -> None:
    """Each near grip seen whole is found: its box's IoU with the grip's visible pixels ≥ 0.8,
    its point within 0.75 px of their hull's centroid (the colour threshold trims partly covered
    edge pixels unevenly: up to 0.56 px seen), its handle site's projection inside the
    box; no detection is anything but a grip (IoU ≥ 0.5 with one)."""
    detector = ColourDetector()
    for distance, bearing in POSES:
        world.place(_aim(world, distance, bearing))
        found = detector.detect(world.render())
        ids = world.camera.geom_ids(world.data)
        grips = world.visible_grips()
        for detection in found:
            assert max(box_iou(detection.box_px, box) for box, _ in grips.values()) >= 0.5
        for handle in world.handle_names:
            rows, cols = np.nonzero(ids == world.grip_geoms[handle])
            silhouette = hull_centroid(np.stack([cols + 0.5, rows + 0.5], axis=1))
            box = grips[handle][0]
            match = max(found, key=lambda d: box_iou(d.box_px, box))
            assert box_iou(match.box_px, box) >= 0.8, (distance, handle)
            assert match.center_px == pytest.approx(silhouette, abs=0.75)
            site = world.data.site_xpos[world.handle_sites[handle]]
            u, v = world.camera.project(world.data, site[None])[0]
            x0, y0, x1, y1 = match.box_px
            assert x0 <= u <= x1 and y0 <= v <= y1


def test_ranging_on_rendered_poses_is_within_two_centimetres(world: PerceptionWorld) -> None:
    """The midpoint of the robot's handles from the detections, the legs' torso pose and the
    head angles is within 2 cm of MuJoCo's handle sites in the stance frame up to 1 m (the
    issue's bound; docs/perception.md's table); distance within 2 cm, bearing within 0.02 rad."""
    detector = ColourDetector()
    for distance, bearing in POSES:
        scene = _aim(world, distance, bearing)
        world.place(scene)
        optical = optical_in_stance(world.torso, scene.pose.head_yaw_rad, scene.pose.head_pitch_rad)
        view = View(detector.detect(world.render()), world.camera.intrinsics, optical)
        target = stretcher_target([view], world.handle_height_m, world.handle_spacing_m)
        assert target is not None
        truth = world.midpoint_m()
        error_m = float(np.linalg.norm(np.array(target.midpoint_xy_m) - truth))
        print(f"{distance} m, {bearing} rad: {1000 * error_m:.1f} mm")
        assert error_m < 0.02
        assert target.distance_m == pytest.approx(distance, abs=0.02)
        assert target.bearing_rad == pytest.approx(bearing, abs=0.02)


def test_random_scenes_with_distractors_give_no_false_handles(
    world: PerceptionWorld, rng: np.random.Generator
) -> None:
    """Three seeded random scenes (lighting, shadows, clutter, head aim): every detection's
    point lies on a grip the camera sees (inside its visible pixels' box, 1 px margin), and
    every grip seen with ≥ 200 pixels is found (IoU ≥ 0.5)."""
    detector = ColourDetector()
    for _ in range(3):
        world.place(random_scene(rng, world))
        found = detector.detect(world.render())
        grips = world.visible_grips()
        for detection in found:
            u, v = detection.center_px
            assert any(
                x0 - 1 <= u <= x1 + 1 and y0 - 1 <= v <= y1 + 1
                for (x0, y0, x1, y1), _ in grips.values()
            ), detection
        for box, pixels in grips.values():
            if pixels >= 200:
                assert max((box_iou(d.box_px, box) for d in found), default=0.0) >= 0.5


def test_a_frame_and_its_detections_go_into_the_recording(
    world: PerceptionWorld, tmp_path: Path
) -> None:
    """log_camera_frame writes the image, boxes and points into a saved recording."""
    from common.viz.camera import log_camera_frame
    from common.viz.recorder import RunRecorder

    world.place(_aim(world, 0.6, 0.0))
    image = world.render()
    recorder = RunRecorder("perception-test", "simhost", "save", tmp_path, 0.01)
    log_camera_frame(recorder, 3, "leader/camera", image, ColourDetector().detect(image))
    recorder.close()
    assert (tmp_path / "simhost.rrd").stat().st_size > 1000


def test_paper_world_is_what_the_scenes_use(world: PerceptionWorld, paper: Scenario) -> None:
    """The scenes' handles are the paper task's: 0.225 m apart (1 mm), 0.359 m high (1 mm)."""
    assert world.handle_spacing_m == pytest.approx(0.225, abs=1e-3)
    assert world.handle_height_m == pytest.approx(0.359, abs=1e-3)
    assert paper.task.lift_height_m > 0


def test_ranging_after_standing_in_physics_uses_what_the_encoders_read(
    world: PerceptionWorld,
) -> None:
    """Posed at 0.7 m, 0.25 rad, then stood 1 s in physics: the head sags (its pitch
    encoder reads > 5 mrad off the command), the soles stay on the floor (1 mm), and the
    ranging from the encoders is still within 2 cm of the world's truth."""
    scene = _aim(world, 0.7, 0.25)
    world.place(scene)
    world.settle(1.0)
    pitch = world.sensed()[2]
    assert abs(pitch - scene.pose.head_pitch_rad) > 0.005
    assert abs(world.stance_in_world()[2, 3]) < 1e-3
    target = world.look(ColourDetector(), world.handle_height_m, world.handle_spacing_m)
    assert target is not None
    assert np.linalg.norm(np.array(target.midpoint_xy_m) - world.midpoint_m()) < 0.02
