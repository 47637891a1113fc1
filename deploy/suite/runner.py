"""`tandem suite`: every scenario of a folder, the improved and the baseline law side by side.

Each (scenario, law) is one full distributed run in the chosen world, run as a batch
(deploy/batch.py: resumable, `jobs` at a time, each run in `<out>/runs/<scenario>-<law>/`);
`results.csv` holds a row per run with every thresholded metric; `report.md` has a table per
scenario with pass/fail on each threshold (deploy/suite/verdict.py, the bounds in
deploy/suite/thresholds.py). A suite's scenarios state only the physical facts of their
situation: a file with a robot-side table (the controllers' model, gains or stabiliser) is
refused, so every scenario runs the one controller with its defaults.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.errors import TandemError
from common.scenario import Scenario, load_scenario, read_document
from deploy.batch import BatchRun, Row, read_rows, rewrite_rows, run_batch
from deploy.demo import DemoOptions, RunOutcome
from simhost.process import world_refusals

KINDS = ("improved", "baseline")
ROBOT_TABLES = ("model", "controller", "stabiliser", "estimator", "feedforward", "follower")
RUN_ID = re.compile(r"^[A-Za-z0-9_-]+$")
COLUMNS = (
    "run",
    "scenario",
    "kind",
    "world",
    "stamp",
    "status",
    "reason",
    "falls",
    "slips",
    "leader_zmp_steady_x_m",
    "leader_zmp_steady_y_m",
    "follower_zmp_steady_x_m",
    "follower_zmp_steady_y_m",
    "leader_zmp_max_m",
    "follower_zmp_max_m",
    "pair_disp_x_m",
    "pair_disp_y_m",
    "pair_vel_x_mps",
    "pair_vel_y_mps",
    "pair_acc_x_mps2",
    "pair_acc_y_mps2",
    "stretcher_held_ticks",
    "stretcher_force_max_n",
    "stretcher_tilt_max_deg",
    "sim_s",
    "wall_s",
)


class SuiteError(TandemError):
    """A suite that cannot be run: its folder, a scenario in it, the options."""


@dataclass(frozen=True)
class SuiteOptions:
    directory: Path
    out: Path
    world: str = "mujoco"
    kinds: tuple[str, ...] = KINDS
    jobs: int = 1
    timeout_s: float = 600.0
    figures: bool = False  # draw the worst runs' figures into their directories


@dataclass(frozen=True)
class SuiteScenario:
    """One file of the suite: its scenario, its stamp (what a finished row must match to be
    kept on resuming: the file's whole document and the world) and what the world refuses."""

    path: Path
    scenario: Scenario
    stamp: str
    refused: tuple[str, ...]

    @property
    def key(self) -> str:
        return self.path.stem


def robot_tables(document: dict[str, Any]) -> list[str]:
    """The robot-side tables a scenario document sets (a suite's files may set none)."""
    return [table for table in ROBOT_TABLES if table in document]


def load_suite(directory: Path, world: str) -> list[SuiteScenario]:
    """Every `*.toml` of the folder, validated; every problem of every file named at once."""
    if not directory.is_dir():
        raise SuiteError(f"{directory} is not a folder of scenario files")
    paths = sorted(directory.glob("*.toml"))
    if not paths:
        raise SuiteError(f"{directory} holds no scenario (*.toml) files")
    problems: list[str] = []
    found = []
    for path in paths:
        if not RUN_ID.match(path.stem):
            problems.append(f"{path.name}: a suite file's name is its runs' id: A-Z a-z 0-9 _ -")
            continue
        try:
            document = read_document(path)
            scenario = load_scenario(path)
        except TandemError as exc:
            problems.append(str(exc))
            continue
        tables = robot_tables(document)
        if tables:
            problems.append(
                f"{path}: " + ", ".join(f"[{t}]" for t in tables) + ": a suite's scenario "
                "states only its situation's physical facts; the robots run their defaults"
            )
            continue
        text = json.dumps([document, world], sort_keys=True, default=str)
        stamp = hashlib.sha256(text.encode()).hexdigest()[:16]
        refused = tuple(world_refusals(scenario, world))
        found.append(SuiteScenario(path, scenario, stamp, refused))
    if problems:
        raise SuiteError(f"the suite {directory}:\n  - " + "\n  - ".join(problems))
    return found


def _axis(values: dict[str, Any] | None, axis: str) -> float | None:
    return None if not values else values.get(axis)


def _worst(values: dict[str, Any] | None) -> float | None:
    return None if not values else max(values.values())


def metrics_row(metrics: dict[str, Any], kind: str) -> Row:
    """The thresholded metrics of one run's metrics.json (deploy/reports/run_report.py)."""
    results = metrics.get("results", {}).get(kind, {})
    pair = results.get("pair", {})
    safety = metrics.get("safety", {})
    hardware = safety.get("hardware", {})
    row: Row = {
        "falls": " ".join(f"{r}@{t}" for r, t in sorted(safety.get("falls", {}).items())),
        "slips": " ".join(
            f"{r}@{h['slipped_at_tick']}"
            for r, h in sorted(hardware.items())
            if h.get("slipped_at_tick") is not None
        ),
        "sim_s": metrics.get("sim_s"),
    }
    for role in ("leader", "follower"):
        robot = results.get(role, {})
        for axis in ("x", "y"):
            row[f"{role}_zmp_steady_{axis}_m"] = _axis(robot.get("zmp_steady_max_m"), axis)
        row[f"{role}_zmp_max_m"] = _worst(robot.get("zmp_max_m"))
    for name, key in (
        ("disp", "displacement_error_max_m"),
        ("vel", "velocity_error_max_mps"),
        ("acc", "acceleration_error_max_mps2"),
    ):
        unit = key.rsplit("_", 1)[-1]
        for axis in ("x", "y"):
            row[f"pair_{name}_{axis}_{unit}"] = _axis(pair.get(key), axis)
    stretcher = metrics.get("stretcher") or {}
    row["stretcher_held_ticks"] = stretcher.get("held_ticks")
    row["stretcher_force_max_n"] = stretcher.get("internal_force_max_n")
    row["stretcher_tilt_max_deg"] = stretcher.get("tilt_max_deg")
    return row


def row_of(
    entry: SuiteScenario,
    kind: str,
    world: str,
    outcome: RunOutcome | None,
    wall_s: float,
    error: str,
) -> Row:
    """One results.csv row: the run, and what it measured."""
    row: Row = {
        "run": f"{entry.key}-{kind}",
        "scenario": entry.key,
        "kind": kind,
        "world": world,
        "stamp": entry.stamp,
        "wall_s": round(wall_s, 2),
    }
    if outcome is None:
        return {**row, "status": "error", "reason": error.replace("\n", "; ")}
    return {
        **row,
        **metrics_row(outcome.metrics, kind),
        "status": "ok" if outcome.ok else "stopped",
        "reason": outcome.failures.replace("\n", "; "),
    }


def refused_row(entry: SuiteScenario, kind: str, world: str) -> Row:
    """The row of a run the world refuses (not run, not written to results.csv)."""
    return {
        "run": f"{entry.key}-{kind}",
        "scenario": entry.key,
        "kind": kind,
        "world": world,
        "stamp": entry.stamp,
        "status": "refused",
        "reason": "; ".join(entry.refused),
    }


def _shown(row: Row) -> str:
    """The progress line's word on a run: the pair's errors, or why there are none."""
    x, y = row.get("pair_disp_x_m"), row.get("pair_disp_y_m")
    if row.get("status") == "error" or x is None or y is None:
        return str(row.get("status"))
    return f"{row['status']}, pair {1e3 * x:.2f} / {1e3 * y:.2f} mm"


def _drop_stale(path: Path, stamps: dict[str, str]) -> None:
    """Rows of a file since changed (or of another world, or gone from the folder) are run
    again: rewritten out (stamps: scenario → its stamp now)."""
    rows = read_rows(path, COLUMNS)
    kept = [r for r in rows.values() if stamps.get(r["scenario"]) == r["stamp"]]
    if len(kept) != len(rows):
        rewrite_rows(path, COLUMNS, kept)


async def run_suite(options: SuiteOptions) -> int:
    """Run every scenario × law not yet in results.csv; write report.md. Exit status 0 when
    the improved law passes every check of every scenario, 1 otherwise."""
    from deploy.reports.suite_report import write_suite_report

    entries = load_suite(options.directory, options.world)
    by_key = {f"{e.key}-{kind}": (e, kind) for e in entries for kind in options.kinds}
    results_path = options.out / "results.csv"
    _drop_stale(results_path, {e.key: e.stamp for e in entries})
    runs = [
        BatchRun(
            key,
            DemoOptions(
                scenario=entry.path,
                world=options.world,
                kind=kind,
                rerun="off",
                timeout_s=options.timeout_s,
                command=f"tandem suite {options.directory} (run {key})",
            ),
        )
        for key, (entry, kind) in by_key.items()
        if not entry.refused
    ]

    def row(run: BatchRun, outcome: RunOutcome | None, wall_s: float, error: str) -> Row:
        entry, kind = by_key[run.key]
        return row_of(entry, kind, options.world, outcome, wall_s, error)

    label = f"tandem suite ({options.world} world)"
    rows = await run_batch(runs, options.out, COLUMNS, row, options.jobs, label, _shown)
    rows += [
        refused_row(entry, kind, options.world) for entry, kind in by_key.values() if entry.refused
    ]
    report, passed = write_suite_report(rows, entries, options)
    print(f"results: {results_path}\nreport:  {report}", file=sys.stderr)
    return 0 if passed else 1
