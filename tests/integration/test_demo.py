"""`tandem demo`: world, leader, follower (and a router) as separate processes, end to end."""

from __future__ import annotations

import asyncio
import json
import os
import signal
from pathlib import Path

import pytest

from .harness import ROOT, PeerProcess, run_processes

pytestmark = pytest.mark.slow  # whole runs: outside the fast set

PAPER = ROOT / "scenarios" / "paper.toml"


def _processes_of(run: str) -> list[str]:
    """Command lines of live processes that belong to a run (its id is in their argv)."""
    return [b" ".join(argv).decode(errors="replace") for _, argv in run_processes(run)]


async def test_demo_through_a_router_with_jitter_and_loss_holds_4mm(tmp_path: Path) -> None:
    """The demo's must-show: 50 ms ± 20 ms and 5 % loss, predictive follower, improved DMPC,
    routed through `tandem router`, in the LIPM world: exit 0, the pair within 4 mm, every
    file written, and the metrics in the shape of `tandem offline --json` plus network and
    safety."""
    demo = PeerProcess(
        "deploy.cli",
        "demo",
        "--world",
        "lipm",
        "--json",
        "--figures",
        "--router",
        "--runs-dir",
        str(tmp_path),
        "--run",
        "jittery",
        *("--delay", "0.05", "--jitter", "0.02", "--loss", "0.05", "--seed", "7"),
    )
    async with demo:
        assert demo.process is not None
        status = await asyncio.wait_for(demo.process.wait(), 120)
    assert status == 0, demo.stderr.decode()[-2000:]
    run = tmp_path / "jittery"
    metrics = json.loads((run / "metrics.json").read_text())
    pair = metrics["results"]["improved"]["pair"]["displacement_error_max_m"]
    assert pair["x"] <= 0.004 and pair["y"] <= 0.004
    offline_shape = {"zmp_max_m", "zmp_rms_m", "zmp_steady_max_m"}
    offline_shape |= {"zmp_mid_single_support_max_m", "zmp_mid_single_support_rms_m"}
    assert set(metrics["results"]["improved"]["leader"]) == offline_shape
    link = metrics["network"]["leader_to_follower"]
    assert link["dropped"] > 0 and 40 <= link["latency_mean_ms"] <= 60
    assert metrics["safety"]["leader"]["status"] == 0 and not metrics["safety"]["falls"]
    for name in ("run.rrd", "report.md", "leader_zmp.png", "pair_displacement_error.png"):
        assert (run / name).stat().st_size > 0, name
    report = (run / "report.md").read_text()
    assert "CoM displacement err max" in report and "latency mean" in report
    assert "router.log" in os.listdir(run)
    assert "![leader_zmp](leader_zmp.png)" in report


async def test_ctrl_c_stops_every_process_of_the_demo(tmp_path: Path) -> None:
    """SIGINT to the demo mid-run: it stops its children, says where the logs are, exits 130,
    and no process of the run is left."""
    demo = PeerProcess("deploy.cli", "demo", "--runs-dir", str(tmp_path), "--run", "stopped")
    async with demo:
        assert demo.process is not None and demo.process.stderr is not None
        async with asyncio.timeout(60):
            while b"walk" not in await demo.process.stderr.readline():
                pass
        status = await demo.stop(signal.SIGINT, timeout_s=20)
    assert status == 130
    assert "interrupted" in demo.stderr.decode()
    assert _processes_of("stopped") == []


async def test_a_bad_scenario_starts_nothing(tmp_path: Path) -> None:
    """A scenario with a wrong field: one clear message naming it, status 2, no run folder."""
    bad = tmp_path / "bad.toml"
    bad.write_text(PAPER.read_text() + "\n[model]\nts_s = -1\n")
    demo = PeerProcess("deploy.cli", "demo", "--scenario", str(bad), "--runs-dir", str(tmp_path))
    async with demo:
        assert demo.process is not None
        status = await asyncio.wait_for(demo.process.wait(), 30)
    assert status == 2
    assert "ts_s" in demo.stderr.decode() and str(bad) in demo.stderr.decode()
    assert not any(p.is_dir() for p in tmp_path.iterdir())
