"""The links' ZMP against the cart-table's (common/robot/multibody.py)."""

from __future__ import annotations

import numpy as np
import pytest

from common.control.gains import PreviewWeights, improved_gains
from common.control.leader import LeaderController
from common.control.lipm import rest_state
from common.control.preview import LoopMode, ReferenceTrack
from common.robot.motion import Motion
from common.robot.multibody import multibody_zmp_offset, planned_com
from common.scenario import Scenario, load_scenario

from .conftest import PAPER_SCENARIO


@pytest.fixture(scope="module")
def walk() -> tuple[Scenario, Motion, np.ndarray]:
    """The paper's leader walk, scheduled by its task, and its open-loop CoM plan."""
    paper = load_scenario(PAPER_SCENARIO)
    motion = Motion(paper.leader_gait, 0)
    motion.schedule(paper.task_actions(0))
    model = paper.model
    steps = paper.controller.preview_steps(model.ts_s)
    ticks = np.arange(round((motion.walk_start_s or 0.0) / model.ts_s) + 900)
    track = ReferenceTrack(motion.zmp_reference(ticks, model.ts_s), steps)
    gains = improved_gains(model, PreviewWeights(), steps)
    dry = LeaderController(model, gains, track, LoopMode.OPEN, rest_state(motion.gait.start_zmp_m))
    return paper, motion, planned_com(dry, len(ticks))


def test_standing_the_cart_table_is_the_whole_body(
    walk: tuple[Scenario, Motion, np.ndarray],
) -> None:
    """Nothing moves before the walk: the links' ZMP is the CoM's (offset exactly 0), and in
    the walk the swing leg moves it by millimetres, not metres (|offset| in (1 mm, 5 cm))."""
    scenario, motion, plan = walk
    offset = multibody_zmp_offset(scenario.model, motion, plan)
    start = round((motion.walk_start_s or 0.0) / scenario.model.ts_s)
    assert np.all(offset[: start - 20] == 0.0)
    walking = np.abs(offset[start:, 0])
    assert 0.001 < walking.max() < 0.05


def test_a_delay_shifts_the_offset_by_whole_ticks(
    walk: tuple[Scenario, Motion, np.ndarray],
) -> None:
    """delay_s = 0.05 at Ts = 10 ms: the same offset 5 ticks later, zeros in front (exact)."""
    scenario, motion, plan = walk
    now = multibody_zmp_offset(scenario.model, motion, plan)
    later = multibody_zmp_offset(scenario.model, motion, plan, delay_s=0.05)
    np.testing.assert_array_equal(later[5:], now[:-5])
    np.testing.assert_array_equal(later[:5], np.zeros((5, 2)))
