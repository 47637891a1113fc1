"""Benchmark: real-time factor of the full lockstep run (world, leader and follower as separate
processes over Zenoh) against raw MuJoCo stepping of the same model in one process, side by
side in one run. Run by hand: `python bench/bench_full_run.py [--runs N]`.

Both runs are the paper's scenario closed loop; in MuJoCo with the robots' stabiliser on (as
`tandem demo --world mujoco` runs it). The LIPM world's run is the protocol's cost alone.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
import json
import statistics
import tempfile
import time
from pathlib import Path

import mujoco

from common.scenario import load_scenario
from deploy.demo import DemoOptions, run_demo
from simhost.mjcf import world_xml
from simhost.mujoco_world import robot_placements, stretcher_at_the_hands

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"


def raw_real_time_factor(scenario_path: Path, sim_s: float) -> float:
    """Step the world's own model (both robots, stretcher; 1 ms) for sim_s in this process."""
    scenario = load_scenario(scenario_path)
    spec = stretcher_at_the_hands(scenario, robot_placements(scenario))
    model = mujoco.MjModel.from_xml_string(world_xml(spec))
    data = mujoco.MjData(model)
    steps = round(sim_s / model.opt.timestep)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return sim_s / (time.perf_counter() - start)


def full_run(scenario: Path, world: str, runs_dir: Path) -> dict[str, float]:
    """One `tandem demo` run (quiet); its loop's and its whole wall-clock real-time factor."""
    options = DemoOptions(scenario=scenario, world=world, rerun="off", runs_dir=runs_dir)
    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        status = asyncio.run(run_demo(options))
    wall = time.perf_counter() - start
    run = max(runs_dir.iterdir(), key=lambda p: p.stat().st_mtime)
    world_metrics = json.loads((run / "world.json").read_text())
    if status != 0:
        raise SystemExit(f"the {world} run did not finish (status {status}); see {run}")
    return {
        "sim_s": world_metrics["sim_s"],
        "loop_rtf": world_metrics["loop"]["real_time_factor"],
        "whole_rtf": world_metrics["sim_s"] / wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=3, help="runs of each kind (median shown)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        results: dict[str, list[dict[str, float]]] = {"lipm": [], "mujoco": []}
        raw: list[float] = []
        for _ in range(args.runs):  # interleaved, so that load drifts hit every kind alike
            results["mujoco"].append(full_run(PAPER, "mujoco", Path(tmp) / "runs"))
            results["lipm"].append(full_run(PAPER, "lipm", Path(tmp) / "runs"))
            raw.append(raw_real_time_factor(PAPER, results["mujoco"][-1]["sim_s"]))
    raw_rtf = statistics.median(raw)
    print(f"{'':40}{'real-time factor':>18}{'vs raw':>10}")
    print(f"{'raw MuJoCo stepping, one process':40}{raw_rtf:17.1f}×{1.0:10.2f}")
    for world, label in (("mujoco", "MuJoCo world"), ("lipm", "LIPM world")):
        loop = statistics.median(r["loop_rtf"] for r in results[world])
        whole = statistics.median(r["whole_rtf"] for r in results[world])
        print(f"{label + ', 3 processes, lockstep loop':40}{loop:17.1f}×{loop / raw_rtf:10.2f}")
        print(f"{label + ', 3 processes, incl. start-up':40}{whole:17.1f}×{whole / raw_rtf:10.2f}")
    sim_s = results["mujoco"][0]["sim_s"]
    print(f"({args.runs} runs each, median; {sim_s:.1f} s of sim time per run; rerun off)")


if __name__ == "__main__":
    main()
