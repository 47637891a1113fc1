"""Benchmark: each robot's CPU per tick by group, the world and both robots as threads of one
process (deploy/inprocess.py: no Zenoh, no process start), and optionally an older commit's.

Run by hand: `python bench/bench_robot_step.py [--scenario F] [--world mujoco|lipm] [--runs N]
[--before GIT_REF]`. Each run is one in-process run with TANDEM_TICK_PROFILE set, pinned to
one core (taskset: the threads take turns, none spins on the GIL across cores); the robots'
groups are the CPU of their own threads (common/timing.py), so the world's thread and the
other robot do not count. `robot step` sums every group but the waits, the start-up and
"other" (where an older tree charges its start-up). With --before, the same runs of
`GIT_REF` (a git worktree) go as subprocesses interleaved with this tree's, so that machine
noise hits both alike; medians of the runs side by side. Marks cost about a microsecond each
(a thread-CPU clock read), in both trees alike.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"
ROBOTS = ("follower", "leader")
NOT_THE_STEP = ("waits", "start-up", "other")  # other: an older tree charges its start-up there
RUN = (
    "import sys; from pathlib import Path; from common.scenario import load_scenario;"
    "from deploy.inprocess import run_in_process; from simhost.process import WorldOptions;"
    "run_in_process(load_scenario(Path(sys.argv[1])), world=WorldOptions(kind=sys.argv[2]))"
)


def profiled(
    tree: Path, scenario: Path, world: str, directory: Path
) -> dict[str, dict[str, float]]:
    """One in-process run of the source tree `tree`: each robot's profile (µs CPU per tick by
    group, and `robot step`)."""
    env = {**os.environ, "PYTHONPATH": str(tree), "TANDEM_TICK_PROFILE": str(directory)}
    subprocess.run(
        ["taskset", "-c", "1", sys.executable, "-c", RUN, str(scenario), world],
        cwd=tree,
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    result: dict[str, dict[str, float]] = {}
    for role in ROBOTS:
        report = json.loads((directory / f"{role}.json").read_text())
        ticks = max(report["ticks"], 1)
        groups = {g: ns / ticks / 1e3 for g, ns in report["cpu_ns"].items()}
        groups["robot step"] = sum(v for g, v in groups.items() if g not in NOT_THE_STEP)
        result[role] = groups
    return result


def print_table(columns: dict[str, list[dict[str, dict[str, float]]]]) -> None:
    """µs CPU per tick, per group and robot: medians of each column's runs."""
    names = list(columns)
    groups = sorted({g for runs in columns.values() for r in runs for p in r.values() for g in p})
    groups.sort(key=lambda g: g == "robot step")
    header = "".join(f"{f'{role} {name}':>22s}" for role in ROBOTS for name in names)
    print(f"{'µs CPU per tick':18s}{header}")
    for group in groups:
        cells = []
        for role in ROBOTS:
            for name in names:
                values = [r[role].get(group, 0.0) for r in columns[name]]
                cells.append(f"{statistics.median(values):22.1f}")
        print(f"{group:18s}" + "".join(cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", type=Path, default=PAPER)
    parser.add_argument("--world", choices=["mujoco", "lipm"], default="mujoco")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--before", metavar="GIT_REF", help="also run this commit's, interleaved")
    args = parser.parse_args()
    scenario = args.scenario.resolve()
    columns: dict[str, list[dict[str, dict[str, float]]]] = {"now": []}
    with tempfile.TemporaryDirectory() as tmp:
        old = None
        if args.before:
            old = Path(tmp) / "before"
            subprocess.run(
                ["git", "worktree", "add", "--detach", str(old), args.before], cwd=ROOT, check=True
            )
            columns = {args.before: [], "now": []}
        try:
            for i in range(args.runs):
                if old is not None:
                    directory = Path(tmp) / f"before{i}"
                    columns[args.before].append(profiled(old, scenario, args.world, directory))
                columns["now"].append(profiled(ROOT, scenario, args.world, Path(tmp) / f"now{i}"))
        finally:
            if old is not None:
                subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT)
    print(f"{scenario.name}, {args.world} world, in-process, {args.runs} runs")
    print_table(columns)


if __name__ == "__main__":
    main()
