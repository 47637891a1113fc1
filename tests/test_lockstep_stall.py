"""A world tick stuck past the command timeout says where it is stuck (simhost/lockstep.py)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from common.scenario import load_scenario
from deploy.inprocess import run_in_process
from simhost.lipm_world import LipmWorld
from simhost.process import WorldOptions

ROOT = Path(__file__).resolve().parents[1]
COMMAND_TIMEOUT_S = 0.6
STUCK_TICK = 20


def test_a_stuck_world_tick_writes_every_threads_stack(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """One tick's physics stuck 2.3 s: past the world's waits for both robots' commands (the
    command timeout each), its 0.5 s margin and its re-arming's 0.25 s, and less than the
    robots' 3 s patience. The world's stderr, which is its log, holds every thread's stack
    with the stuck call in it; the run still completes."""
    scenario_file = tmp_path / "short.toml"
    scenario_file.write_text(
        f'[scenario]\nextends = "{ROOT / "scenarios" / "sweep-10s.toml"}"\n'
        f"[safety]\npeer_wait_s = 0.5\ncommand_timeout_s = {COMMAND_TIMEOUT_S}\n"
    )
    scenario = load_scenario(scenario_file)
    advance = LipmWorld.advance
    calls = {"n": 0}

    def stuck_once(world: LipmWorld) -> None:
        calls["n"] += 1
        if calls["n"] == STUCK_TICK:
            time.sleep(2 * COMMAND_TIMEOUT_S + 0.5 + 0.6)
        advance(world)

    monkeypatch.setattr(LipmWorld, "advance", stuck_once)
    result = run_in_process(scenario, world=WorldOptions("lipm"), max_sim_s=0.5)
    assert result.metrics["ticks"] >= 50
    err = capfd.readouterr().err
    assert "Timeout (0:00:01.9" in err  # both robots' command timeouts, the margins
    assert "in stuck_once" in err  # the main thread's stack, where it is stuck


def test_a_healthy_run_writes_no_stacks(capfd: pytest.CaptureFixture[str]) -> None:
    scenario = load_scenario(ROOT / "scenarios" / "sweep-10s.toml")
    run_in_process(scenario, world=WorldOptions("lipm"), max_sim_s=0.5)
    assert "Timeout (" not in capfd.readouterr().err
