"""Faults in a real MuJoCo run (`tandem demo`, three processes): a robot killed with SIGKILL,
a robot paused for 3 s (SIGSTOP, then SIGCONT), the world killed. Nothing is left running;
no robot falls; a robot stops as a robot stops — it stands with the load held — never just
exits; a killed process's recording keeps what it had written and its status is reported as
the signal."""

from __future__ import annotations

import asyncio
import json
import os
import signal
from pathlib import Path
from typing import Any

import pytest

from .harness import PeerProcess, run_processes

pytestmark = pytest.mark.slow
HEADER_BYTES = 4096  # an .rrd holding only its header and the static scene is about this big


def _pid_of(run: str, role: str) -> int | None:
    """The pid of the run's process playing `role` (its argv holds the run id)."""
    return next((pid for pid, argv in run_processes(run) if role.encode() in argv), None)


def _alive(run: str) -> list[int]:
    return [p for role in ("simhost", "leader", "follower") if (p := _pid_of(run, role))]


async def _faulted_demo(tmp_path: Path, run: str, fault: Any) -> PeerProcess:
    """A MuJoCo demo, `fault(run)` done one second into the walk, waited for to its end."""
    demo = PeerProcess(
        "deploy.cli", "demo", "--world", "mujoco", "--runs-dir", str(tmp_path), "--run", run
    )
    async with demo:
        assert demo.process is not None and demo.process.stderr is not None
        async with asyncio.timeout(90):
            while b"walk" not in await demo.process.stderr.readline():
                pass
            await asyncio.sleep(1.0)
            await fault(run)
            await demo.process.wait()
    return demo


async def _demo(tmp_path: Path, run: str, fault: Any) -> dict[str, Any]:
    """The faulted demo's metrics; nothing of the run left running."""
    await _faulted_demo(tmp_path, run, fault)
    await asyncio.sleep(0.5)
    assert _alive(run) == [], "processes of the run are still running"
    return json.loads((tmp_path / run / "metrics.json").read_text())


def _stopped_standing(metrics: dict[str, Any], role: str) -> None:
    safety = metrics["safety"][role]
    assert safety["status"] == 3, safety
    assert safety["standing_tick"] is not None, f"the {role} did not come to a stand: {safety}"


@pytest.mark.parametrize("victim", ["leader", "follower"])
async def test_a_killed_robot_is_reported_and_its_partner_stands(
    tmp_path: Path, victim: str
) -> None:
    async def kill(run: str) -> None:
        pid = _pid_of(run, victim)
        assert pid is not None
        os.kill(pid, signal.SIGKILL)

    metrics = await _demo(tmp_path, f"kill-{victim}", kill)
    survivor = "follower" if victim == "leader" else "leader"
    assert metrics["safety"][victim]["status"] == "SIGKILL"
    _stopped_standing(metrics, survivor)
    assert victim in metrics["safety"][survivor]["stop_reason"]
    assert not metrics["safety"]["falls"]
    recording = tmp_path / f"kill-{victim}" / f"{victim}.rrd"
    assert recording.stat().st_size > HEADER_BYTES, "the killed robot's recording was lost"
    assert "SIGKILL" in (tmp_path / f"kill-{victim}" / "report.md").read_text()


@pytest.mark.parametrize("victim", ["leader", "follower"])
async def test_a_robot_paused_3s_and_its_partner_both_stop_safely(
    tmp_path: Path, victim: str
) -> None:
    """The partner stops when the paused robot's states fall silent; the paused one, on
    waking, reads what waits for it — the world stepped on without it, or is gone — and stops
    too; nobody falls and the stretcher stays in the hands."""

    async def pause(run: str) -> None:
        pid = _pid_of(run, victim)
        assert pid is not None
        os.kill(pid, signal.SIGSTOP)
        await asyncio.sleep(3.0)
        os.kill(pid, signal.SIGCONT)

    metrics = await _demo(tmp_path, f"pause-{victim}", pause)
    for role in ("leader", "follower"):
        assert metrics["safety"][role]["status"] == 3, metrics["safety"][role]
        assert metrics["safety"][role]["stop_reason"], role
    survivor = "follower" if victim == "leader" else "leader"
    _stopped_standing(metrics, survivor)
    assert "held command" in metrics["safety"][victim]["stop_reason"]  # the world told it
    assert not metrics["safety"]["falls"]
    assert metrics["stretcher"]["held_ticks"] > 0
    assert metrics["stretcher"]["final_height_m"] > 0.5 * metrics["stretcher"]["lift_max_m"]


async def test_a_killed_world_stops_both_robots(tmp_path: Path) -> None:
    async def kill(run: str) -> None:
        pid = _pid_of(run, "simhost")
        assert pid is not None
        os.kill(pid, signal.SIGKILL)

    demo = await _faulted_demo(tmp_path, "kill-world", kill)
    assert demo.process is not None and demo.process.returncode != 0
    assert _alive("kill-world") == []
    stderr = demo.stderr.decode()
    assert "simhost exited SIGKILL" in stderr
    for role in ("leader", "follower"):
        log = (tmp_path / "kill-world" / f"{role}.log").read_text()
        assert "the world (simhost) is gone" in log, role
    ticks = _recorded_ticks(tmp_path / "kill-world" / "simhost.rrd", "/world/bodies/leader_torso")
    assert ticks and ticks == list(range(len(ticks))), "the killed world's recording was lost"


def _recorded_ticks(recording: Path, entity: str) -> list[int]:
    """The ticks of an entity's rows in a recording cut short (no footer: rerun says so)."""
    from rerun.chunk import RrdReader
    from rerun.error_utils import RerunWarning

    ticks: list[int] = []
    with pytest.warns(RerunWarning, match="truncated"):
        reader = RrdReader(recording)
    for chunk in reader.stream():
        if chunk.entity_path == entity and not chunk.is_static:
            ticks += chunk.to_record_batch().column("tick").to_pylist()
    return sorted(ticks)
