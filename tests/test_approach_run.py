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


def test_a_walks_start_does_not_depend_on_how_long_its_body_takes_to_build(
    tmp_path: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Seed 3's first walk (planned from its look, started BUILD_S later): with the builds
    0.3 s slower in wall time the run is the same run, bit for bit (the starting tick waits
    for its body; it used to start at the first tick the build happened to be done)."""
    import time
    from pathlib import Path

    import numpy as np

    from common.robot.approach import ApproachDriver
    from deploy.inprocess import WorldOptions, run_in_process

    scenario = _approach(seed=3, budget_s=26.0)
    build = ApproachDriver._walk_body
    traces = []
    for delay_s in (0.0, 0.3):

        def slow(driver: ApproachDriver, goal: object, delay_s: float = delay_s) -> object:
            time.sleep(delay_s)
            return build(driver, goal)  # type: ignore[arg-type]

        monkeypatch.setattr(ApproachDriver, "_walk_body", slow)
        out = Path(str(tmp_path)) / f"run{delay_s}.json"
        run_in_process(scenario, world=WorldOptions(kind="mujoco"), max_sim_s=9.0, metrics_out=out)
        traces.append(np.load(out.with_suffix(".trace.npz")))
    for key in ("leader_joint_targets", "follower_joint_targets", "follower_com_world"):
        np.testing.assert_array_equal(traces[0][key], traces[1][key], err_msg=key)
