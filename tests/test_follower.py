"""Follower controller (Eq. 22) and the offline pair it forms with the leader."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.control.controller import LeaderSample
from common.control.formation import FormationMatrix, Pose2
from common.control.gains import ControllerKind, PreviewWeights, improved_gains
from common.control.lipm import CartTableModel, rest_state
from common.control.preview import LoopMode, ReferenceTrack
from common.errors import ControlError
from common.scenario import Scenario
from common.scenario.schema import BodySettings, WorldSettings
from deploy.offline import run_offline
from follower.controller import FollowerController

FACING = Pose2(1.0, 0.0, math.pi)


def _follower(
    model: CartTableModel, plan: np.ndarray, reference_s: float = 0.0, lateral_s: float = 0.0
) -> FollowerController:
    gains = improved_gains(model, PreviewWeights(), 50)
    return FollowerController(
        model,
        gains,
        ReferenceTrack(plan, 50),
        FACING,
        FormationMatrix(1.0, 0.0),
        LoopMode.OPEN,
        rest_state(np.zeros(2)),
        reference_filter_s=reference_s,
        lateral_filter_s=lateral_s,
    )


def test_reference_is_the_leaders_actual_zmp_carried_by_the_plan(nao_model: CartTableModel) -> None:
    """A sample from tick k_s is moved along the shared plan to tick k, then through Eq. 17."""
    plan = np.outer(np.arange(100) * 0.01, [0.1, 0.0])  # the plan walks at 0.1 m/s
    follower = _follower(nao_model, plan)
    sample = LeaderSample(tick=20, zmp_m=plan[20] + np.array([0.004, -0.002]))
    ref = follower.reference_now(30, sample)
    np.testing.assert_allclose(ref, -(plan[30] + [0.004, -0.002]), atol=1e-15)


def test_a_newer_sample_is_carried_back_along_the_plan(nao_model: CartTableModel) -> None:
    """A sensing lag can make the leader's sample newer than the tick being corrected."""
    plan = np.outer(np.arange(100) * 0.01, [0.1, 0.0])
    follower = _follower(nao_model, plan)
    ref = follower.reference_now(3, LeaderSample(4, plan[4] + np.array([0.002, 0.0])))
    np.testing.assert_allclose(ref, -(plan[3] + [0.002, 0.0]), atol=1e-15)


def test_the_preview_looks_ahead_on_the_plan_moved_by_the_deviation(
    nao_model: CartTableModel,
) -> None:
    """Eq. 22's jerk −(Gi·Σe + Gx·X + Σ_j Gp(j)·p_ref(k+j)) with the preview window Eq. 17 of
    the leader's plan ahead plus its deviation (the first sample: the filter starts at it),
    p_ref(k+j) = −(plan(k+j) + d) facing the leader, summed here window by window (open loop
    from rest: X = 0; to 1e-9 of a jerk ≈ 10² m/s³)."""
    plan = np.outer(np.arange(100) * 0.01, [0.1, 0.02])
    follower = _follower(nao_model, plan)
    deviation = np.array([0.004, -0.002])
    out = follower.step(30, LeaderSample(20, plan[20] + deviation))
    gains = follower.law.gains
    window = -(plan[31 : 31 + gains.preview_steps] + deviation)
    expected = -(gains.gi * out.error_m + gains.gp @ window)
    np.testing.assert_allclose(out.jerk, expected, rtol=0, atol=1e-9)
    assert np.all(np.abs(expected) > 1.0)  # the preview's term is what the jerk is made of


def test_lateral_deviation_is_filtered_on_its_own_time_constant(nao_model: CartTableModel) -> None:
    """Reference filters 0.3 s and 3 s (lateral): a step in the leader's deviation reaches the
    reference as the discrete first-order response d·(1 − (1 − α)^n), α = Ts/(τ + Ts), per
    axis (exact to 1e-12), after n = 30 new leader ticks: x with τ = 0.3 s, y with τ = 3 s."""
    plan = np.outer(np.arange(200) * 0.01, [0.1, 0.0])
    follower = _follower(nao_model, plan, 0.3, 3.0)
    step = np.array([0.004, 0.004])
    follower.reference_now(0, LeaderSample(0, plan[0]))
    for k in range(1, 31):
        ref = follower.reference_now(k, LeaderSample(k, plan[k] + step))
    ts = nao_model.ts_s
    expected = step * (1 - (1 - ts / (np.array([0.3, 3.0]) + ts)) ** 30)
    np.testing.assert_allclose(-ref - plan[30], expected, atol=1e-12)
    assert expected[1] < 0.2 * expected[0]  # the sway's deviation hardly reaches y
    with pytest.raises(ControlError, match="≥ 0 s"):
        _follower(nao_model, plan, 0.3, -1.0)


def test_nominal_pair_moves_almost_as_one_body(paper: Scenario) -> None:
    """No mismatch: pair displacement error < 0.2 mm, velocity < 2 mm/s.

    What is left is the follower following the leader's own transient tracking error
    (a few mm at each leg exchange) through the lagged deviation filter.
    """
    nominal = paper.with_settings(world=WorldSettings())
    for kind in ControllerKind:
        pair = run_offline(nominal, kind).pair(nominal)
        assert np.abs(pair.displacement_m).max() < 2e-4
        assert np.abs(pair.velocity_mps).max() < 2e-3


def test_follower_follows_a_leader_bias_that_the_plan_does_not_know(paper: Scenario) -> None:
    """An unmodelled 5 mm offset on the leader only: the follower's ZMP ends on the leader's
    actual ZMP (steady error < 0.1 mm). The formation is one of ZMPs (Eq. 20), so the CoMs end
    apart by the offset the leader's CoM had to take: +5 mm (± 0.5 mm) in x."""
    biased = paper.with_settings(
        world=WorldSettings(leader=BodySettings(zmp_offset_m=(0.005, 0.0)))
    )
    run = run_offline(biased, ControllerKind.IMPROVED)
    assert (run.follower_errors().steady_max_m < 1e-4).all()
    final = run.pair(biased).displacement_m[-1]
    assert final[0] == pytest.approx(0.005, abs=5e-4)
    assert abs(final[1]) < 5e-4
