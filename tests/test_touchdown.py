"""A swing foot that meets the floor early is held where it met it (common/robot/touchdown.py)."""

from __future__ import annotations

import numpy as np

from common.robot.nao import Side
from common.robot.stabiliser import LOADED_N
from common.robot.touchdown import EarlyTouchdown

AIR = 0.0
ON = LOADED_N  # the least load that counts as on the floor


def _path(n: int) -> list[np.ndarray]:
    """A swing path's targets: down 1 mm a tick from 10 mm, 1 mm forward a tick."""
    return [np.array([0.001 * i, 0.05, 0.010 - 0.001 * i]) for i in range(n)]


def test_a_foot_loaded_as_it_comes_down_is_held_at_the_target_it_touched_down_at() -> None:
    """Lifted (no load), then loaded at tick 6 of its descent: from tick 6 on the target is
    tick 5's, whatever the plan says (exact); before, the plan's."""
    touchdown = EarlyTouchdown()
    path = _path(10)
    sent = [
        touchdown.target(Side.LEFT, target, ON if i >= 6 else AIR, True)
        for i, target in enumerate(path)
    ]
    for i in range(6):
        np.testing.assert_array_equal(sent[i], path[i])
    for i in range(6, 10):
        np.testing.assert_array_equal(sent[i], path[5])


def test_a_load_at_lift_off_or_on_the_way_is_not_a_landing() -> None:
    """The foot still carrying weight as it lifts (before it was ever in the air), and a scuff
    while it still travels (not only coming down), leave it on its plan (exact)."""
    touchdown = EarlyTouchdown()
    path = _path(8)
    loads = [ON, ON, AIR, AIR, ON, ON, AIR, AIR]
    coming_down = [False, False, False, False, False, False, True, True]
    for target, load, down in zip(path, loads, coming_down, strict=True):
        np.testing.assert_array_equal(touchdown.target(Side.RIGHT, target, load, down), target)


def test_double_support_and_the_next_swing_start_afresh() -> None:
    """Held on one swing; after double support (standing) the other foot's swing, lifted
    and still in the air, follows its plan (exact)."""
    touchdown = EarlyTouchdown()
    path = _path(4)
    touchdown.target(Side.LEFT, path[0], AIR, True)
    touchdown.target(Side.LEFT, path[1], ON, True)
    np.testing.assert_array_equal(touchdown.target(Side.LEFT, path[2], ON, True), path[0])
    touchdown.standing()
    for target in path:
        np.testing.assert_array_equal(touchdown.target(Side.RIGHT, target, AIR, True), target)
    touchdown.standing()
    touchdown.target(Side.LEFT, path[0], AIR, True)
    np.testing.assert_array_equal(touchdown.target(Side.LEFT, path[3], AIR, True), path[3])
