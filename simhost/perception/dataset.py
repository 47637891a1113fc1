"""Randomised camera scenes and a data set of them in YOLO's format, for training a detector of
the handles (`tandem dataset`; docs/perception.md).

Each scene draws the observer's pose about the midpoint of its handles, its head's aim, the
lighting, the floor's shade and a few distractor boxes of other colours; its labels are the
grips the camera sees (segmentation: what is hidden or outside the image is not labelled; a
grip cut by the image's edge is labelled as far as it shows).

Layout: images/{train,val}/NNNNN.png, labels/{train,val}/NNNNN.txt (`class cx cy w h`, each
normalised by the image's size), data.yaml (ultralytics' data file), scenes.jsonl (each image's
scene and the true handles in the observer's stance frame).
"""

from __future__ import annotations

import colorsys
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from common.errors import TandemError
from common.perception.colour import hue_deg
from common.perception.grip import CLASS_NAMES, GRIP_RGB
from common.perception.viewpoint import gaze_angles
from common.robot import nao
from common.scenario import Scenario
from simhost.perception.scene import Distractor, Lighting, PerceptionWorld, Scene, ScenePose
from simhost.physics.camera import RenderOptions

VAL_EVERY = 10  # every tenth image goes to the validation split


class DatasetError(TandemError):
    """A data set that cannot be written where or as asked."""


@dataclass(frozen=True)
class SceneRanges:
    """What a random scene draws from (uniformly)."""

    distance_m: tuple[float, float] = (0.25, 1.5)
    bearing_rad: tuple[float, float] = (-math.radians(40), math.radians(40))
    around_rad: tuple[float, float] = (-math.radians(45), math.radians(45))
    head_yaw_jitter_rad: float = 0.25  # about the aim at the midpoint
    head_pitch_jitter_rad: float = 0.15
    distractors: tuple[int, int] = (0, 6)
    distractor_half_size_m: tuple[float, float] = (0.015, 0.08)
    shadows_probability: float = 0.5
    grip_hue_clearance_deg: float = 35.0  # distractors' hues stay this far from the grips'


Vec3 = tuple[float, float, float]


def _vec3(values: object) -> Vec3:
    x, y, z = (float(v) for v in np.asarray(values, dtype=float))
    return (x, y, z)


def _distractor_colour(rng: np.random.Generator, clearance_deg: float) -> Vec3:
    """A colour no closer than `clearance_deg` in hue to the grips' (or a grey)."""
    if rng.random() < 0.25:
        return _vec3([rng.uniform(0.1, 0.9)] * 3)
    grip = hue_deg(GRIP_RGB)
    hue = (grip + clearance_deg + rng.uniform(0.0, 360.0 - 2 * clearance_deg)) % 360.0
    return _vec3(colorsys.hsv_to_rgb(hue / 360.0, rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0)))


def random_scene(
    rng: np.random.Generator, world: PerceptionWorld, ranges: SceneRanges | None = None
) -> Scene:
    """One scene drawn from `ranges`."""
    r = ranges or SceneRanges()
    pose = ScenePose(
        distance_m=float(rng.uniform(*r.distance_m)),
        bearing_rad=float(rng.uniform(*r.bearing_rad)),
        around_rad=float(rng.uniform(*r.around_rad)),
    )
    target = np.array(
        [
            pose.distance_m * math.cos(pose.bearing_rad),
            pose.distance_m * math.sin(pose.bearing_rad),
            world.handle_height_m,
        ]
    )
    yaw, pitch = gaze_angles(target, world.torso)
    yaw_limits, pitch_limits = nao.HEAD_LIMITS["HeadYaw"], nao.HEAD_LIMITS["HeadPitch"]
    jitter = rng.uniform(-1.0, 1.0, size=2) * (r.head_yaw_jitter_rad, r.head_pitch_jitter_rad)
    pose = ScenePose(
        pose.distance_m,
        pose.bearing_rad,
        pose.around_rad,
        float(np.clip(yaw + jitter[0], *yaw_limits)),
        float(np.clip(pitch + jitter[1], *pitch_limits)),
    )
    light_pos = (rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), rng.uniform(1.5, 3.5))
    aim = np.array([*world.midpoint_xy_m, 0.0]) - np.asarray(light_pos)
    lighting = Lighting(
        light_pos_m=_vec3(light_pos),
        light_dir=_vec3(aim / np.linalg.norm(aim)),
        diffuse=float(rng.uniform(0.3, 1.0)),
        ambient=float(rng.uniform(0.0, 0.3)),
        headlight_diffuse=float(rng.uniform(0.1, 0.6)),
        headlight_ambient=float(rng.uniform(0.0, 0.3)),
        shadows=bool(rng.random() < r.shadows_probability),
    )
    shade = rng.uniform(0.25, 0.75)
    floor = _vec3(np.clip(shade + rng.uniform(-0.05, 0.05, size=3), 0.0, 1.0))
    return Scene(
        pose,
        lighting,
        _distractors(rng, world, pose, r),
        floor,
    )


def _distractors(
    rng: np.random.Generator, world: PerceptionWorld, pose: ScenePose, r: SceneRanges
) -> tuple[Distractor, ...]:
    """Boxes on the floor in front of the observer, clear of the stretcher and the robots."""
    count = int(rng.integers(r.distractors[0], r.distractors[1] + 1))
    count = min(count, len(world.distractors))
    toward = world.axis_rad + math.pi + pose.around_rad  # from the midpoint to the observer
    robot_xy = world.midpoint_xy_m + pose.distance_m * np.array(
        [math.cos(toward), math.sin(toward)]
    )
    heading = toward - math.pi - pose.bearing_rad
    spec = world.stretcher
    boxes: list[Distractor] = []
    for _ in range(20 * count):
        if len(boxes) == count:
            break
        half = _vec3(rng.uniform(*r.distractor_half_size_m, size=3))
        reach, angle = rng.uniform(0.25, 1.6), heading + rng.uniform(-0.6, 0.6)
        xy = robot_xy + reach * np.array([math.cos(angle), math.sin(angle)])
        clear = max(half[:2]) * math.sqrt(2) + 0.05
        in_stretcher = (
            abs(xy[0] - spec.center_xy[0]) < spec.length_m / 2 + clear
            and abs(xy[1] - spec.center_xy[1]) < spec.width_m / 2 + 0.05 + clear
        )
        near_robot = min(
            float(np.linalg.norm(xy - robot_xy)), float(np.linalg.norm(xy - world.other_xy_m))
        ) < (0.18 + clear)
        if in_stretcher or near_robot:
            continue
        boxes.append(
            Distractor(
                (float(xy[0]), float(xy[1])),
                half,
                float(rng.uniform(0.0, math.pi)),
                _distractor_colour(rng, r.grip_hue_clearance_deg),
            )
        )
    return tuple(boxes)


def yolo_label(box_px: tuple[float, float, float, float], width_px: int, height_px: int) -> str:
    """`0 cx cy w h` of a handle's box, normalised by the image's size."""
    x0, y0, x1, y1 = box_px
    return (
        f"0 {(x0 + x1) / 2 / width_px:.6f} {(y0 + y1) / 2 / height_px:.6f}"
        f" {(x1 - x0) / width_px:.6f} {(y1 - y0) / height_px:.6f}"
    )


@dataclass(frozen=True)
class DatasetSummary:
    images: int
    labels: int
    empty_images: int


def write_dataset(
    out: Path,
    scenario: Scenario,
    count: int,
    seed: int = 0,
    size_px: tuple[int, int] = (320, 240),
    ranges: SceneRanges | None = None,
) -> DatasetSummary:
    """Render `count` random scenes (seeded) into `out` in YOLO's format."""
    if count < 1:
        raise DatasetError(f"--count must be at least 1, got {count}")
    if (out / "data.yaml").exists():
        raise DatasetError(f"{out} already holds a data set (data.yaml): choose a new folder")
    for split in ("train", "val"):
        (out / "images" / split).mkdir(parents=True, exist_ok=True)
        (out / "labels" / split).mkdir(parents=True, exist_ok=True)
    width, height = size_px
    rng = np.random.default_rng(seed)
    world = PerceptionWorld(scenario, options=RenderOptions(size_px))
    labels = empty = 0
    try:
        with (out / "scenes.jsonl").open("w") as scenes:
            for index in range(count):
                scene = random_scene(rng, world, ranges)
                world.place(scene)
                image = world.render()
                grips = world.visible_grips()
                split = "val" if index % VAL_EVERY == VAL_EVERY - 1 else "train"
                stem = f"{index:05d}"
                Image.fromarray(image).save(out / "images" / split / f"{stem}.png")
                lines = [yolo_label(box, width, height) for box, _ in grips.values()]
                (out / "labels" / split / f"{stem}.txt").write_text(
                    "".join(f"{line}\n" for line in lines)
                )
                labels += len(lines)
                empty += not lines
                record = {
                    "image": f"images/{split}/{stem}.png",
                    "scene": asdict(scene),
                    "handles_in_stance_m": {
                        name: [round(float(v), 6) for v in xyz]
                        for name, xyz in world.handles_m().items()
                    },
                    "visible": {name: pixels for name, (_, pixels) in grips.items()},
                }
                scenes.write(json.dumps(record) + "\n")
    finally:
        world.close()
    names = "".join(f"  {i}: {name}\n" for i, name in enumerate(CLASS_NAMES))
    (out / "data.yaml").write_text(
        f"# Tandem's handles, {count} renders (tandem dataset, seed {seed}, {width}x{height})\n"
        f"path: {out.resolve()}\ntrain: images/train\nval: images/val\nnames:\n{names}"
    )
    return DatasetSummary(count, labels, empty)
