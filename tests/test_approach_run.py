"""The approach end to end in MuJoCo (threads: deploy/inprocess.py, the same run as three
processes): from a seeded start each robot finds its handles, walks to its grasp pose within
1 cm and 3° by the world's truth, and the pair does the whole task; a robot that cannot see
the stretcher stops within its few looks."""

from __future__ import annotations

import json
from pathlib import Path

import msgspec
import pytest

from common.scenario import Scenario, load_scenario

pytestmark = pytest.mark.slow

SHORT = "scenarios/sweep-10s.toml"


def _approach(**fields: float | int | bool) -> Scenario:
    scenario = load_scenario(SHORT)
    return scenario.with_settings(
        world=msgspec.structs.replace(scenario.world, camera_hz=4.0),
        approach=msgspec.structs.replace(scenario.approach, enabled=True, **fields),
    )


def test_from_a_seeded_start_both_reach_their_grasp_poses_and_do_the_task(tmp_path: Path) -> None:
    from deploy.inprocess import WorldOptions, run_in_process

    out = tmp_path / "world.json"
    result = run_in_process(
        _approach(seed=3, budget_s=26.0), world=WorldOptions(kind="mujoco"), metrics_out=out
    )
    assert result.status == {"leader": 0, "follower": 0}
    metrics = json.loads(out.read_text())
    for role in ("leader", "follower"):
        robot = metrics["robots"][role]
        assert robot["fell_at_tick"] is None
        assert robot["grasp_pose_error_m"] <= 0.01
        assert robot["grasp_pose_error_deg"] <= 3.0
    assert metrics["stretcher"]["held_ticks"] > 0


def test_a_robot_that_cannot_see_the_stretcher_stops_after_its_looks(
    capfd: pytest.CaptureFixture[str],
) -> None:
    """The head pitched fully down sees the floor at its feet, not handles 0.9 m away: each
    robot stops after its three looks (StopKind.NOT_SEEN), standing, long before the task."""
    from deploy.inprocess import WorldOptions, run_in_process

    scenario = _approach(seed=3, look_pitch_deg=25.0, distance_m=(0.9, 1.0))
    result = run_in_process(scenario, world=WorldOptions(kind="mujoco"), max_sim_s=12.0)
    assert result.status == {"leader": 3, "follower": 3}
    events = [json.loads(line) for line in capfd.readouterr().out.splitlines() if line[:1] == "{"]
    stops = {e["role"]: e["kind"] for e in events if e.get("event") == "stopping"}
    assert stops["leader"] == "not_seen" or stops["follower"] == "not_seen"
    assert set(stops.values()) <= {"not_seen", "peer_stopping"}
    assert all(r["fell_at_tick"] is None for r in result.metrics["robots"].values())
