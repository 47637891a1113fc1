"""NAO's step limits: each limit named, clipping into them, sole gaps on the ground and
through a swing, and a whole walk checked."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.control.gait import Foot, Footstep, GaitPlan
from common.control.step_limits import (
    Step,
    StepLimits,
    clip_step,
    soles_gap_m,
    step_problems,
    swing_clears,
    swing_gap_m,
    walk_problems,
)
from common.errors import ControlError
from tests.conftest import DEFAULT_TIMING

STANCE_M, INSET_M = 0.07, 0.01
"""A stance whose ankles stand 0.09 m apart, just over NAO's 0.088 m minimum separation."""


def test_step_limits_are_checked() -> None:
    """A minimum separation at which parallel soles (0.076 m) touch, a negative reach, or an
    inward turn beyond the outward one are refused."""
    with pytest.raises(ControlError, match="min_separation_m"):
        StepLimits(min_separation_m=0.07)
    with pytest.raises(ControlError, match="forward_m"):
        StepLimits(backward_m=0.0)
    with pytest.raises(ControlError, match="turn_in_rad"):
        StepLimits(turn_in_rad=0.6)


def test_inward_turn_limit_grows_with_separation() -> None:
    """0.1 rad at 0.088 m, 0.3 rad at 0.124 m, 0.5 rad at 0.16 m and beyond (1e-12)."""
    limits = StepLimits()
    assert limits.turn_in_limit_rad(0.088) == pytest.approx(0.1, abs=1e-12)
    assert limits.turn_in_limit_rad(0.124) == pytest.approx(0.3, abs=1e-12)
    assert limits.turn_in_limit_rad(0.2) == pytest.approx(0.5, abs=1e-12)


def test_a_toe_turned_in_by_the_minimum_inner_turn_clears_the_other_sole() -> None:
    """Ankles 0.088 m apart, the left toe turned in 0.1 rad: its inner toe corner is
    0.088 − 0.038 − (0.038·cos 0.1 + 0.11·sin 0.1) = 1.2 mm clear of the right sole (1e-6);
    turned out 0.5 rad its heel hits the right sole."""
    gap = soles_gap_m(Foot.LEFT, Step(0.0, 0.088, -0.1))
    assert gap == pytest.approx(0.05 - 0.038 * math.cos(0.1) - 0.11 * math.sin(0.1), abs=1e-6)
    assert soles_gap_m(Foot.LEFT, Step(0.0, 0.088, 0.5)) < 0


@pytest.mark.parametrize(
    ("step", "problem"),
    [
        (Step(0.09, 0.088, 0.0), "x +0.0900 m outside"),
        (Step(-0.05, 0.088, 0.0), "x -0.0500 m outside"),
        (Step(0.0, 0.08, 0.0), "separation +0.0800 m outside"),
        (Step(0.0, 0.17, 0.0), "separation +0.1700 m outside"),
        (Step(0.06, 0.14, 0.0), "outside the step ellipse"),
        (Step(0.0, 0.14, 0.6), "turn out 0.6000 rad > 0.5 rad"),
        (Step(0.0, 0.1, -0.2), "turn in 0.2000 rad > 0.1667 rad"),
        (Step(0.0, 0.088, 0.5), "the soles -"),
    ],
)
def test_step_problems_name_each_limit(step: Step, problem: str) -> None:
    """Each of these steps (of either foot: outward positive) breaks the limit named first; a
    step past the x or y range is past the ellipse too."""
    for foot in Foot:
        problems = step_problems(foot, step, StepLimits())
        assert problems and problems[0].startswith(problem), problems


steps = st.builds(Step, st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-math.pi, math.pi))


@settings(max_examples=200, deadline=None)
@given(foot=st.sampled_from(Foot), step=steps)
def test_clipped_steps_are_within_the_limits(foot: Foot, step: Step) -> None:
    """Any wanted step clips to one within every limit; one already within stays as it is."""
    clipped = clip_step(foot, step, StepLimits())
    assert step_problems(foot, clipped, StepLimits()) == []
    assert clip_step(foot, clipped, StepLimits()) == clipped


def test_walk_problems_name_the_bad_steps() -> None:
    """A 0.12 m stride and a foot landing across the other are flagged by step number."""
    bad = [Footstep(Foot.LEFT, 0.12, 0.035), Footstep(Foot.RIGHT, 0.12, 0.04)]
    gait = GaitPlan(np.zeros(2), bad, DEFAULT_TIMING, STANCE_M, INSET_M)
    problems = walk_problems(gait)
    assert problems[0].startswith("step 0 (left): x +0.1200 m outside")
    assert any(p.startswith("step 1 (right): separation") for p in problems)


def test_a_swing_over_the_support_toe_is_caught() -> None:
    """From behind and inside (−0.12, 0.065 m, turned out 0.3 rad) to ahead and toed in
    (0.08, 0.088 m, −0.1 rad), both > 8 mm clear on the ground, the left sole sweeps over the
    right sole's toe; a straight swing 0.09 m wide stays 0.09 − 0.076 m apart (1e-12)."""
    limits = StepLimits()
    lift_off, step = Step(-0.12, 0.065, 0.3), Step(0.08, 0.088, -0.1)
    assert soles_gap_m(Foot.LEFT, lift_off) > 0.008 and soles_gap_m(Foot.LEFT, step) > 0.008
    assert swing_gap_m(Foot.LEFT, lift_off, step, limits) < 0
    assert not swing_clears(Foot.LEFT, lift_off, step, limits)
    straight = (Step(-0.08, 0.09, 0.0), Step(0.08, 0.09, 0.0))
    assert swing_gap_m(Foot.RIGHT, *straight, limits) == pytest.approx(0.014, abs=1e-12)
    assert swing_clears(Foot.RIGHT, *straight, limits)


swings = st.tuples(st.floats(-0.15, 0.1), st.floats(0.04, 0.17), st.floats(-0.6, 0.6)).map(
    lambda v: Step(*v)
)


@settings(max_examples=150, deadline=None)
@given(foot=st.sampled_from(Foot), lift_off=swings, step=swings)
def test_a_swing_that_clears_when_sampled_clears_in_between(
    foot: Foot, lift_off: Step, step: Step
) -> None:
    """swing_clears agrees with swing_gap_m > 1 mm, and when it holds, ten times finer
    sampling finds the soles apart all along (> 0)."""
    limits = StepLimits()
    clears = swing_clears(foot, lift_off, step, limits)
    assert clears == (swing_gap_m(foot, lift_off, step, limits) > limits.sole_clearance_m)
    if clears:
        finer = StepLimits(sole_clearance_m=limits.sole_clearance_m / 10)
        assert swing_gap_m(foot, lift_off, step, finer) > 0
