"""Batches of full distributed runs, resumable: what `tandem sweep` and `tandem suite` run.

Each run of a batch is one `tandem demo` run (the world, the leader and the follower as
separate processes over Zenoh, deploy/demo.py) in its own directory `<out>/runs/<key>/`,
`jobs` of them at a time. Each finished run is one row of `<out>/results.csv`, written the
moment it ends: a killed batch resumes from the rows it has (its half-written last line and the
runs that errored are run again).
"""

from __future__ import annotations

import asyncio
import csv
import io
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from common.errors import TandemError
from deploy.demo import DemoOptions, RunOutcome, run_once
from deploy.progress import ProgressView

Row = dict[str, Any]
RowOf = Callable[["BatchRun", RunOutcome | None, float, str], Row]
FINISHED = ("ok", "stopped")  # statuses a resumed batch keeps; "error" runs again


class BatchError(TandemError):
    """A results file that is not this batch's."""


@dataclass(frozen=True)
class BatchRun:
    """One run of a batch: its key (its row's first column and its run id: A-Z a-z 0-9 _ -)
    and the demo it is; `runs_dir` and `run` are the batch's to set."""

    key: str
    demo: DemoOptions


def read_rows(path: Path, columns: Sequence[str]) -> dict[str, Row]:
    """The finished rows a batch already has, by key (an interrupted last line is dropped;
    a file with other columns is refused)."""
    if not path.exists():
        return {}
    text = path.read_text()
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]  # the line being written when it was killed
    reader = csv.DictReader(io.StringIO(text))
    if reader.fieldnames is not None and tuple(reader.fieldnames) != tuple(columns):
        raise BatchError(f"{path} is not a results file of this version: its columns differ")
    key = columns[0]
    return {row[key]: row for row in reader if row.get("status") in FINISHED}


def rewrite_rows(path: Path, columns: Sequence[str], rows: Sequence[Row]) -> None:
    """The results file with only these rows (a resumed batch drops what it must run again)."""
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, columns)
        writer.writeheader()
        writer.writerows(rows)


@dataclass
class BatchProgress:
    """`done/total`, the last run, and an ETA from the mean run time."""

    total: int
    done: int = 0
    started: float = field(default_factory=time.monotonic)
    ran: int = 0
    stream: Any = sys.stderr

    def run_done(self, key: str, shown: str) -> None:
        self.done += 1
        self.ran += 1
        elapsed = time.monotonic() - self.started
        eta = elapsed / self.ran * (self.total - self.done)
        filled = round(24 * self.done / self.total) if self.total else 24
        print(
            f"[{'#' * filled}{'-' * (24 - filled)}] {self.done}/{self.total}  ETA "
            f"{eta / 60:4.1f} min  {key}: {shown}",
            file=self.stream,
            flush=True,
        )


class Quiet(ProgressView):
    """A run's own progress is not shown (the batch's line is)."""

    def __init__(self) -> None:
        super().__init__(io.StringIO(), interactive=False)


def pair_shown(row: Row) -> str:
    """A sweep's progress: its run's worst pair error, or its status."""
    pair = row.get("pair_max_m")
    if isinstance(pair, float):
        return f"pair {1e3 * pair:6.2f} mm"
    return str(row["status"])


async def run_batch(
    runs: Sequence[BatchRun],
    out: Path,
    columns: Sequence[str],
    row_of: RowOf,
    jobs: int,
    label: str,
    shown: Callable[[Row], str] = pair_shown,
) -> list[Row]:
    """Every run whose key is not yet in `out/results.csv`, `jobs` at a time; every row, old
    and new (`row_of` makes a row of a run's outcome: None when it errored, with the error;
    `shown` what the progress line says of it)."""
    out.mkdir(parents=True, exist_ok=True)
    results_path = out / "results.csv"
    have = read_rows(results_path, columns)
    todo = [r for r in runs if r.key not in have]
    print(
        f"{label}: {len(runs)} runs, {len(runs) - len(todo)} already in {results_path}, "
        f"{jobs} at a time",
        file=sys.stderr,
    )
    rows = [have[r.key] for r in runs if r.key in have]
    fresh = not results_path.exists() or not have
    with results_path.open("w" if fresh else "a", newline="") as handle:
        writer = csv.DictWriter(handle, columns)
        if fresh:
            writer.writeheader()
            handle.flush()
        progress = BatchProgress(len(runs), done=len(runs) - len(todo))
        slots = asyncio.Semaphore(jobs)

        async def run_one(run: BatchRun) -> None:
            async with slots:
                started = time.monotonic()
                demo = replace(run.demo, run=run.key, runs_dir=out / "runs")
                run_dir = demo.runs_dir / run.key
                if run_dir.exists():  # a run that was going when the batch was killed
                    shutil.rmtree(run_dir)
                try:
                    outcome: RunOutcome | None = await run_once(demo, Quiet())
                    error = ""
                except TandemError as exc:
                    outcome, error = None, str(exc)
                row = row_of(run, outcome, time.monotonic() - started, error)
                writer.writerow(row)
                handle.flush()
                rows.append(row)
                progress.run_done(run.key, shown(row))

        await asyncio.gather(*(run_one(r) for r in todo))
    return rows
