"""`tandem sweep`: each cell a real three-process run; results.csv row by row; resumable."""

from __future__ import annotations

import asyncio
import signal
from pathlib import Path

import pytest

from deploy.sweep import read_results

from .harness import ROOT, PeerProcess

pytestmark = pytest.mark.slow  # whole runs: outside the fast set

GRID = ROOT / "deploy" / "sweeps" / "smoke.toml"  # 2 delays x 2 follower designs, 10 s runs


def rows(out: Path) -> list[dict[str, str]]:
    """The finished runs' rows (the sweep's own reader)."""
    return list(read_results(out / "results.csv").values())


async def sweep(out: Path, *args: str) -> PeerProcess:
    return PeerProcess("deploy.cli", "sweep", str(GRID), "--out", str(out), *args)


async def test_a_killed_sweep_resumes_without_redoing_finished_runs(tmp_path: Path) -> None:
    """SIGTERM after the first row: the sweep stops (130); run again it does only the rest;
    a third time it does nothing. The rows say what the issue expects of the designs: at
    100 ms the predictive follower holds 4 mm, the naive one is far worse."""
    first = await sweep(tmp_path, "--jobs", "1")
    async with first:
        assert first.process is not None
        async with asyncio.timeout(120):
            while not rows(tmp_path):
                await asyncio.sleep(0.2)
        assert await first.stop(signal.SIGTERM, timeout_s=20) == 130
    done_before = {r["cell"] for r in rows(tmp_path)}
    stamps = {c: (tmp_path / "runs" / c / "world.json").stat().st_mtime_ns for c in done_before}
    assert 1 <= len(done_before) < 4

    second = await sweep(tmp_path, "--jobs", "2")
    async with second:
        assert second.process is not None
        assert await asyncio.wait_for(second.process.wait(), 180) == 0
    assert f"{len(done_before)} already in" in second.stderr.decode()
    table = {r["cell"]: r for r in rows(tmp_path)}
    lines = (tmp_path / "results.csv").read_text().splitlines()
    assert len(table) == 4 and len(lines) == 1 + 4  # a header, one row per run, none twice
    for cell, stamp in stamps.items():  # the finished runs were not run again
        assert (tmp_path / "runs" / cell / "world.json").stat().st_mtime_ns == stamp
    assert all(r["status"] == "ok" for r in table.values())
    predictive = float(table["d100ms-j0ms-l0pc-predictive-improved-s1"]["pair_max_m"])
    naive = float(table["d100ms-j0ms-l0pc-naive-improved-s1"]["pair_max_m"])
    assert predictive <= 0.004 and naive > 2 * predictive
    assert (tmp_path / "pair_error_vs_delay.png").stat().st_size > 0
    assert "predictive" in (tmp_path / "report.md").read_text()

    third = await sweep(tmp_path)
    async with third:
        assert third.process is not None
        assert await asyncio.wait_for(third.process.wait(), 60) == 0
    assert "4 already in" in third.stderr.decode() and len(rows(tmp_path)) == 4
