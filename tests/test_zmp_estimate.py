"""The ZMP a physical robot's Eq. 13 sums (common/robot/zmp_estimate.py): the model's ZMP of its
CoM estimate plus the soles' deviation from it, low-passed."""

from __future__ import annotations

import numpy as np
import pytest

from common.control.lipm import CartTableModel
from common.errors import ControlError
from common.robot.zmp_estimate import LeaderZmp, ZmpEstimate

MODEL = CartTableModel(ts_s=0.01, com_height_m=0.26)
TAU_S = 1.0


def state(x: float, ddx: float) -> np.ndarray:
    """A (3, 2) CoM state with x, ẋ = 0, ẍ on the x axis, y at rest at 0."""
    return np.array([[x, 0.0], [0.0, 0.0], [ddx, 0.0]])


def test_the_estimate_is_the_models_zmp_and_the_soles_first_deviation() -> None:
    """The first tick takes the soles' deviation whole: the estimate is the soles' ZMP."""
    estimate = ZmpEstimate(MODEL, TAU_S)
    soles = np.array([0.012, -0.003])
    out = estimate.update(state(0.01, 0.5), soles, np.array([0.001, 0.0]))
    np.testing.assert_allclose(out, soles, atol=1e-12)


def test_a_persistent_bias_comes_through_with_the_filters_time_constant() -> None:
    """A soles' bias b appearing at t = 0 over a still body: b·(1 − (1 − α)^n), α = Ts/(Ts + τ)
    (a first-order low-pass stepped once per tick), so 63 % (1 − e⁻¹, to 1 %) after τ."""
    estimate = ZmpEstimate(MODEL, TAU_S)
    zero = np.zeros(2)
    estimate.update(state(0.0, 0.0), zero, zero)
    bias = np.array([0.008, 0.0])
    n = round(TAU_S / MODEL.ts_s)
    for _ in range(n):
        out = estimate.update(state(0.0, 0.0), bias, zero)
    alpha = MODEL.ts_s / (MODEL.ts_s + TAU_S)
    assert out[0] == pytest.approx(bias[0] * (1 - (1 - alpha) ** n), rel=1e-9)
    assert out[0] == pytest.approx(bias[0] * (1 - np.exp(-1)), rel=0.01)


def test_a_fast_transient_of_the_soles_is_not_summed_but_the_models_motion_is() -> None:
    """A 20 mm spike of the soles lasting 3 ticks moves the estimate by at most 20 mm·3·α
    (the filter's gain on it); the model's own ZMP (x − zc/g·ẍ) moves it at once."""
    estimate = ZmpEstimate(MODEL, TAU_S)
    zero = np.zeros(2)
    estimate.update(state(0.0, 0.0), zero, zero)
    alpha = MODEL.ts_s / (MODEL.ts_s + TAU_S)
    peak = 0.0
    for _ in range(3):
        peak = max(peak, estimate.update(state(0.0, 0.0), np.array([0.02, 0.0]), zero)[0])
    assert peak <= 0.02 * 3 * alpha + 1e-12
    moved = estimate.update(state(0.0, -1.0), zero, zero)[0]  # p = 0 − 0.26/g·(−1)
    assert moved == pytest.approx(0.26 / MODEL.gravity_mps2, abs=0.001)


def test_standing_the_lateral_deviation_comes_through_with_the_standing_filter() -> None:
    """A soles' bias b on both axes of a still body, the robot standing: y follows
    b·(1 − (1 − α_s)^n) with α_s = Ts/(Ts + τ_s), τ_s = 0.1 s (63 % after 0.1 s), x the walking
    filter's α; walking, y takes α too."""
    standing_s = 0.1
    zero, bias = np.zeros(2), np.array([0.005, 0.005])
    for standing in (True, False):
        estimate = ZmpEstimate(MODEL, TAU_S, standing_s)
        estimate.update(state(0.0, 0.0), zero, zero, standing)
        n = round(standing_s / MODEL.ts_s)
        for _ in range(n):
            out = estimate.update(state(0.0, 0.0), bias, zero, standing)
        alpha = MODEL.ts_s / (MODEL.ts_s + TAU_S)
        alpha_y = MODEL.ts_s / (MODEL.ts_s + standing_s) if standing else alpha
        assert out[0] == pytest.approx(0.005 * (1 - (1 - alpha) ** n), rel=1e-9)
        assert out[1] == pytest.approx(0.005 * (1 - (1 - alpha_y) ** n), rel=1e-9)
    assert out[1] < 0.1 * 0.005  # walking: under 10 % after 0.1 s


@pytest.mark.parametrize(
    ("filters", "name"), [((0.0, None), "zmp_bias_filter_s"), ((1.0, 0.0), "standing_y_filter_s")]
)
def test_a_filter_that_is_not_positive_is_refused_by_name(
    filters: tuple[float, float | None], name: str
) -> None:
    with pytest.raises(ControlError, match=name):
        ZmpEstimate(MODEL, *filters)


def test_the_leader_is_estimated_once_per_new_tick_with_its_links_zmp() -> None:
    """A repeated leader tick gives the same value (the filter is not stepped twice); the links'
    ZMP of that tick enters the model's part."""
    links = np.array([[0.0, 0.0], [0.004, 0.0], [0.004, 0.0]])
    leader = LeaderZmp(MODEL, TAU_S, links)
    first = leader.at(1, state(0.0, 0.0), np.array([0.004, 0.0]))
    np.testing.assert_allclose(first, [0.004, 0.0], atol=1e-12)
    again = leader.at(1, state(0.0, 0.0), np.array([0.05, 0.0]))
    np.testing.assert_allclose(again, first)
    later = leader.at(2, state(0.0, 0.0), np.array([0.014, 0.0]))  # 10 mm off the model
    alpha = MODEL.ts_s / (MODEL.ts_s + TAU_S)
    assert later[0] == pytest.approx(0.004 + alpha * 0.010, rel=1e-9)


def test_the_leader_is_estimated_standing_where_its_plan_stands() -> None:
    """The leader's stand table (rows from `first_tick`): a row marked standing, and any
    tick beyond the table (the plan's final stand), takes the standing filter in y."""
    standing_s = 0.1
    alpha = MODEL.ts_s / (MODEL.ts_s + TAU_S)
    alpha_s = MODEL.ts_s / (MODEL.ts_s + standing_s)
    table = np.array([False, False, True])
    for tick, expected in ((11, alpha), (12, alpha_s), (20, alpha_s)):
        leader = LeaderZmp(
            MODEL, TAU_S, None, first_tick=10, standing=table, standing_y_filter_s=standing_s
        )
        leader.at(10, state(0.0, 0.0), np.zeros(2))
        out = leader.at(tick, state(0.0, 0.0), np.array([0.0, 0.01]))
        assert out[1] == pytest.approx(expected * 0.01, rel=1e-9), tick
