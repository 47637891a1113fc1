"""A MuJoCo run replayed from its trace moves the bodies exactly as the run did."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from common.scenario import load_scenario
from deploy.inprocess import run_in_process
from simhost.physics.replay import replay
from simhost.world import ROLES, TickSnapshot

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # over 5 s: outside the fast set
def test_the_servo_targets_of_a_trace_replay_the_run_bit_for_bit(tmp_path: Path) -> None:
    """Through the grasp and the lift (6 s): the trace's targets, stepped by a fresh world
    with no robots, give every tick's true CoM equal to the run's (exactly: the physics is
    deterministic and the targets are the servos' own)."""
    scenario = load_scenario(ROOT / "scenarios" / "paper.toml")
    out = tmp_path / "world.json"
    run_in_process(scenario, metrics_out=out, max_sim_s=6.0)
    trace = np.load(out.with_suffix(".trace.npz"))
    targets = {role: trace[f"{role}_joint_targets"] for role in ROLES}
    com: dict[str, list[np.ndarray]] = {role: [] for role in ROLES}

    def keep(snapshot: TickSnapshot) -> None:
        for role, robot in snapshot.robots.items():
            com[role].append(robot.com_m)

    world = replay(scenario, targets, keep)
    assert world.tick == len(targets["leader"]) > 550
    for role in ROLES:
        np.testing.assert_array_equal(np.array(com[role]), trace[f"{role}_com_world"])
