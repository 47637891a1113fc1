"""The approach in MuJoCo (threads: deploy/inprocess.py, the same run as three processes): a
robot that cannot see the stretcher stops within its few looks (the seeded approach done end
to end: tests/integration/test_approach.py)."""

from __future__ import annotations

import json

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
