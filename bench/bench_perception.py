"""Benchmark: the bottom camera's perception in the MuJoCo world, the numbers of
docs/perception.md. Run by hand:
`python bench/bench_perception.py [--figure runs/perception_ranging.png] [--onnx best.onnx]`.

- time per render (320×240, 640×480; shadows off / on) and per detection;
- the colour detector's (with --onnx also a YOLOv8 model's) precision and recall on 200
  seeded random scenes (IoU ≥ 0.5 against the grips the camera sees, by segmentation), and
  the ranging in those scenes;
- the ranging error against MuJoCo's handle sites over distances 0.3-1.5 m (the target: 2 cm
  up to 1 m) × bearings ±30° (the observer on the stretcher's axis, head pitched onto the
  midpoint, turned only as far as needed to keep both handles in the image), at both sizes,
  with and without the grips' silhouette model, and posed then stood 1 s in physics (the soles
  sunk into the floor's contact, the joints sagged) and ranged from the encoders.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco

import numpy as np

from common.perception.colour import ColourDetector
from common.perception.detection import Detector, box_iou
from common.perception.grasp_goal import grasp_goal
from common.perception.ranging import View, stretcher_target
from common.perception.viewpoint import gaze_angles, optical_in_stance
from common.robot.camera import BOTTOM_CAMERA
from common.robot.grasp_geometry import grasp_geometry
from common.scenario import load_scenario
from simhost.perception.dataset import random_scene
from simhost.perception.scene import PerceptionWorld, Scene, ScenePose
from simhost.physics.camera import RenderOptions

ROOT = Path(__file__).resolve().parent.parent
DISTANCES_M = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.2, 1.5)
BEARINGS_DEG = (-30, -20, -10, 0, 10, 20, 30)
TEST_SEED = 1000  # the data set's default seed is 0: these scenes are others


def world(size: tuple[int, int]) -> PerceptionWorld:
    return PerceptionWorld(
        load_scenario(ROOT / "scenarios" / "paper.toml"), options=RenderOptions(size)
    )


def lazy_head(w: PerceptionWorld, distance_m: float, bearing_rad: float) -> tuple[float, float]:
    """Pitch onto the midpoint; yaw only as far as keeps both handles 12° inside the image's
    half width (the grips' extent and the image's tilt take the rest)."""
    target = [distance_m * math.cos(bearing_rad), distance_m * math.sin(bearing_rad)]
    yaw, pitch = gaze_angles([*target, w.handle_height_m], w.torso)
    half_pair = math.atan2(w.handle_spacing_m / 2, distance_m)
    margin = max(0.0, BOTTOM_CAMERA.hfov_rad / 2 - half_pair - math.radians(12))
    return float(np.clip(0.0, yaw - margin, yaw + margin)), pitch


def timing() -> None:
    print("## ms per frame (mean of 20)\n")
    print("| size | render, no shadows | render, shadows 1024² | render, shadows 4096² | detect |")
    print("|---|---|---|---|---|")
    detector = ColourDetector()
    for size in ((320, 240), (640, 480)):
        w = world(size)
        w.place(Scene(ScenePose(0.6, 0.0, 0.0, *lazy_head(w, 0.6, 0.0))))
        cells = []
        for shadows, shadow_px in ((False, 1024), (True, 1024), (True, 4096)):
            w.model.vis.quality.shadowsize = shadow_px
            w.close()
            w.camera = type(w.camera)(w.model, w.observer, RenderOptions(size, shadows))
            w.render()
            start = time.perf_counter()
            for _ in range(20):
                image = w.render()
            cells.append(1000 * (time.perf_counter() - start) / 20)
        start = time.perf_counter()
        for _ in range(20):
            detector.detect(image)
        cells.append(1000 * (time.perf_counter() - start) / 20)
        print(f"| {size[0]}×{size[1]} | " + " | ".join(f"{c:.1f}" for c in cells) + " |")
        w.close()
    print()


def precision_recall(count: int = 200, detector: Detector | None = None) -> None:
    """Precision and recall of a detector (the colour one unless given) on seeded scenes."""
    w = world((320, 240))
    detector = detector or ColourDetector()
    rng = np.random.default_rng(TEST_SEED)
    true_positive = false_positive = false_negative = 0
    big_truths = big_found = 0
    errors_mm: list[float] = []
    whole_pairs = found_pairs = 0
    for _ in range(count):
        scene = random_scene(rng, w)
        w.place(scene)
        found = detector.detect(w.render())
        grips = w.visible_grips()
        truths = dict(grips)
        for detection in found:
            best = max(truths, key=lambda h: box_iou(detection.box_px, truths[h][0]), default=None)
            if best is not None and box_iou(detection.box_px, truths[best][0]) >= 0.5:
                true_positive += 1
                if truths[best][1] >= 50:
                    big_found += 1
                del truths[best]
            else:
                false_positive += 1
        false_negative += len(truths)
        big_truths += sum(1 for _, pixels in grips.values() if pixels >= 50)
        whole = all(h in grips and _inside(grips[h][0], w) for h in w.handle_names)
        if whole:
            whole_pairs += 1
            optical = optical_in_stance(w.torso, scene.pose.head_yaw_rad, scene.pose.head_pitch_rad)
            view = View(found, w.camera.intrinsics, optical)
            target = stretcher_target([view], w.handle_height_m, w.handle_spacing_m)
            if target is not None:
                found_pairs += 1
                miss = np.array(target.midpoint_xy_m) - w.midpoint_m()
                errors_mm.append(1000 * float(np.linalg.norm(miss)))
    w.close()
    name = type(detector).__name__
    print(f"## {name}, {count} random scenes (seed {TEST_SEED}), 320×240\n")
    print(
        f"- precision {true_positive / max(1, true_positive + false_positive):.3f} "
        f"({true_positive} true, {false_positive} false detections)"
    )
    print(
        f"- recall {true_positive / max(1, true_positive + false_negative):.3f} "
        f"({false_negative} of {true_positive + false_negative} visible grips missed); "
        f"grips of ≥ 50 visible px: {big_found / max(1, big_truths):.3f} of {big_truths}"
    )
    e = np.array(errors_mm) if errors_mm else np.full(1, np.nan)
    print(
        f"- scenes with both near grips whole in the image: {whole_pairs}; target found in "
        f"{found_pairs}; midpoint error median {np.median(e):.1f} mm, "
        f"95 % {np.percentile(e, 95):.1f} mm, max {e.max():.1f} mm (distances 0.25-1.5 m)\n"
    )


def _inside(box: tuple[float, float, float, float], w: PerceptionWorld) -> bool:
    x0, y0, x1, y1 = box
    width, height = w.camera.options.size_px
    return x0 >= 1 and y0 >= 1 and x1 <= width - 1 and y1 <= height - 1


def ranging_grid(size: tuple[int, int], shape: bool = True, settle_s: float = 0.0) -> np.ndarray:
    """(distances, bearings) midpoint errors in mm (NaN: no target); with `settle_s`, each
    scene stood in physics that long first and ranged from the observer's encoders."""
    w = world(size)
    detector = ColourDetector()
    errors = np.full((len(DISTANCES_M), len(BEARINGS_DEG)), np.nan)
    for i, distance in enumerate(DISTANCES_M):
        for j, bearing_deg in enumerate(BEARINGS_DEG):
            bearing = math.radians(bearing_deg)
            yaw, pitch = lazy_head(w, distance, bearing)
            w.place(Scene(ScenePose(distance, bearing, 0.0, yaw, pitch)))
            torso = w.torso
            if settle_s > 0:
                w.settle(settle_s)
                torso, yaw, pitch = w.sensed()
            view = View(
                detector.detect(w.render()),
                w.camera.intrinsics,
                optical_in_stance(torso, yaw, pitch),
            )
            target = stretcher_target(
                [view],
                w.handle_height_m,
                w.handle_spacing_m,
                **({} if shape else {"shape": None}),
            )
            if target is not None:
                miss = np.array(target.midpoint_xy_m) - w.midpoint_m()
                errors[i, j] = 1000 * float(np.linalg.norm(miss))
    w.close()
    return errors


def ranging(figure: Path | None) -> None:
    grids = {
        "320×240": ranging_grid((320, 240)),
        "320×240, no silhouette model": ranging_grid((320, 240), shape=False),
        "640×480": ranging_grid((640, 480)),
        "320×240, stood 1 s in physics": ranging_grid((320, 240), settle_s=1.0),
    }
    print("## Ranging: midpoint error (mm), max | mean over bearings −30…+30°\n")
    print("| distance m | " + " | ".join(grids) + " |")
    print("|---|" + "---|" * len(grids))
    for i, distance in enumerate(DISTANCES_M):
        cells = [f"{np.nanmax(g[i]):.1f} \\| {np.nanmean(g[i]):.1f}" for g in grids.values()]
        print(f"| {distance:.1f} | " + " | ".join(cells) + " |")
    print()
    print("320×240 by bearing (mm):\n")
    print("| distance m | " + " | ".join(f"{b:+d}°" for b in BEARINGS_DEG) + " |")
    print("|---|" + "---|" * len(BEARINGS_DEG))
    for i, distance in enumerate(DISTANCES_M):
        row = grids["320×240"][i]
        print(f"| {distance:.1f} | " + " | ".join(f"{e:.1f}" for e in row) + " |")
    print()
    if figure is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=100)
        for (name, grid), style in zip(grids.items(), ("-o", ":s", "-^", "--d"), strict=True):
            ax.plot(DISTANCES_M, np.nanmax(grid, axis=1), style, label=f"{name}: max")
        ax.fill_between(
            DISTANCES_M,
            np.nanmin(grids["320×240"], axis=1),
            np.nanmax(grids["320×240"], axis=1),
            alpha=0.2,
            label="320×240: range over bearings",
        )
        ax.axhline(20, color="grey", lw=0.8, ls="--", label="target 2 cm")
        ax.set_xlabel("distance to the handles' midpoint (m)")
        ax.set_ylabel("midpoint error (mm)")
        ax.set_title("Monocular ranging, colour detector, bearings −30…+30°")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(figure)
        print(f"figure: {figure}")


GOAL_DISTANCES_M = (0.4, 0.6, 0.8, 1.0)
GOAL_AROUND_DEG = (-20, 0, 20)
GOAL_BEARINGS_DEG = (-30, -15, 0, 15, 30)


def goal_error(w: PerceptionWorld, scene: Scene, grasp_in_world: np.ndarray) -> tuple[float, float]:
    """One look's grasp pose against the truth: position error (mm) and heading error (deg),
    NaN when no target; the robot's own facts (its grasp geometry) only."""
    geometry = grasp_geometry(w.scenario, w.observer)
    w.place(scene)
    w.settle(1.0)
    target = w.look(ColourDetector(), geometry.height_m, geometry.spacing_m)
    if target is None:
        return math.nan, math.nan
    goal = grasp_goal(target, geometry)
    truth = np.linalg.inv(w.stance_in_world()) @ grasp_in_world
    heading = math.atan2(truth[1, 0], truth[0, 0])
    turn = (goal.theta_rad - heading + math.pi) % (2 * math.pi) - math.pi
    return 1000 * math.hypot(goal.x_m - truth[0, 3], goal.y_m - truth[1, 3]), math.degrees(
        abs(turn)
    )


def grasp_goals() -> None:
    """The grasp pose from one look, stood 1 s in physics, the head gazing at the midpoint."""
    w = world((320, 240))
    grasp_in_world = w.stance_in_world()  # built standing at its grasp pose
    geometry = grasp_geometry(w.scenario, w.observer)
    print("## Grasp pose from one look (320×240, stood 1 s in physics)\n")
    print("max over bearings −30…+30°: position error mm \\| heading error °\n")
    print("| distance m | " + " | ".join(f"around {a:+d}°" for a in GOAL_AROUND_DEG) + " |")
    print("|---|" + "---|" * len(GOAL_AROUND_DEG))
    for distance in GOAL_DISTANCES_M:
        cells = []
        for around in GOAL_AROUND_DEG:
            errors = []
            for bearing_deg in GOAL_BEARINGS_DEG:
                bearing = math.radians(bearing_deg)
                point = [distance * math.cos(bearing), distance * math.sin(bearing)]
                yaw, pitch = gaze_angles([*point, geometry.height_m], w.torso)
                pose = ScenePose(distance, bearing, math.radians(around), yaw, pitch)
                errors.append(goal_error(w, Scene(pose), grasp_in_world))
            e = np.array(errors)
            cells.append(f"{np.nanmax(e[:, 0]):.1f} \\| {np.nanmax(e[:, 1]):.2f}")
        print(f"| {distance:.1f} | " + " | ".join(cells) + " |")
    print()
    w.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--figure", type=Path, help="write the ranging figure here (PNG)")
    parser.add_argument("--count", type=int, default=200, help="random scenes for precision/recall")
    parser.add_argument(
        "--onnx", type=Path, help="also measure a YOLOv8 ONNX model's precision/recall"
    )
    args = parser.parse_args()
    timing()
    precision_recall(args.count)
    if args.onnx is not None:
        from common.perception.yolo import YoloOnnxDetector

        precision_recall(args.count, YoloOnnxDetector(args.onnx))
    ranging(args.figure)
    grasp_goals()


if __name__ == "__main__":
    main()
