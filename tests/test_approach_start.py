"""`[approach]`: the world puts each robot at its seeded start, the stretcher where the grasp
poses put it, and measures how far a robot stands from its grasp pose (simhost/approach.py)."""

from __future__ import annotations

import math
from pathlib import Path

import msgspec
import numpy as np
import pytest

from common.clock import from_datetime
from common.errors import ScenarioError
from common.robot.task import APPROACH_LEAD_S, approach_disagreements, task_part
from common.scenario import Scenario, load_scenario, schema
from simhost.approach import stance_error, start_offset

PAPER = "scenarios/paper.toml"


def _with_approach(seed: int) -> Scenario:
    scenario = load_scenario(PAPER)
    return scenario.with_settings(
        world=msgspec.structs.replace(scenario.world, camera_hz=4.0),
        approach=schema.ApproachSettings(enabled=True, seed=seed),
    )


def test_an_approach_without_cameras_or_with_a_reversed_range_is_refused() -> None:
    scenario = load_scenario(PAPER)
    with pytest.raises(ScenarioError) as caught:
        scenario.with_settings(
            approach=schema.ApproachSettings(enabled=True, distance_m=(1.0, 0.4))
        )
    assert "world.camera_hz" in str(caught.value)
    assert "approach.distance_m" in str(caught.value)


@pytest.mark.parametrize("seed", range(20))
def test_the_start_offsets_keep_to_the_table(seed: int) -> None:
    scenario = _with_approach(seed)
    a = scenario.approach
    for role in ("leader", "follower"):
        offset = start_offset(scenario, role)
        distance = math.hypot(offset.x_m, offset.y_m)
        bearing = math.degrees(math.atan2(-offset.y_m, -offset.x_m))
        assert a.distance_m[0] <= distance <= a.distance_m[1]
        assert abs(bearing) <= a.bearing_deg + 1e-9
        assert abs(math.degrees(offset.theta_rad)) <= a.heading_deg + 1e-9
        assert offset == start_offset(scenario, role)
    leader = start_offset(scenario, "leader")
    assert leader != start_offset(scenario, "follower")


def test_stance_error_is_the_midpoint_distance_and_the_heading_turn() -> None:
    feet = np.array([[0.03, 0.05], [0.01, -0.05]])  # midpoint (0.02, 0)
    yaws = np.array([0.1, 0.3])  # mean 0.2
    distance, turn = stance_error(feet, yaws, np.array([0.0, 0.0]), -0.1)
    assert distance == pytest.approx(0.02, abs=1e-12)
    assert turn == pytest.approx(0.3, abs=1e-12)


def test_the_plan_starts_with_the_approach_and_the_task_the_budget_later() -> None:
    """`approach` at once, `ready` at the budget's end; the task's rows as without
    an approach, each the budget later."""
    plain = load_scenario(PAPER)
    approach = _with_approach(1)
    budget_ns = round(approach.approach.budget_s * 1e9)
    actions = approach.task_actions(0)
    head = [(a.command, from_datetime(a.execute_at)) for a in actions[:2]]
    assert head == [("approach", round(APPROACH_LEAD_S * 1e9)), ("ready", budget_ns)]
    assert actions[0].params == {"budget_s": approach.approach.budget_s}
    shifted = [
        (a.command, from_datetime(a.execute_at) - from_datetime(b.execute_at))
        for a, b in zip(task_part(actions), plain.task_actions(0), strict=True)
    ]
    assert [c for c, _ in shifted] == [a.command for a in plain.task_actions(0)]
    assert all(delta == budget_ns for _, delta in shifted)


def test_the_follower_refuses_a_plan_whose_approach_is_not_its_own() -> None:
    actions = _with_approach(1).task_actions(0)
    budget = _with_approach(1).approach.budget_s
    assert approach_disagreements(actions, budget) == []
    assert approach_disagreements(actions, budget + 1.0) == [
        f"approach: budget_s = {budget}, this robot's scenario says {budget + 1.0}"
    ]
    assert approach_disagreements(task_part(actions), budget) == [
        "the plan has no approach (approach, ready); this robot's scenario has one"
    ]
    assert approach_disagreements(actions, None) == [
        "approach: this robot's scenario has no [approach]",
        "ready: this robot's scenario has no [approach]",
    ]


@pytest.mark.slow
def test_the_world_puts_each_robot_at_its_start_away_from_its_grasp_pose() -> None:
    """The world's truth at tick 0 against the draw: the ankles' midpoint as far from the grasp
    pose as drawn and turned as drawn, to the settling's few millimetres."""
    from simhost.physics.world import MujocoWorld

    scenario = _with_approach(3)
    world = MujocoWorld(scenario)
    for role, body in world.bodies.items():
        offset = start_offset(scenario, role)
        gait = scenario.gait_of(role)
        ankles = np.mean([xyz[:2] for xyz in gait.feet_at(0.0).values()], axis=0)
        yaws = np.arctan2(world.data.xmat[body.feet_ids, 3], world.data.xmat[body.feet_ids, 0])
        distance, turn = stance_error(
            world.data.xpos[body.feet_ids, :2],
            yaws,
            body.pose.to_world(ankles),
            body.pose.theta_rad,
        )
        assert distance == pytest.approx(math.hypot(offset.x_m, offset.y_m), abs=0.005)
        assert turn == pytest.approx(abs(offset.theta_rad), abs=math.radians(0.5))


def test_the_demo_writes_the_runs_scenario_with_the_approach_on(tmp_path: Path) -> None:
    from deploy.demo import DemoOptions, _with_approach

    options = DemoOptions(scenario=Path(PAPER), world="mujoco", approach_seed=7)
    path = _with_approach(options, tmp_path, load_scenario(PAPER))
    scenario = load_scenario(path)
    assert scenario.approach.enabled and scenario.approach.seed == 7
    assert scenario.world.camera_hz == 4.0
    assert scenario.leader_gait.footsteps == load_scenario(PAPER).leader_gait.footsteps
