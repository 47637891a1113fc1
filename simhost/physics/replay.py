"""A MuJoCo run replayed from its trace: the same world, the servos driven by the targets the
robots commanded tick by tick (world.trace.npz `<role>_joint_targets`), no robots and no
protocol. The physics is deterministic, so the bodies move exactly as they did in the run
(tests/test_replay.py); `bench/bench_tick.py` times it as the raw MuJoCo stepping of the walking
world against which the three-process loop is measured."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from common.control.lipm import Array
from common.scenario import Scenario
from simhost.physics.world import MujocoWorld
from simhost.world import ROLES, TickSnapshot


def replay(
    scenario: Scenario,
    targets: Mapping[str, Array],
    on_tick: Callable[[TickSnapshot], None] | None = None,
) -> MujocoWorld:
    """Step a fresh world of `scenario` through the run's targets ((ticks, 22) per robot);
    `on_tick` sees each tick's snapshot (None: none is taken). The world, after the last."""
    world = MujocoWorld(scenario)
    ticks = min(len(targets[role]) for role in ROLES)
    for k in range(ticks):
        for role in ROLES:
            world.apply(role, targets[role][k].tolist())
        world.advance()
        if on_tick is not None:
            on_tick(world.snapshot(k))
    return world
