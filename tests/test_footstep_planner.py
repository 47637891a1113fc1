"""Footstep planner: walks to goal poses, within NAO's step limits, ending at the goal."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from common.control.footstep_planner import clear_footsteps, walk_to
from common.control.gait import Foot, Footstep, GaitPlan
from common.control.step_limits import StepLimits, walk_problems
from common.control.support import soles_down_at, support_polygon, zmp_in_support
from common.errors import ControlError
from tests.conftest import DEFAULT_TIMING

STANCE_M, INSET_M = 0.07, 0.01
"""A stance whose ankles stand 0.09 m apart, just over NAO's 0.088 m minimum separation."""

coordinates = st.floats(-2.0, 2.0, allow_subnormal=False)
headings = st.floats(-math.pi, math.pi)
goals = st.one_of(
    st.tuples(coordinates, coordinates, headings),
    st.tuples(st.just(0.0), st.just(0.0), headings),  # turns in place
    st.tuples(st.just(0.0), coordinates, st.just(0.0)),  # sideways
    st.tuples(st.floats(-2.0, 0.0), st.just(0.0), st.just(0.0)),  # backwards
)


def planned(goal: tuple[float, float, float], stance_m: float = STANCE_M) -> GaitPlan:
    """The walk to `goal` from standing at the origin, closing step included."""
    steps = walk_to(*goal, stance_width_m=stance_m, zmp_inset_m=INSET_M)
    return GaitPlan(np.zeros(2), steps, DEFAULT_TIMING, stance_m, INSET_M)


def end_pose(gait: GaitPlan) -> tuple[np.ndarray, dict[Foot, float]]:
    """Where a walk leaves the robot standing: the feet's ZMP midpoint and their yaws."""
    feet = gait.final_feet_zmp
    return (feet[Foot.LEFT] + feet[Foot.RIGHT]) / 2, gait.final_feet_yaw


@pytest.mark.slow  # over 5 s: outside the fast set
@settings(max_examples=60, deadline=None)
@given(goal=goals, stance_m=st.floats(0.068, 0.12))
@example(goal=(0.0, 0.0, math.pi), stance_m=0.068)
@example(goal=(0.0, 0.0, -math.pi), stance_m=STANCE_M)
@example(goal=(0.0, 2.0, 0.0), stance_m=STANCE_M)
@example(goal=(-2.0, 0.0, 0.0), stance_m=STANCE_M)
@example(goal=(2.0, -2.0, 3.0), stance_m=0.14)
def test_every_step_is_within_the_limits_and_the_walk_ends_at_the_goal(
    goal: tuple[float, float, float], stance_m: float
) -> None:
    """Random goals (|x|, |y| ≤ 2 m, heading ±180°, turns in place, sideways, backwards;
    stances 0.088–0.14 m between the ankles): feet alternate, every step and the closing step
    are within every limit (1e-9) and every swing keeps the soles 1 mm apart, the robot ends
    within 5 mm and 1° of the goal, both feet at its heading; hypothesis prints a failing
    goal."""
    gait = planned(goal, stance_m)
    feet = [s.foot for s in gait.footsteps]
    assert all(a is not b for a, b in itertools.pairwise(feet))
    assert walk_problems(gait) == []
    middle, yaws = end_pose(gait)
    assert np.linalg.norm(middle - goal[:2]) <= 0.005
    assert abs(math.remainder(yaws[Foot.LEFT] - goal[2], 2 * math.pi)) <= math.radians(1)
    assert yaws[Foot.LEFT] == yaws[Foot.RIGHT]


@pytest.mark.slow  # over 5 s: outside the fast set
def test_zmp_reference_stays_in_the_support_polygon(rng: np.random.Generator) -> None:
    """Twelve random goals (seed printed): every 20 ms the ZMP reference lies inside the
    soles on the ground, at least 5 mm in (the ZMP points are 1 cm inside the ankles and
    NAO's soles reach 3.8 cm inward)."""
    for _ in range(12):
        goal = (*rng.uniform(-1.0, 1.0, 2), rng.uniform(-math.pi, math.pi))
        gait = planned(goal)
        times = gait.sample_times(0.02)
        for t, zmp in zip(times, gait.zmp_reference(times), strict=True):
            polygon = support_polygon(soles_down_at(gait, float(t)))
            assert zmp_in_support(zmp, polygon, margin_m=0.005), (goal, t)


@pytest.mark.parametrize(
    ("goal", "first"),
    [
        ((0.0, 0.3, 0.0), Foot.LEFT),
        ((0.0, -0.3, 0.0), Foot.RIGHT),
        ((0.0, 0.0, 1.0), Foot.LEFT),
        ((0.0, 0.0, -1.0), Foot.RIGHT),
        ((1.0, 0.0, 0.0), Foot.LEFT),
    ],
)
def test_the_foot_on_the_side_of_the_motion_leads(
    goal: tuple[float, float, float], first: Foot
) -> None:
    """Going or turning left the left foot steps first, right the right; forward, the left."""
    assert walk_to(*goal, stance_width_m=STANCE_M, zmp_inset_m=INSET_M)[0].foot is first


@pytest.mark.parametrize(
    ("goal", "steps"),
    [((1.0, 0.0, 0.0), 13), ((-0.4, 0.0, 0.0), 10), ((0.0, 0.36, 0.0), 9)],
)
def test_straight_walks_take_the_fewest_steps(goal: tuple[float, float, float], steps: int) -> None:
    """At the minimum separation (0.088 m) each step lands at most 0.08 m ahead of the other
    foot, 0.04 m behind, or 0.16 m beside it, so 1 m forward needs ⌈1/0.08⌉ = 13 footsteps,
    0.4 m back 10, and 0.36 m left 9 (the right foot gains 0.16 − 0.088 m a pair: 4 pairs,
    then the left lands); the closing step follows."""
    found = walk_to(*goal, stance_width_m=0.068, zmp_inset_m=INSET_M)
    assert len(found) == steps


def test_a_turn_in_place_turns_the_outer_foot_most() -> None:
    """Turning 90° left in place, the left foot turns out by up to 0.5 rad a step and the
    right foot, turning in, by at most its inward limit (0.1 … 0.5 rad with separation)."""
    gait = planned((0.0, 0.0, math.pi / 2))
    yaws = [0.0] + [s.heading_rad for s in gait.footsteps]
    turns = np.diff(yaws)
    left = [turn for turn, s in zip(turns, gait.footsteps, strict=True) if s.foot is Foot.LEFT]
    assert max(left) == pytest.approx(0.5, abs=1e-9)
    assert len(gait.footsteps) <= 8


def test_walk_from_a_start_off_the_origin() -> None:
    """Standing at (0.1, −0.05), the goal is still in the robot frame: it ends there (1e-9)."""
    start = np.array([0.1, -0.05])
    steps = walk_to(0.4, 0.2, 0.6, stance_width_m=STANCE_M, zmp_inset_m=INSET_M, start_zmp_m=start)
    gait = GaitPlan(start, steps, DEFAULT_TIMING, STANCE_M, INSET_M)
    middle, yaws = end_pose(gait)
    np.testing.assert_allclose(middle, [0.4, 0.2], atol=1e-9)
    assert yaws[Foot.LEFT] == pytest.approx(0.6, abs=1e-9)
    assert walk_problems(gait) == []


def test_standing_at_the_goal_needs_no_steps() -> None:
    """The goal is the start pose (heading 2π too): no footsteps."""
    for heading in (0.0, 2 * math.pi):
        assert walk_to(0.0, 0.0, heading, stance_width_m=STANCE_M, zmp_inset_m=INSET_M) == []


def test_a_stance_narrower_than_the_minimum_separation_is_refused() -> None:
    """The paper's stance (0.06 m + 2 × 0.01 m inset = 0.08 m between the ankles) is under
    NAO's 0.088 m: refused, naming the stance; limits allowing it plan with it."""
    with pytest.raises(ControlError, match=r"stance \(0\.0800 m between the ankles"):
        walk_to(0.5, 0.0, 0.0, stance_width_m=0.06, zmp_inset_m=0.01)
    narrow = StepLimits(min_separation_m=0.08)
    steps = walk_to(0.5, 0.0, 0.0, stance_width_m=0.06, zmp_inset_m=0.01, limits=narrow)
    assert walk_problems(GaitPlan(np.zeros(2), steps, DEFAULT_TIMING, 0.06, 0.01), narrow) == []


def _drifting(drift_m: float) -> list[Footstep]:
    """The paper's six steps (8 cm, ZMP ±3 cm), each landing `drift_m` further left."""
    return [
        Footstep(foot, 0.08 * (i + 1), (0.03 if foot is Foot.LEFT else -0.03) + drift_m * (i + 1))
        for i, foot in enumerate(itertools.islice(itertools.cycle(Foot), 6))
    ]


def test_given_footsteps_that_make_the_soles_collide_are_moved_out_until_they_clear() -> None:
    # 1.5 cm of drift a step: every right step lands 6.5 cm from the left ankle, on its sole
    # (the soles' inner edges are 3.8 cm from their ankles)
    given_steps = _drifting(0.015)
    before = GaitPlan(np.zeros(2), given_steps, DEFAULT_TIMING, 0.06, INSET_M, close=False)
    assert any("support sole" in p for p in walk_problems(before))
    cleared = clear_footsteps(np.zeros(2), given_steps, 0.06, INSET_M)
    after = GaitPlan(np.zeros(2), cleared, DEFAULT_TIMING, 0.06, INSET_M, close=False)
    assert not [p for p in walk_problems(after) if "support sole" in p]
    support_y = -0.03  # the right foot's ZMP before the first step
    for was, now in zip(given_steps, cleared, strict=True):
        assert now.foot is was.foot and now.x_m == pytest.approx(was.x_m, abs=1e-12)
        assert (now.y_m - was.y_m) * now.foot.outward >= 0  # only outwards …
        # … and the ankles no further apart than NAO's widest step (0.16 m)
        assert abs(now.y_m - support_y) + 2 * INSET_M <= StepLimits().max_separation_m + 1e-9
        support_y = now.y_m


def test_given_footsteps_that_clear_are_kept_as_given() -> None:
    given_steps = _drifting(0.0)
    assert clear_footsteps(np.zeros(2), given_steps, 0.06, INSET_M) == given_steps
