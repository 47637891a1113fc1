"""Benchmark: where each process's tick goes, and the three-process loop against raw MuJoCo.

Run by hand: `python bench/bench_tick.py [--scenario F] [--world mujoco|lipm] [--runs N]`.
Each run is one `tandem demo` (world, follower and leader as processes over Zenoh, no
recording) with TANDEM_TICK_PROFILE set: every process writes its wall and CPU time per group
(common/timing.py) and this prints them per tick, side by side. After each run, the raw MuJoCo
stepping of the same walking world: the run replayed from its servo targets
(simhost/physics/replay.py) in this process, interleaved so that machine noise hits both.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"
ROLES = ("simhost", "follower", "leader")


def raw_real_time_factor(scenario_path: Path, trace_path: Path) -> float:
    """The walking world's raw stepping: a fresh MuJoCo world driven by the run's own servo
    targets (simhost/physics/replay.py: the same bodies, contacts, grips and pushes; no
    robots, no protocol, no books), timed in this process."""
    import numpy as np

    from common.scenario import load_scenario
    from simhost.physics.replay import replay

    trace = np.load(trace_path)
    targets = {role: trace[f"{role}_joint_targets"] for role in ("leader", "follower")}
    scenario = load_scenario(scenario_path)
    replay(scenario, {role: t[:1] for role, t in targets.items()})  # imports, caches
    start = time.perf_counter()
    world = replay(scenario, targets)
    elapsed = time.perf_counter() - start
    return world.tick * scenario.model.ts_s / elapsed


def profiled_run(scenario: Path, world: str, directory: Path) -> dict[str, object]:
    """One quiet demo run with every process profiling its ticks into `directory`."""
    from deploy.demo import DemoOptions, run_demo

    os.environ["TANDEM_TICK_PROFILE"] = str(directory / "profile")
    options = DemoOptions(
        scenario=scenario, world=world, rerun="off", runs_dir=directory, figures=False
    )
    start = time.perf_counter()
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            status = asyncio.run(run_demo(options))
    finally:
        os.environ.pop("TANDEM_TICK_PROFILE", None)
    wall = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"the {world} run did not finish (status {status}); see {directory}")
    run = max(
        (p for p in directory.iterdir() if p.name != "profile"), key=lambda p: p.stat().st_mtime
    )
    loop = json.loads((run / "world.json").read_text())["loop"]
    profiles = {
        role: json.loads((directory / "profile" / f"{role}.json").read_text()) for role in ROLES
    }
    return {"wall_s": wall, "loop": loop, "profiles": profiles, "trace": run / "world.trace.npz"}


def print_groups(runs: list[dict[str, object]]) -> None:
    """µs per tick by group and process: CPU (wall), medians over the runs."""
    print(f"\n{'group':18s}" + "".join(f"{role:>22s}" for role in ROLES))
    groups = sorted({g for r in runs for p in r["profiles"].values() for g in p["cpu_ns"]})  # type: ignore[attr-defined]
    for group in groups:
        cells = []
        for role in ROLES:
            cpu, wall = [], []
            for r in runs:
                p = r["profiles"][role]  # type: ignore[index]
                ticks = max(p["ticks"], 1)
                cpu.append(p["cpu_ns"].get(group, 0) / ticks / 1e3)
                wall.append(p["wall_ns"].get(group, 0) / ticks / 1e3)
            cells.append(f"{statistics.median(cpu):9.1f} ({statistics.median(wall):7.1f})")
        print(f"{group:18s}" + "".join(f"{c:>22s}" for c in cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", type=Path, default=PAPER)
    parser.add_argument("--world", choices=["mujoco", "lipm"], default="mujoco")
    parser.add_argument("--runs", type=int, default=2)
    args = parser.parse_args()
    runs, raw = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.runs):
            runs.append(profiled_run(args.scenario, args.world, Path(tmp) / f"run{i}"))
            if args.world == "mujoco":
                raw.append(raw_real_time_factor(args.scenario, runs[-1]["trace"]))  # type: ignore[arg-type]
    loop_rtf = [r["loop"]["real_time_factor"] for r in runs]  # type: ignore[index]
    sim_s = [r["loop"]["ticks_timed"] * 0.01 for r in runs]  # type: ignore[index]
    whole = [s / r["wall_s"] for s, r in zip(sim_s, runs, strict=True)]  # type: ignore[operator]
    share = ""
    if raw:
        print(f"raw MuJoCo stepping, the run replayed: {statistics.median(raw):6.1f}x real time")
        share = f" ({100 * statistics.median(loop_rtf) / statistics.median(raw):.0f} % of raw)"
    print(
        f"three-process loop ({args.world}):    {statistics.median(loop_rtf):6.1f}x real time"
        + share
    )
    print(
        f"tandem demo whole (no figures): {statistics.median(whole):6.2f}x "
        f"({statistics.median([r['wall_s'] for r in runs]):.1f} s wall)"
    )  # type: ignore[index]
    print_groups(runs)
    print("\nµs per tick, CPU of the tick loop's thread (wall in brackets); median of the runs")


if __name__ == "__main__":
    main()
