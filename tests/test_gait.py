"""Gait generator: phases, ZMP reference and swing-foot trajectories."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from common.control.formation import Pose2
from common.control.gait import (
    SWING_APEX_FRACTION,
    SWING_TRAVEL_FRACTION,
    Foot,
    Footstep,
    GaitPlan,
    PhaseKind,
    minimum_jerk,
    swing_height_profile,
)
from common.errors import ControlError
from common.scenario import Scenario
from tests.conftest import DEFAULT_TIMING

from .conftest import PAPER_FOOTSTEPS


def test_paper_walk_adds_the_closing_step_and_support_transfers(paper: Scenario) -> None:
    """6 paper steps + 1 closing step; stand, 7 × (double, single), final double, stand."""
    gait = paper.leader_gait
    assert len(gait.footsteps) == 7
    closing = gait.footsteps[-1]
    assert closing.foot is Foot.LEFT and (closing.x_m, closing.y_m) == pytest.approx((0.48, 0.03))
    kinds = [p.kind for p in gait.phases]
    expected = (
        [PhaseKind.STAND]
        + [PhaseKind.DOUBLE, PhaseKind.SINGLE] * 7
        + [PhaseKind.DOUBLE, PhaseKind.STAND]
    )
    assert kinds == expected
    timing = gait.timing
    total = timing.initial_stand_s + 7 * timing.step_s + timing.double_s + timing.final_stand_s
    assert gait.duration_s == pytest.approx(total)


def test_zmp_reference_visits_each_support_point_and_is_continuous(paper: Scenario) -> None:
    """During single support the ZMP sits on the support foot's point; no jumps larger than
    one tick of the fastest double-support transfer."""
    gait = paper.leader_gait
    times = gait.sample_times(0.01)
    ref = gait.zmp_reference(times)
    np.testing.assert_allclose(ref[0], [0.0, 0.0])
    np.testing.assert_allclose(ref[-1], [0.48, 0.0], atol=1e-12)
    singles = [p for p in gait.phases if p.kind is PhaseKind.SINGLE]
    support_points = [np.array([0.0, -0.03])] + [np.array(p) for p in PAPER_FOOTSTEPS]
    for phase, point in zip(singles, support_points, strict=True):
        middle = gait.zmp_reference(np.array([(phase.t0_s + phase.t1_s) / 2]))[0]
        np.testing.assert_allclose(middle, point, atol=1e-12)
    max_step = max(np.linalg.norm(p.zmp_to - p.zmp_from) for p in gait.phases)
    jumps = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    assert jumps.max() <= max_step * 0.01 / gait.timing.double_s + 1e-12


def test_swing_foot_lifts_and_lands_on_target(paper: Scenario) -> None:
    """Ankles: stance foot still, swing apex = swing height at 40 % of single support, landing
    exactly at the target."""
    gait = paper.leader_gait
    first = next(p for p in gait.phases if p.kind is PhaseKind.SINGLE)
    assert first.swing is Foot.LEFT and first.support is Foot.RIGHT
    apex = gait.feet_at(first.t0_s + SWING_APEX_FRACTION * (first.t1_s - first.t0_s))
    assert apex[Foot.LEFT][2] == pytest.approx(gait.timing.swing_height_m)
    mid = gait.feet_at((first.t0_s + first.t1_s) / 2)
    inset = gait.zmp_inset_m
    np.testing.assert_allclose(mid[Foot.RIGHT], [0.0, -0.03 - inset, 0.0])  # ZMP point + inset
    landed = gait.feet_at(first.t1_s)
    np.testing.assert_allclose(landed[Foot.LEFT], [0.08, 0.03 + inset, 0.0], atol=1e-12)
    heights = [gait.feet_at(t)[f][2] for t in np.linspace(0, gait.duration_s, 400) for f in Foot]
    assert min(heights) >= 0.0


def test_swing_height_profile_peaks_once_at_its_apex_and_rises_faster_than_it_lands() -> None:
    """h(τ) = τ²(1 − τ)³ normalised: 1 at τ = 0.4 and below it elsewhere (2001 samples), zero
    slope at both ends (finite difference over 1e-8, < 1e-6), and 5 % of the swing from
    either end (0.05²·0.95³)/(0.95²·0.05³) = 19 times higher after lift-off than before
    landing."""
    taus = np.linspace(0.0, 1.0, 2001)
    heights = np.array([swing_height_profile(t) for t in taus])
    assert heights.max() == pytest.approx(1.0)
    assert taus[heights.argmax()] == pytest.approx(SWING_APEX_FRACTION)
    assert swing_height_profile(0.0) == 0.0 and swing_height_profile(1.0) == 0.0
    h = 1e-8
    assert swing_height_profile(h) / h < 1e-6 and swing_height_profile(1 - h) / h < 1e-6
    ratio = swing_height_profile(0.05) / swing_height_profile(0.95)
    assert ratio == pytest.approx(0.95 / 0.05, rel=1e-12)


def test_minimum_jerk_profile_endpoints() -> None:
    """s(0) = 0, s(1) = 1, s(½) = ½, zero slope at both ends (finite difference, 1e-6)."""
    assert minimum_jerk(0.0) == 0.0 and minimum_jerk(1.0) == 1.0
    assert minimum_jerk(0.5) == pytest.approx(0.5)
    h = 1e-6
    assert abs((minimum_jerk(h) - minimum_jerk(0.0)) / h) < 1e-6
    assert abs((minimum_jerk(1.0) - minimum_jerk(1.0 - h)) / h) < 1e-6


def test_follower_walk_is_the_mirror_image_with_feet_swapped(paper: Scenario) -> None:
    """Facing the leader, the follower steps right when the leader steps left, backwards."""
    leader, follower = paper.leader_gait, paper.follower_gait
    assert len(follower.footsteps) == len(leader.footsteps)
    for mine, theirs in zip(follower.footsteps, leader.footsteps, strict=True):
        assert mine.foot is theirs.foot.other
        np.testing.assert_allclose(mine.point, -theirs.point, atol=1e-12)
    times = leader.sample_times(0.01)
    np.testing.assert_allclose(
        follower.zmp_reference(times), -leader.zmp_reference(times), atol=1e-12
    )


def test_transformed_walk_for_a_side_by_side_partner() -> None:
    """A partner 1 m to the left facing the same way walks the same steps, shifted."""
    steps = [Footstep(Foot.LEFT, 0.08, 0.03), Footstep(Foot.RIGHT, 0.16, -0.03)]
    gait = GaitPlan(np.zeros(2), steps, DEFAULT_TIMING, 0.06)
    partner = gait.transformed(Pose2(0.0, 1.0, 0.0), np.array([0.0, 1.0]))
    assert [s.foot for s in partner.footsteps] == [Foot.LEFT, Foot.RIGHT, Foot.LEFT]
    np.testing.assert_allclose(partner.footsteps[0].point, [0.08, 0.03], atol=1e-12)


def test_bad_timing_is_refused() -> None:
    with pytest.raises(ControlError, match="double-support ratio"):
        replace(DEFAULT_TIMING, double_support_ratio=1.0)
    with pytest.raises(ControlError, match="stance width"):
        GaitPlan(np.zeros(2), [], DEFAULT_TIMING, 0.0)


def test_standing_only_plan() -> None:
    """No footsteps: one stand phase each side, the ZMP never moves."""
    gait = GaitPlan(
        np.array([0.0, 0.0]),
        [],
        replace(DEFAULT_TIMING, initial_stand_s=1.0, final_stand_s=1.0),
        0.06,
    )
    ref = gait.zmp_reference(gait.sample_times(0.01))
    assert np.abs(ref).max() == 0.0
    assert math.isclose(gait.duration_s, 2.0)


def test_swing_travel_is_the_share_the_swing_foot_has_gone(paper: Scenario) -> None:
    """0 at lift-off, 1 from SWING_TRAVEL_FRACTION of single support on and in double support;
    in between the swing foot's (x, y) is from + travel·(to − from) (1e-12)."""
    gait = paper.leader_gait
    first = next(p for p in gait.phases if p.kind is PhaseKind.SINGLE)
    assert first.swing_from is not None and first.swing_to is not None and first.swing
    span = first.t1_s - first.t0_s
    assert gait.swing_travel(first.t0_s) == 0.0
    assert gait.swing_travel(first.t0_s + SWING_TRAVEL_FRACTION * span) == 1.0
    assert gait.swing_travel(first.t1_s) == 1.0 and gait.swing_travel(0.0) == 1.0
    t = first.t0_s + 0.3 * span
    travel = gait.swing_travel(t)
    assert 0.0 < travel < 1.0
    expected = first.swing_from + travel * (first.swing_to - first.swing_from)
    np.testing.assert_allclose(gait.feet_at(t)[first.swing][:2], expected, atol=1e-12)
