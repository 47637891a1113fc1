"""Benchmark: raw MuJoCo stepping of Tandem's world (1 ms steps), one robot vs both plus the
stretcher, side by side in one run. Run by hand: `python bench/bench_physics.py`."""

from __future__ import annotations

import math
import time

import mujoco

from simhost.physics.model import RobotPlacement, StretcherSpec, WorldSpec, world_xml


def steps_per_second(spec: WorldSpec, seconds: float = 3.0) -> float:
    model = mujoco.MjModel.from_xml_string(world_xml(spec))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(100):
            mujoco.mj_step(model, data)
        steps += 100
    return steps / (time.perf_counter() - start)


def main() -> None:
    one = WorldSpec((RobotPlacement("leader", 0.0, 0.0, 0.0),), stretcher=None)
    two = WorldSpec(
        (RobotPlacement("leader", 0.0, 0.0, 0.0), RobotPlacement("follower", 1.0, 0.0, math.pi)),
        stretcher=StretcherSpec(),
    )
    for name, spec in (("one robot", one), ("two robots + stretcher", two)):
        rate = steps_per_second(spec)
        print(f"{name:24}{rate:10.0f} steps/s  = {rate / 1000:5.1f}× real time at 1 ms")


if __name__ == "__main__":
    main()
