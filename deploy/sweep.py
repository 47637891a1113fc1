"""`tandem sweep`: latency-injection experiments, each cell a full distributed run.

A grid file (docs/experiments.md) names the impairments of the leader → follower link (one-way
delay, uniform jitter, loss, burst length), the follower designs, the controllers and the seeds;
every combination is one run of the world, the leader and the follower as separate processes
over Zenoh (`deploy/demo.py`), `jobs` of them at a time, as a batch (deploy/batch.py): each
finished run is one row of `results.csv`, written as it ends; a killed sweep resumes from the
rows it has.
"""

from __future__ import annotations

import itertools
import os
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.errors import TandemError
from deploy.batch import BatchError, BatchRun, Row, read_rows, run_batch
from deploy.demo import DemoOptions, RunOutcome
from deploy.reports.sweep_report import write_sweep_report

COLUMNS = (
    "cell",
    "delay_s",
    "jitter_s",
    "loss",
    "burst",
    "follower",
    "kind",
    "seed",
    "status",
    "pair_max_x_m",
    "pair_max_y_m",
    "pair_max_m",
    "zmp_steady_max_m",
    "zmp_max_m",
    "sent",
    "dropped",
    "latency_mean_ms",
    "sim_s",
    "wall_s",
    "reason",
)


class SweepError(TandemError):
    """A grid file that cannot be run, or a results file that is not a sweep's."""


@dataclass(frozen=True)
class Cell:
    """One run of the grid."""

    delay_s: float
    jitter_s: float
    loss: float
    burst: float  # mean burst length in messages; 0: Bernoulli loss
    follower: str
    kind: str
    seed: int

    @property
    def key(self) -> str:
        """Its name, and its run id (so only A-Z a-z 0-9 _ -: 2.5 is written 2p5)."""

        def tag(value: float) -> str:
            return f"{value:g}".replace(".", "p").replace("-", "m")

        burst = f"-b{tag(self.burst)}" if self.burst else ""
        return (
            f"d{tag(self.delay_s * 1e3)}ms-j{tag(self.jitter_s * 1e3)}ms-l{tag(self.loss * 100)}pc"
            f"{burst}-{self.follower}-{self.kind}-s{self.seed}"
        )

    def link_args(self) -> tuple[str, ...]:
        args = ["--delay", str(self.delay_s), "--jitter", str(self.jitter_s)]
        args += ["--loss", str(self.loss), "--seed", str(self.seed)]
        if self.burst:
            args += ["--burst", str(self.burst)]
        return tuple(args)


@dataclass(frozen=True)
class Grid:
    """The axes of a sweep; `cells()` is their product."""

    scenario: Path
    world: str = "lipm"
    delays_s: tuple[float, ...] = (0.0,)
    jitters_s: tuple[float, ...] = (0.0,)
    losses: tuple[float, ...] = (0.0,)
    bursts: tuple[float, ...] = (0.0,)
    followers: tuple[str, ...] = ("predictive",)
    kinds: tuple[str, ...] = ("improved",)
    seeds: tuple[int, ...] = (1,)

    def cells(self) -> list[Cell]:
        return [
            Cell(*values)
            for values in itertools.product(
                self.delays_s,
                self.jitters_s,
                self.losses,
                self.bursts,
                self.followers,
                self.kinds,
                self.seeds,
            )
        ]


def load_grid(path: Path) -> Grid:
    """A grid file's `[sweep]` table, every problem named at once."""
    try:
        table = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SweepError(f"cannot read the grid {path}: {exc}") from exc
    sweep = table.pop("sweep", None)
    problems = [f"{name}: unknown table" for name in table]
    if not isinstance(sweep, dict):
        raise SweepError(f"grid {path}: needs a [sweep] table")

    def numbers(name: str, low: float, high: float, default: tuple[float, ...]) -> Any:
        values = sweep.pop(name, list(default))
        if not isinstance(values, list) or not values:
            problems.append(f"sweep.{name}: a non-empty list of numbers")
            return default
        bad = [v for v in values if not isinstance(v, int | float) or not low <= v <= high]
        if bad:
            problems.append(f"sweep.{name}: {bad} outside [{low}, {high}]")
        return tuple(float(v) for v in values)

    def choices(name: str, allowed: tuple[str, ...], default: tuple[str, ...]) -> Any:
        values = sweep.pop(name, list(default))
        if not isinstance(values, list) or not values or any(v not in allowed for v in values):
            problems.append(f"sweep.{name}: a non-empty list of {', '.join(allowed)}")
            return default
        return tuple(values)

    scenario = sweep.pop("scenario", None)
    if not isinstance(scenario, str):
        problems.append("sweep.scenario: the scenario file, a string")
        scenario = ""
    world = sweep.pop("world", "lipm")
    if world not in ("lipm", "mujoco"):
        problems.append("sweep.world: lipm or mujoco")
    seeds = sweep.pop("seeds", [1])
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) for s in seeds):
        problems.append("sweep.seeds: a non-empty list of integers")
        seeds = [1]
    grid = Grid(
        scenario=(path.parent / scenario).resolve() if scenario else path,
        world=world,
        delays_s=numbers("delays_s", 0.0, 10.0, (0.0,)),
        jitters_s=numbers("jitters_s", 0.0, 10.0, (0.0,)),
        losses=numbers("losses", 0.0, 0.99, (0.0,)),
        bursts=numbers("bursts", 0.0, 1000.0, (0.0,)),
        followers=choices("followers", ("predictive", "naive"), ("predictive",)),
        kinds=choices("controllers", ("improved", "baseline"), ("improved",)),
        seeds=tuple(seeds),
    )
    if any(0.0 < b < 1.0 for b in grid.bursts):
        problems.append("sweep.bursts: 0 (Bernoulli) or a mean burst of ≥ 1 message")
    problems += [f"sweep.{name}: unknown field" for name in sweep]
    if problems:
        raise SweepError(f"invalid grid {path}:\n  - " + "\n  - ".join(problems))
    return grid


def row_of(
    cell: Cell, outcome: RunOutcome | None, wall_s: float, error: str = ""
) -> dict[str, Any]:
    """One results.csv row: the cell, and what its run measured."""
    row: dict[str, Any] = {
        "cell": cell.key,
        "delay_s": cell.delay_s,
        "jitter_s": cell.jitter_s,
        "loss": cell.loss,
        "burst": cell.burst,
        "follower": cell.follower,
        "kind": cell.kind,
        "seed": cell.seed,
        "wall_s": round(wall_s, 2),
    }
    if outcome is None:
        return {**row, "status": "error", "reason": error}
    metrics = outcome.metrics
    results = metrics["results"].get(cell.kind, {})
    pair = results.get("pair", {}).get("displacement_error_max_m", {})
    robots = [results[r] for r in ("leader", "follower") if r in results]
    link = metrics["network"]["leader_to_follower"] or {}
    row.update(
        status="ok" if outcome.ok else "stopped",
        pair_max_x_m=pair.get("x"),
        pair_max_y_m=pair.get("y"),
        pair_max_m=max(pair.values()) if pair else None,
        zmp_steady_max_m=max((max(r["zmp_steady_max_m"].values()) for r in robots), default=None),
        zmp_max_m=max((max(r["zmp_max_m"].values()) for r in robots), default=None),
        sent=link.get("sent"),
        dropped=link.get("dropped"),
        latency_mean_ms=link.get("latency_mean_ms"),
        sim_s=metrics.get("sim_s"),
        reason=outcome.failures.replace("\n", "; "),
    )
    return row


def read_results(path: Path) -> dict[str, dict[str, str]]:
    """The rows a sweep already has, by cell (an interrupted last line is dropped)."""
    try:
        return read_rows(path, COLUMNS)
    except BatchError as exc:
        raise SweepError(str(exc)) from exc


@dataclass(frozen=True)
class SweepOptions:
    grid: Path
    out: Path
    jobs: int = max(1, (os.cpu_count() or 2) // 2)
    timeout_s: float = 600.0


async def run_sweep(options: SweepOptions) -> int:
    """Run every cell not yet in results.csv; 0 when every run finished its task."""
    grid = load_grid(options.grid)
    cells = {cell.key: cell for cell in grid.cells()}
    runs = [
        BatchRun(
            cell.key,
            DemoOptions(
                scenario=grid.scenario,
                world=grid.world,
                kind=cell.kind,
                follower=cell.follower,
                link_args=cell.link_args(),
                rerun="off",
                timeout_s=options.timeout_s,
                command=f"tandem sweep {options.grid} (cell {cell.key})",
                figures=False,
            ),
        )
        for cell in cells.values()
    ]
    read_results(options.out / "results.csv")  # another version's file: refused before any run
    options.out.mkdir(parents=True, exist_ok=True)
    (options.out / "grid.toml").write_text(options.grid.read_text())

    def row(run: BatchRun, outcome: RunOutcome | None, wall_s: float, error: str) -> Row:
        return row_of(cells[run.key], outcome, wall_s, error)

    label = f"tandem sweep ({grid.world} world)"
    rows = await run_batch(runs, options.out, COLUMNS, row, options.jobs, label)
    report = write_sweep_report(rows, grid.scenario, grid.world, grid.seeds, options.out)
    print(f"results: {options.out / 'results.csv'}\nreport:  {report}", file=sys.stderr)
    return 0 if all(r["status"] == "ok" for r in rows) else 1
