"""Benchmark: a 60-run sweep of 10 s scenarios (deploy/sweeps/bench60.toml), each run a full
three-process run over Zenoh, then killed and resumed. Run by hand:
`python bench/bench_sweep.py [--jobs N] [--kill-after ROWS]`. Target: under 10 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from deploy.sweep import read_results

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "deploy" / "sweeps" / "bench60.toml"


def rows(out: Path) -> list[dict[str, str]]:
    """The finished runs' rows (the sweep's own reader)."""
    return list(read_results(out / "results.csv").values())


def sweep(out: Path, jobs: int) -> subprocess.Popen[bytes]:
    argv = [sys.executable, "-m", "deploy.cli", "sweep", str(GRID), "--out", str(out)]
    return subprocess.Popen([*argv, "--jobs", str(jobs)], cwd=ROOT, stderr=subprocess.DEVNULL)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--jobs", type=int, default=2, help="runs at a time")
    parser.add_argument("--kill-after", type=int, default=20, help="SIGTERM after this many rows")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        start = time.monotonic()
        first = sweep(out, args.jobs)
        while len(rows(out)) < args.kill_after and first.poll() is None:
            time.sleep(0.5)
        first.send_signal(signal.SIGTERM)
        first.wait()
        killed_at = time.monotonic() - start
        before = {r["cell"]: (out / "runs" / r["cell"] / "world.json").stat().st_mtime_ns
                  for r in rows(out) if r["status"] == "ok"}  # fmt: skip
        status = sweep(out, args.jobs).wait()
        total = time.monotonic() - start
        table = rows(out)
        redone = [c for c, t in before.items()
                  if (out / "runs" / c / "world.json").stat().st_mtime_ns != t]  # fmt: skip
        ok = sum(r["status"] == "ok" for r in table)
        lines = len((out / "results.csv").read_text().splitlines())
    print(f"60-run sweep, {args.jobs} at a time, killed after {len(before)} rows "
          f"({killed_at:.0f} s) and resumed")  # fmt: skip
    print(f"  wall time, kill and resume included: {total / 60:.1f} min (target < 10 min)")
    print(f"  per run: {total / len(table):.1f} s of wall for ≈ 10 s of sim time")
    print(f"  rows: {lines - 1} (one per run), finished {len(table)}, ok {ok}")
    print(f"  runs redone after the resume: {len(redone)}; final status {status}")


if __name__ == "__main__":
    main()
