"""Benchmark: where each robot's tick goes, function by function: thread CPU per tick and
calls per tick of the tick's pieces, the world and both robots as threads of one process.

Run by hand: `python bench/bench_robot_calls.py [--scenario F] [--world mujoco|lipm]
[--function module:Qualified.name ...] [--step-only]`. The run is deploy/inprocess.py's,
pinned to one core (taskset) as bench/bench_robot_step.py's; each named function is wrapped
to charge the CPU of the thread that calls it (time.thread_time_ns), inclusive of what it
calls, counted from each robot's first tick (the start-up's dry runs call some of the same
functions). A sampling profiler resolves a 0.4 ms step poorly (py-spy at 500–2000 Hz takes a
few hundred samples of a run's steps); this counts every call. A wrapper costs about a
microsecond a call, charged to its callers: compare a function's figure with its own
callers', not with bench_robot_step's groups. Each robot's step (Segment.step) is also given
per tick: its median, mean and 90th percentile; `--step-only` wraps nothing else, so that no
other wrapper is in them (another tree's: run it with that tree first on PYTHONPATH).
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import subprocess
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"
ROBOTS = ("follower", "leader")
FIRST_TICK = "common.robot.segment:Segment.step"  # a robot's counts start at its first call
TICK_PIECES = (
    FIRST_TICK,
    "common.robot.body_control:BodyControl.measure",
    "common.robot.body_control:BodyControl.ik_targets",
    "common.robot.body_control:BodyControl._stabilise",
    "common.robot.body_control:BodyControl.command",
    "common.robot.body_control:BodyControl.feet",
    "common.robot.model:BodyPose.set",
    "common.robot.whole_body:solve",
    "common.robot.leg_ik:solve_leg",
    "common.robot.stabiliser:Stabiliser.step",
    "common.robot.body:CoMObserver.update",
    "common.robot.zmp_estimate:ZmpEstimate.update",
    "common.control.preview:PreviewLaw.step_summed",
    "common.robot.motion:Motion.at",
    "follower.controller:FollowerController.step",
    "common.control.leader:LeaderController.step",
    "common.robot.loop:RobotLoop._answer",
    "common.robot.hardware:LockstepHardware.write",
    "common.robot.loop:PeerLink.publish",
    "common.transport.session:Inbox.deliver",
    "common.robot.hardware:next_sample",
)


class Counts:
    """Per thread and function: CPU ns and calls since the thread's first tick."""

    def __init__(self) -> None:
        self.cpu: defaultdict[str, defaultdict[str, list[int]]] = defaultdict(
            lambda: defaultdict(lambda: [0, 0])
        )
        self.ticking: set[str] = set()
        self.steps: defaultdict[str, list[int]] = defaultdict(list)  # each step's CPU (ns)

    def wrapped(self, name: str, function: Callable[..., Any]) -> Callable[..., Any]:
        """`function` charging its thread's CPU to `name`."""

        def counted(*args: Any, **kwargs: Any) -> Any:
            thread = threading.current_thread().name
            if name == FIRST_TICK and thread not in self.ticking:
                self.ticking.add(thread)
                self.cpu[thread].clear()  # what the start-up called does not count
            start = time.thread_time_ns()
            try:
                return function(*args, **kwargs)
            finally:
                spent = time.thread_time_ns() - start
                entry = self.cpu[thread][name]
                entry[0] += spent
                entry[1] += 1
                if name == FIRST_TICK:
                    self.steps[thread].append(spent)

        return counted


def wrap(counts: Counts, target: str) -> None:
    """Replace `module:Qualified.name` by its counted wrapper (a module's function also where
    another module imported it by name)."""
    module_name, _, qualified = target.partition(":")
    module = importlib.import_module(module_name)
    *path, attribute = qualified.split(".")
    owner: Any = module
    for part in path:
        owner = getattr(owner, part)
    if isinstance(owner, type):
        original = owner.__dict__[attribute]
        setattr(owner, attribute, counts.wrapped(target, original))
        return
    original = getattr(owner, attribute)
    counted = counts.wrapped(target, original)
    for loaded in list(sys.modules.values()):
        if loaded is not None and getattr(loaded, attribute, None) is original:
            setattr(loaded, attribute, counted)


def child(scenario: Path, world: str, targets: list[str]) -> None:
    """The counted in-process run; prints µs of CPU per tick and calls per tick, per robot."""
    counts = Counts()
    for target in targets:
        wrap(counts, target)
    from common.scenario import load_scenario
    from deploy.inprocess import run_in_process
    from simhost.process import WorldOptions

    run_in_process(load_scenario(scenario), world=WorldOptions(kind=world))
    for robot in ROBOTS:
        rows = counts.cpu[robot]
        ticks = max(rows[FIRST_TICK][1], 1)
        steps = sorted(counts.steps[robot]) or [0]
        median, mean = statistics.median(steps) / 1e3, statistics.mean(steps) / 1e3
        tail = steps[int(0.9 * (len(steps) - 1))] / 1e3
        print(f"\n{robot}: {ticks} ticks; its step per tick: median {median:.1f}, mean {mean:.1f},")
        print(f"90th percentile {tail:.1f} µs CPU")
        print("µs CPU per tick (inclusive), calls per tick")
        for name, (ns, calls) in sorted(rows.items(), key=lambda row: -row[1][0]):
            print(f"{ns / ticks / 1e3:9.1f} {calls / ticks:6.2f}  {name}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", type=Path, default=PAPER)
    parser.add_argument("--world", choices=["mujoco", "lipm"], default="mujoco")
    parser.add_argument("--function", action="append", default=[], metavar="MODULE:NAME")
    parser.add_argument("--step-only", action="store_true", help="wrap the step alone")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    targets = [FIRST_TICK] if args.step_only else [*TICK_PIECES, *args.function]
    if args.child:
        child(args.scenario.resolve(), args.world, targets)
        return
    argv = ["taskset", "-c", "1", sys.executable, __file__, "--child"]
    argv += ["--scenario", str(args.scenario.resolve()), "--world", args.world]
    argv += [f"--function={name}" for name in args.function]
    argv += ["--step-only"] if args.step_only else []
    result = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"the counted run failed:\n{result.stderr[-2000:]}")
    print(f"{args.scenario.name}, {args.world} world, in-process, one core")
    print(result.stdout[result.stdout.find("\nfollower:") :])


if __name__ == "__main__":
    main()
