"""The approach end to end in MuJoCo with three processes over Zenoh: from a seeded start each
robot finds its handles, walks to its grasp pose within 1 cm and 3° by the world's truth, and
the pair does the whole task (the short paper scenario, a 26 s budget)."""

from __future__ import annotations

from pathlib import Path

import pytest

from .harness import ROOT, started_run

pytestmark = pytest.mark.slow  # a whole run: outside the fast set

SHORT = ROOT / "scenarios" / "sweep-10s.toml"


async def test_from_a_seeded_start_both_reach_their_grasp_poses_and_do_the_task(
    tmp_path: Path,
) -> None:
    scenario = tmp_path / "approach.toml"
    scenario.write_text(
        f'[scenario]\nname = "approach-short"\nextends = "{SHORT}"\n\n'
        "[world]\ncamera_hz = 4.0\n\n[approach]\nenabled = true\nseed = 3\nbudget_s = 26.0\n"
    )
    async with started_run(tmp_path, scenario=scenario, world="mujoco") as t:
        codes = await t.wait_all(timeout_s=300.0)
    assert codes == {"simhost": 0, "leader": 0, "follower": 0}
    fired = [e["command"] for e in t["leader"].of_kind("action")]
    assert fired[:2] == ["approach", "ready"] and fired[-1] == "stand"  # the plan's, in order
    metrics = t.metrics()
    for role in ("leader", "follower"):
        robot = metrics["robots"][role]
        assert robot["fell_at_tick"] is None
        assert robot["grasp_pose_error_m"] <= 0.01
        assert robot["grasp_pose_error_deg"] <= 3.0
    assert metrics["stretcher"]["held_ticks"] > 0
