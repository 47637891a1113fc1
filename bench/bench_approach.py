"""Benchmark: the approach from seeded random starts, in MuJoCo with three processes (the
per-seed table of docs/perception.md, The approach). Run by hand:
`python bench/bench_approach.py [--seeds 0-9] [--scenario scenarios/paper.toml]
[--runs-dir /tmp/approach_runs]` (≈ 1–2 min a seed here); `--table-only` tabulates runs
already in --runs-dir.

Each seed is `tandem demo --world mujoco --approach-seed N` of the scenario; per seed: each
robot's start (distance, bearing, heading off its grasp pose), how far it stood from its grasp
pose as the hands closed (the world's truth), whether it fell, and both exit statuses.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

from common.scenario import load_scenario, schema
from simhost.approach import start_offset

TARGET_M, TARGET_DEG = 0.01, 3.0


def _seeds(text: str) -> list[int]:
    low, _, high = text.partition("-")
    return list(range(int(low), int(high or low) + 1))


def run_seed(seed: int, scenario: str, runs: Path) -> None:
    command = [
        sys.executable, "-m", "deploy.cli", "demo", "--world", "mujoco", "--scenario", scenario,
        "--approach-seed", str(seed), "--rerun", "off", "--run", f"approach-s{seed}",
        "--runs-dir", str(runs),
    ]  # fmt: skip
    with (runs / f"s{seed}.log").open("w") as log:
        subprocess.run(command, stdout=log, stderr=subprocess.STDOUT, check=False)


def row(seed: int, scenario: str, runs: Path) -> tuple[str, bool]:
    """One seed's table row and whether it met the target."""
    plain = load_scenario(scenario)
    drawn = plain.with_settings(
        world=schema.WorldSettings(camera_hz=4.0), approach=schema.ApproachSettings(seed=seed)
    )
    run = runs / f"approach-s{seed}"
    world = json.loads((run / "world.json").read_text()) if (run / "world.json").exists() else {}
    metrics = (
        json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").exists() else {}
    )
    robots = world.get("robots", {})
    cells, ok = [str(seed)], bool(robots)
    for role in ("leader", "follower"):
        o = start_offset(drawn, role)
        start = (
            f"{math.hypot(o.x_m, o.y_m):.2f} m, {math.degrees(math.atan2(-o.y_m, -o.x_m)):+.0f}°,"
            f" {math.degrees(o.theta_rad):+.0f}°"
        )
        r = robots.get(role, {})
        error_m, error_deg = r.get("grasp_pose_error_m"), r.get("grasp_pose_error_deg")
        reached = error_m is not None and error_m <= TARGET_M and error_deg <= TARGET_DEG
        fell = r.get("fell_at_tick") is not None
        ok = ok and reached and not fell
        error = "—" if error_m is None else f"{1e3 * error_m:.1f} mm, {error_deg:.2f}°"
        cells += [start, error + (" FELL" if fell else "")]
    safety = metrics.get("safety", {})
    status = {r: safety[r]["status"] for r in ("leader", "follower") if r in safety}
    done = bool(status) and all(code == 0 for code in status.values())
    cells.append(" / ".join(str(status.get(r, "—")) for r in ("leader", "follower")))
    return "| " + " | ".join(cells) + " |", ok and done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", default="0-9")
    parser.add_argument("--scenario", default="scenarios/paper.toml")
    parser.add_argument("--runs-dir", type=Path, default=Path("/tmp/approach_runs"))
    parser.add_argument("--table-only", action="store_true")
    args = parser.parse_args()
    args.runs_dir.mkdir(parents=True, exist_ok=True)
    seeds = _seeds(args.seeds)
    if not args.table_only:
        done = [s for s in seeds if (args.runs_dir / f"approach-s{s}").exists()]
        if done:  # the demo would refuse the run id, and the table show the old run
            raise SystemExit(
                f"{args.runs_dir} already holds runs of seeds {done}: give another --runs-dir, "
                "or --table-only to tabulate them"
            )
        for seed in seeds:
            run_seed(seed, args.scenario, args.runs_dir)
    print("| seed | leader start | leader at the grasp | follower start | follower at the grasp"
          " | exit (leader / follower) |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    met = 0
    for seed in seeds:
        line, ok = row(seed, args.scenario, args.runs_dir)
        met += ok
        print(line)
    print(f"\n{met} of {len(seeds)} seeds: both within {TARGET_M * 1e3:.0f} mm and {TARGET_DEG}°,"
          " no fall, the whole task done")  # fmt: skip


if __name__ == "__main__":
    main()
