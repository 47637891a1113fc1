"""Leader controller (Eq. 13): steady-state error with and without the cumulative-error term."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from common.control.controller import LawOptions
from common.control.formation import Pose2, tracking_cost
from common.control.gains import (
    ControllerKind,
    PreviewGains,
    PreviewWeights,
    gains_for,
    improved_gains,
    preview_steps,
)
from common.control.leader import LeaderController, after_stop_tracker
from common.control.lipm import CartTableModel, rest_state
from common.control.preview import (
    LoopMode,
    Measurement,
    PreviewLaw,
    PreviewSums,
    ReferenceTrack,
)
from common.errors import ControlError
from common.plant import LipmPlant
from common.scenario.schema import BodySettings, WorldSettings

DURATION_S = 10.0
STEADY_LAST_S = 2.0
MISMATCH = BodySettings(com_height_m=0.29, zmp_offset_m=(0.006, -0.004))  # model: 0.26 m


def _run(
    model: CartTableModel,
    gains: PreviewGains,
    reference: np.ndarray,
    mode: LoopMode,
    body: BodySettings,
) -> np.ndarray:
    """Measured-ZMP error (n, 2) of the leader controller on a cart-table plant."""
    n = round(DURATION_S / model.ts_s)
    track = ReferenceTrack(reference, gains.preview_steps)
    start = rest_state(reference[0])
    controller = LeaderController(model, gains, track, mode, start)
    plant = LipmPlant(model, Pose2(0, 0, 0), body, WorldSettings(), start)
    errors = np.empty((n, 2))
    for k in range(n):
        measured = plant.measure()
        out = controller.step(k, measured)
        errors[k] = measured.zmp_m - out.reference_m
        plant.apply(out.jerk, k * model.ts_s, (k + 1) * model.ts_s)
    return errors


def _reference(model: CartTableModel, preview: int, shape: str) -> np.ndarray:
    t = np.arange(round(DURATION_S / model.ts_s) + preview + 1) * model.ts_s
    if shape == "constant":
        return np.tile([0.05, -0.02], (t.size, 1))
    velocity = np.array([0.10, 0.05])  # m/s: a NAO walking speed
    return np.outer(t, velocity)


def _steady(errors: np.ndarray, ts: float) -> np.ndarray:
    return np.abs(errors[-round(STEADY_LAST_S / ts) :]).max(axis=0)


@pytest.mark.parametrize("shape", ["constant", "ramp"])
def test_cumulative_error_removes_steady_state_error_under_mismatch(
    nao_model: CartTableModel, weights: PreviewWeights, shape: str
) -> None:
    """CoM height 0.29 m vs 0.26 m and a (6, −4) mm ZMP bias: improved < 1e-6 m, baseline ≈ bias.

    The ramp needs a 2 s preview: the truncated tail of Gp leaves e_ss ≈ v·Ts·|ΣGp + Gx[0]|/Gi,
    about 2e-6 m at 1.6 s and 2e-7 m at 2 s for 0.1 m/s.
    """
    n_preview = preview_steps(2.0, nao_model.ts_s)
    reference = _reference(nao_model, n_preview, shape)
    improved = gains_for(ControllerKind.IMPROVED, nao_model, weights, n_preview)
    baseline = gains_for(ControllerKind.BASELINE, nao_model, weights, n_preview)
    improved_error = _steady(_run(nao_model, improved, reference, LoopMode.CLOSED, MISMATCH), 0.01)
    baseline_error = _steady(_run(nao_model, baseline, reference, LoopMode.CLOSED, MISMATCH), 0.01)
    assert (improved_error < 1e-6).all(), improved_error
    # the baseline keeps the bias: it never sees its own ZMP error
    np.testing.assert_allclose(baseline_error, [0.006, 0.004], rtol=0.05)


def _improved_setup(
    model: CartTableModel, weights: PreviewWeights, shape: str
) -> tuple[PreviewGains, np.ndarray]:
    """Improved gains with a 1.6 s preview and a reference of that shape."""
    gains = improved_gains(model, weights, preview_steps(1.6, model.ts_s))
    return gains, _reference(model, gains.preview_steps, shape)


def test_nominal_open_loop_tracks_the_model_zmp(
    nao_model: CartTableModel, weights: PreviewWeights
) -> None:
    """Without mismatch, open loop and closed loop are the same run (to 1e-12 m)."""
    gains, reference = _improved_setup(nao_model, weights, "ramp")
    nominal = BodySettings()
    open_loop = _run(nao_model, gains, reference, LoopMode.OPEN, nominal)
    closed_loop = _run(nao_model, gains, reference, LoopMode.CLOSED, nominal)
    np.testing.assert_allclose(open_loop, closed_loop, atol=1e-12)


def test_open_loop_cannot_see_the_mismatch(
    nao_model: CartTableModel, weights: PreviewWeights
) -> None:
    """In open loop the integral acts on the model ZMP, so the plant's bias stays (±5 %)."""
    gains, reference = _improved_setup(nao_model, weights, "constant")
    errors = _run(nao_model, gains, reference, LoopMode.OPEN, MISMATCH)
    np.testing.assert_allclose(_steady(errors, 0.01), [0.006, 0.004], rtol=0.05)


def test_optimal_gains_minimise_the_cost_of_eq12(
    nao_model: CartTableModel, weights: PreviewWeights
) -> None:
    """Perturbing Gx or Gi by ±5 % raises the realised cost J of Eq. 12 on a step reference."""
    n_preview = preview_steps(1.6, nao_model.ts_s)
    n = 600
    reference = np.zeros((n + n_preview + 1, 2))
    reference[100:] = [0.05, 0.03]
    optimal = improved_gains(nao_model, weights, n_preview)

    def cost(gains: PreviewGains) -> float:
        track = ReferenceTrack(reference, n_preview)
        controller = LeaderController(nao_model, gains, track, LoopMode.OPEN, np.zeros((3, 2)))
        outs = [controller.step(k) for k in range(n)]
        return tracking_cost(
            np.array([o.error_m for o in outs]),
            np.array([o.state for o in outs]),
            np.array([o.jerk for o in outs]),
            weights,
        )

    best = cost(optimal)
    for scale in (0.95, 1.05):
        for field in ("gi", "gx"):
            changed = PreviewGains(
                optimal.kind,
                optimal.gi * (scale if field == "gi" else 1.0),
                optimal.gx * (scale if field == "gx" else 1.0),
                optimal.gp,
                optimal.riccati,
            )
            assert cost(changed) > best


def test_closed_loop_without_a_measurement_is_an_error(
    nao_model: CartTableModel, weights: PreviewWeights
) -> None:
    gains = improved_gains(nao_model, weights, 10)
    controller = LeaderController(
        nao_model, gains, ReferenceTrack(np.zeros((5, 2)), 10), LoopMode.CLOSED, np.zeros((3, 2))
    )
    with pytest.raises(ControlError, match="needs a measurement"):
        controller.step(0)


def test_reference_track_holds_its_last_sample(nao_model: CartTableModel) -> None:
    """Beyond the end the preview window repeats the final reference value."""
    track = ReferenceTrack(np.array([[0.0, 0.0], [0.1, 0.2], [0.3, 0.4]]), 4)
    np.testing.assert_array_equal(track.window(0), [[0.1, 0.2], [0.3, 0.4], [0.3, 0.4], [0.3, 0.4]])
    np.testing.assert_array_equal(track.at(99), [0.3, 0.4])
    with pytest.raises(ControlError, match="shape"):
        ReferenceTrack(np.zeros((3, 3)), 4)


def test_the_law_is_eq13_with_its_running_sum(nao_model: CartTableModel) -> None:
    """PreviewLaw.step over three ticks of random states, errors and windows equals Eq. 13 as
    printed, u(k) = −Gi·Σ_{i≤k} e(i) − Gx·X(k) − Σ_j Gp(j)·p_ref(k+j), per axis, with the
    sum kept between ticks (to 1e-9 of a jerk ≈ 10–10³ m/s³)."""
    rng = np.random.default_rng(13)
    gains = improved_gains(nao_model, PreviewWeights(), 20)
    law = PreviewLaw(gains)
    total = np.zeros(2)
    for _ in range(3):
        state, error = rng.normal(0, 0.05, (3, 2)), rng.normal(0, 0.01, 2)
        window = rng.normal(0, 0.05, (20, 2))
        total = total + error
        expected = [
            -gains.gi * total[axis]
            - sum(gains.gx[i] * state[i, axis] for i in range(3))
            - sum(gains.gp[j] * window[j, axis] for j in range(20))
            for axis in range(2)
        ]
        np.testing.assert_allclose(law.step(state, error, window), expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(law.error_sum, total, rtol=0, atol=1e-15)


def test_preview_sums_are_eq13s_preview_term_at_every_tick() -> None:
    """PreviewSums.at(k) = Σ_{j=1..N} Gp(j)·(p_ref(k+j) − p_links(k+j)), summed here term by
    term from the track's definition (held at its first and last sample, starting at tick 5)
    and the links' table (from tick 0, zero past its end), before, across and past both ends,
    and again after the track's tail is replaced (to 1e-12 of terms ≈ 0.1)."""
    rng = np.random.default_rng(16)
    steps, first = 7, 5
    samples, links = rng.normal(0, 0.05, (20, 2)), rng.normal(0, 0.01, (30, 2))
    gp = rng.normal(0, 1.0, steps)
    track = ReferenceTrack(samples, steps, first_tick=first)
    sums = PreviewSums(gp, track, links)

    def expected(k: int, rows: np.ndarray) -> np.ndarray:
        total = np.zeros(2)
        for j in range(1, steps + 1):
            ref = rows[min(max(k + j - first, 0), len(rows) - 1)]
            off = links[k + j] if k + j < len(links) else np.zeros(2)
            total += gp[j - 1] * (ref - off)
        return total

    for k in range(first, 60):
        np.testing.assert_allclose(sums.at(k), expected(k, samples), rtol=0, atol=1e-12)
    tail = rng.normal(0, 0.05, (4, 2))
    track.replace_from(first + 10, tail)
    replaced = np.vstack([samples[:10], tail])
    for k in range(first, 60):
        np.testing.assert_allclose(sums.at(k), expected(k, replaced), rtol=0, atol=1e-12)
    with pytest.raises(ControlError, match="before the reference starts"):
        sums.at(first - 1)


def _lateral_bias_errors(
    model: CartTableModel, weights: PreviewWeights, standing: bool
) -> np.ndarray:
    """ZMP errors (n, 2) of Eq. 13 holding a still reference over a body whose ZMP sits (4, 4)
    mm off its model, the law summing all of x and 0.1 of y walking, all of y standing."""
    gains = improved_gains(model, weights, preview_steps(1.6, model.ts_s))
    n = round(3.0 / model.ts_s)
    track = ReferenceTrack(np.zeros((n + gains.preview_steps + 1, 2)), gains.preview_steps)
    options = LawOptions((1.0, 0.1), standing_share=(1.0, 1.0))
    start = rest_state(np.zeros(2))
    controller = LeaderController(model, gains, track, LoopMode.CLOSED, start, options)
    plant = LipmPlant(
        model, Pose2(0, 0, 0), BodySettings(zmp_offset_m=(0.004, 0.004)), WorldSettings(), start
    )
    errors = np.empty((n, 2))
    for k in range(n):
        measured = dataclasses.replace(plant.measure(), standing=standing)
        out = controller.step(k, measured)
        errors[k] = measured.zmp_m - out.reference_m
        plant.apply(out.jerk, k * model.ts_s, (k + 1) * model.ts_s)
    return errors


def test_standing_the_sum_takes_the_standing_share_of_y(
    nao_model: CartTableModel, weights: PreviewWeights
) -> None:
    """The two axes of the cart-table are the same system: with the same bias on both, the y
    error equals the x error tick by tick (1e-12 m) when y's standing share is x's (1), and
    not when the robot walks (0.1 of y): 3 s after the bias appears y still holds > 30 % of
    it, x < 1 %."""
    standing = _lateral_bias_errors(nao_model, weights, standing=True)
    np.testing.assert_allclose(standing[:, 1], standing[:, 0], atol=1e-12)
    walking = _lateral_bias_errors(nao_model, weights, standing=False)
    assert abs(walking[-1, 0]) < 0.01 * 0.004 < 0.3 * 0.004 < abs(walking[-1, 1])


def test_a_stopped_follower_keeps_its_shares(
    nao_model: CartTableModel, weights: PreviewWeights
) -> None:
    """after_stop_tracker's replacement of a follower's controller sums as it did, walking and
    standing (its law's sum carried on)."""
    from common.control.controller import PreviewController

    gains = improved_gains(nao_model, weights, 10)
    options = LawOptions((1.0, 0.1), standing_share=(1.0, 0.7))
    follower = PreviewController(
        nao_model,
        gains,
        ReferenceTrack(np.zeros((5, 2)), 10),
        LoopMode.CLOSED,
        np.zeros((3, 2)),
        options,
    )
    replacement = after_stop_tracker(follower, nao_model, np.zeros((20, 2)), 3, np.zeros((3, 2)))
    assert replacement.law is follower.law
    measured = Measurement(np.zeros((3, 2)), np.array([0.002, 0.002]), standing=True)
    out = replacement.control(3, measured, None)
    np.testing.assert_allclose(out.error_m, [0.002, 0.7 * 0.002], atol=1e-15)
