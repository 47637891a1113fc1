"""Benchmark: where each process's tick goes, and the three-process loop against raw MuJoCo.

Run by hand: `python bench/bench_tick.py [--scenario F] [--world mujoco|lipm] [--runs N]
[--lockstep strict|pipelined|both] [--before GIT_REF]`; --lockstep both runs the strict and
the pipelined lockstep (simhost/lockstep.py) interleaved and prints both; --before also runs
the user's demo of an older commit (a git worktree) and of this tree as subprocesses,
interleaved, and prints their wall time and each process's CPU per tick side by side.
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
import subprocess
import sys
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


def profiled_run(
    scenario: Path, world: str, directory: Path, pipelined: bool = False
) -> dict[str, object]:
    """One quiet demo run with every process profiling its ticks into `directory`."""
    from deploy.demo import DemoOptions, run_demo

    os.environ["TANDEM_TICK_PROFILE"] = str(directory / "profile")
    options = DemoOptions(
        scenario=scenario,
        world=world,
        rerun="off",
        runs_dir=directory,
        figures=False,
        pipelined=pipelined,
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


def demo_subprocess(tree: Path, runs_dir: Path, run: str) -> dict[str, object]:
    """`tandem demo --world mujoco --rerun off` of the source tree `tree` as a user runs it
    (a subprocess: start-up and files included): its wall time, and each process's CPU per
    tick, every thread and the main thread, read from /proc until it exits."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env.pop("TANDEM_TICK_PROFILE", None)
    argv = [sys.executable, "-m", "deploy.cli", "demo", "--world", "mujoco", "--rerun", "off"]
    argv += ["--runs-dir", str(runs_dir), "--run", run]
    hz = os.sysconf("SC_CLK_TCK")
    cpu: dict[tuple[str, str, str], float] = {}
    start = time.perf_counter()
    child = subprocess.Popen(
        argv, cwd=tree, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    while child.poll() is None:
        for pid in os.listdir("/proc"):
            if not pid.isdigit():
                continue
            try:
                cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                if b"deploy.cli" not in cmdline or run.encode() not in cmdline:
                    continue
                role = cmdline[cmdline.index(b"deploy.cli") + 1].decode()
                for tid in os.listdir(f"/proc/{pid}/task"):
                    stat = Path(f"/proc/{pid}/task/{tid}/stat").read_text()
                    fields = stat[stat.rindex(")") + 2 :].split()
                    main_thread = "main" if tid == pid else "other"
                    cpu[(role, tid, main_thread)] = (int(fields[11]) + int(fields[12])) / hz
            except (OSError, ValueError):
                continue
        time.sleep(0.05)
    wall = time.perf_counter() - start
    ticks = json.loads((runs_dir / run / "world.json").read_text())["ticks"]
    by_process: dict[str, dict[str, float]] = {}
    for (role, _, thread), seconds in cpu.items():
        entry = by_process.setdefault(role, {"main": 0.0, "all": 0.0})
        entry["all"] += seconds / ticks * 1e6
        if thread == "main":
            entry["main"] += seconds / ticks * 1e6
    return {"wall_s": wall, "ticks": ticks, "cpu_us_per_tick": by_process}


def print_before_after(
    before: list[dict[str, object]], after: list[dict[str, object]], ref: str
) -> None:
    """The user's demo, before (`ref`) and now, side by side: medians of the runs."""
    print(f"\n`tandem demo --world mujoco --rerun off` as a user runs it: {ref} | now")
    walls = [statistics.median(r["wall_s"] for r in runs) for runs in (before, after)]  # type: ignore[misc]
    print(
        f"{'whole run, wall s':34s}{walls[0]:10.2f}{walls[1]:10.2f}   ({walls[0] / walls[1]:.1f}x)"
    )
    for role in ROLES:
        for thread in ("main", "all"):
            cells = [
                statistics.median(r["cpu_us_per_tick"].get(role, {}).get(thread, 0.0) for r in runs)  # type: ignore[attr-defined]
                for runs in (before, after)
            ]
            label = f"{role} CPU/tick, {'main thread' if thread == 'main' else 'all threads'} us"
            ratio = cells[0] / cells[1] if cells[1] else float("nan")
            print(f"{label:34s}{cells[0]:10.0f}{cells[1]:10.0f}   ({ratio:.1f}x)")
    print("(CPU per tick includes start-up and the end's books: every second the process used)")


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
    parser.add_argument("--lockstep", choices=["strict", "pipelined", "both"], default="strict")
    parser.add_argument(
        "--before",
        metavar="GIT_REF",
        help="also run the user's demo of this commit (a git worktree), side by side",
    )
    args = parser.parse_args()
    modes = ["strict", "pipelined"] if args.lockstep == "both" else [args.lockstep]
    runs: dict[str, list[dict[str, object]]] = {mode: [] for mode in modes}
    raw: list[float] = []
    before: list[dict[str, object]] = []
    after: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as tmp:
        old_tree = _worktree(args.before, Path(tmp)) if args.before else None
        for i in range(args.runs):
            for mode in modes:
                directory = Path(tmp) / f"{mode}{i}"
                pipelined = mode == "pipelined"
                runs[mode].append(profiled_run(args.scenario, args.world, directory, pipelined))
            if args.world == "mujoco":
                raw.append(raw_real_time_factor(args.scenario, runs[modes[0]][-1]["trace"]))  # type: ignore[arg-type]
            if old_tree is not None:
                before.append(demo_subprocess(old_tree, Path(tmp) / "runs", f"before{i}"))
                after.append(demo_subprocess(ROOT, Path(tmp) / "runs", f"after{i}"))
        if old_tree is not None:
            subprocess.run(["git", "worktree", "remove", "--force", str(old_tree)], cwd=ROOT)
    if raw:
        print(f"raw MuJoCo stepping, the run replayed: {statistics.median(raw):6.1f}x real time")
    for mode in modes:
        print_loop(runs[mode], f"{args.world}, {mode}", statistics.median(raw) if raw else None)
    for mode in modes:
        print(f"\n{mode} lockstep:")
        print_groups(runs[mode])
    print("\nµs per tick, CPU of the tick loop's thread (wall in brackets); median of the runs")
    if before:
        print_before_after(before, after, args.before)


def print_loop(runs: list[dict[str, object]], label: str, raw: float | None) -> None:
    """The loop's real-time factor (and its share of the raw stepping's), the whole demo's."""
    loop_rtf = [r["loop"]["real_time_factor"] for r in runs]  # type: ignore[index]
    sim_s = [r["loop"]["ticks_timed"] * 0.01 for r in runs]  # type: ignore[index]
    whole = [s / r["wall_s"] for s, r in zip(sim_s, runs, strict=True)]  # type: ignore[operator]
    share = f" ({100 * statistics.median(loop_rtf) / raw:.0f} % of raw)" if raw else ""
    print(f"three-process loop ({label}): {statistics.median(loop_rtf):6.1f}x real time" + share)
    wall = statistics.median([r["wall_s"] for r in runs])  # type: ignore[type-var]
    print(f"  tandem demo whole (no figures): {statistics.median(whole):6.2f}x ({wall:.1f} s wall)")


def _worktree(ref: str, tmp: Path) -> Path:
    """A checkout of `ref` to run the old code from."""
    tree = tmp / "before"
    subprocess.run(["git", "worktree", "add", "--detach", str(tree), ref], cwd=ROOT, check=True)
    return tree


if __name__ == "__main__":
    main()
