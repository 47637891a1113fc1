"""Preview gains: DARE residual, stability, weight scaling, and a brute-force batch optimum."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg

from common.control.gains import (
    ControllerKind,
    PreviewGains,
    PreviewWeights,
    augmented_system,
    baseline_gains,
    gains_for,
    improved_gains,
    preview_steps,
)
from common.control.lipm import CartTableModel
from common.control.riccati import solve_dare
from common.errors import ControlError

CASES = [
    (0.01, 0.26, PreviewWeights(1.0, 0.0, 1e-6)),
    (0.005, 0.26, PreviewWeights(1.0, 0.0, 1e-6)),
    (0.01, 0.80, PreviewWeights(1.0, 0.0, 1e-6)),  # Kajita's HRP-2 height
    (0.01, 0.26, PreviewWeights(10.0, 0.5, 1e-4)),
]


@pytest.mark.parametrize("kind", list(ControllerKind))
@pytest.mark.parametrize(("ts", "zc", "weights"), CASES)
def test_riccati_solution_satisfies_the_dare(
    kind: ControllerKind, ts: float, zc: float, weights: PreviewWeights
) -> None:
    """‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖ / ‖P‖ < 1e-9, and the closed loop is stable."""
    gains = gains_for(kind, CartTableModel(ts, zc), weights, 100)
    assert gains.riccati.relative_residual() < 1e-9
    radius = max(abs(np.linalg.eigvals(gains.riccati.closed_loop())))
    assert radius < 1.0


@pytest.mark.parametrize(("ts", "zc", "weights"), CASES)
def test_the_doubling_solver_equals_scipys_qz_solver(
    ts: float, zc: float, weights: PreviewWeights
) -> None:
    """common/control/riccati.py's doubling P equals scipy.linalg.solve_discrete_are's (a
    generalised-eigenvector method: independent) to 1e-11 relative, both controllers' DAREs."""
    scipy_linalg = pytest.importorskip("scipy.linalg")
    model = CartTableModel(ts, zc)
    for kind in ControllerKind:
        problem = gains_for(kind, model, weights, 10).riccati
        reference = scipy_linalg.solve_discrete_are(problem.A, problem.B, problem.Q, problem.R)
        assert np.abs(problem.P - reference).max() <= 1e-11 * np.abs(reference).max()


def test_a_dare_without_a_stabilising_solution_is_refused() -> None:
    """An unstable mode the input cannot reach (A = 2, B = 0) has no stabilising P."""
    with pytest.raises(ControlError, match="no stabilising solution"):
        solve_dare(np.array([[2.0]]), np.array([[0.0]]), np.eye(1), np.eye(1))


@pytest.mark.parametrize("kind", list(ControllerKind))
@pytest.mark.parametrize("factor", [1e-3, 7.0, 1e4])
def test_scaling_all_weights_leaves_gains_unchanged(
    kind: ControllerKind, factor: float, nao_model: CartTableModel
) -> None:
    """Scaling Qe, Qx and R by one factor scales J, not its minimiser (relative 1e-7)."""
    weights = PreviewWeights(1.0, 0.1, 1e-6)
    a = gains_for(kind, nao_model, weights, 160)
    b = gains_for(kind, nao_model, weights.scaled(factor), 160)
    assert b.gi == pytest.approx(a.gi, rel=1e-7, abs=1e-12)
    np.testing.assert_allclose(b.gx, a.gx, rtol=1e-7)
    np.testing.assert_allclose(b.gp, a.gp, rtol=1e-7, atol=1e-9 * np.abs(a.gp).max())


def test_first_preview_gain_is_minus_the_integral_gain(
    nao_model: CartTableModel, weights: PreviewWeights
) -> None:
    """Katayama's identity Gp(1) = −Gi, and ΣGp → −Gx[0] for a long preview (DC gain 1)."""
    gains = improved_gains(nao_model, weights, 400)
    assert gains.gp[0] == pytest.approx(-gains.gi, rel=1e-12)
    assert gains.gp.sum() == pytest.approx(-gains.gx[0], rel=1e-8)


def test_closed_loop_of_the_absolute_law_is_stable(
    nao_model: CartTableModel, weights: PreviewWeights
) -> None:
    """The law u = −Gi·Σe − Gx·X on the plant, state [Σe; X]: spectral radius < 1."""
    gains = improved_gains(nao_model, weights, 160)
    A, B, C = nao_model.A, nao_model.B, nao_model.C
    # Σe(k+1) = Σe(k) + C·X(k+1) with reference 0; X(k+1) = A·X + B·u
    K = np.concatenate([[gains.gi], gains.gx])[None, :]
    plant = np.block([[np.eye(1), C @ A], [np.zeros((3, 1)), A]])
    inputs = np.vstack([C @ B, B])
    assert max(abs(np.linalg.eigvals(plant - inputs @ K))) < 1.0


def _stack_predictions(
    a: np.ndarray, b: np.ndarray, x0: np.ndarray, drift: np.ndarray, horizon: int
) -> tuple[np.ndarray, np.ndarray]:
    """x(i) = free(i) + Γ(i)·v for i = 1..M under x(i+1) = a·x(i) + b·v(i) + drift(i+1)."""
    n = a.shape[0]
    free = np.empty((horizon, n))
    gamma = np.zeros((horizon, n, horizon))
    x, g = x0.copy(), np.zeros((n, horizon))
    for i in range(horizon):
        x = a @ x + drift[i + 1]
        g = a @ g
        g[:, i] += b[:, 0]
        free[i], gamma[i] = x, g
    return free, gamma


def _batch_optimum(free: np.ndarray, gamma: np.ndarray, q_sqrt: np.ndarray, r: float) -> np.ndarray:
    """argmin_v Σ‖q_sqrt·x(i)‖² + r·‖v‖² by least squares (complete orthogonal factorisation,
    LAPACK gelsy), no Riccati involved."""
    horizon = gamma.shape[0]
    rows = np.einsum("ij,mjk->mik", q_sqrt, gamma).reshape(-1, horizon)
    rhs = -np.einsum("ij,mj->mi", q_sqrt, free).reshape(-1)
    lhs = np.vstack([rows, np.sqrt(r) * np.eye(horizon)])
    rhs = np.concatenate([rhs, np.zeros(horizon)])
    return scipy.linalg.lstsq(lhs, rhs, lapack_driver="gelsy")[0]


def test_improved_law_equals_the_batch_optimum_of_eq12(
    nao_model: CartTableModel, rng: np.random.Generator
) -> None:
    """Eq. 13's first increment equals the brute-force minimiser of Eq. 12 (rel. 1e-6).

    Batch: Δu(0..M−1) minimising Σ Qe·e² + ΔXᵀQxΔX + R·Δu² over M = 900 ticks (9 s; the tail
    weighs < 1e-20), with the reference moving only within the preview.
    """
    weights = PreviewWeights(1.0, 0.2, 1e-5)
    n_preview, horizon = 160, 900
    gains = improved_gains(nao_model, weights, n_preview)
    a_aug, b_aug, i_aug, _ = augmented_system(nao_model)
    x0 = np.concatenate([[0.004], rng.normal(0, [0.001, 0.01, 0.05])])
    d_ref = np.zeros(horizon + 1)
    d_ref[1:120] = rng.normal(0.0, 0.002, size=119)
    drift = -(i_aug[:, 0][None, :] * d_ref[:, None])
    free, gamma = _stack_predictions(a_aug, b_aug, x0, drift, horizon)
    q_sqrt = np.diag(np.sqrt([weights.qe, weights.qx, weights.qx, weights.qx]))
    batch = _batch_optimum(free, gamma, q_sqrt, weights.r)
    law = -gains.gi * x0[0] - gains.gx @ x0[1:] - gains.gp @ d_ref[1 : n_preview + 1]
    assert law == pytest.approx(batch[0], rel=1e-6)


def test_baseline_law_equals_the_batch_optimum_without_error_history(
    nao_model: CartTableModel, rng: np.random.Generator
) -> None:
    """The baseline's u(0) equals the minimiser of Σ Qe·(C·X − p_ref)² + R·u² (rel. 1e-6)."""
    weights = PreviewWeights(1.0, 0.0, 1e-5)
    n_preview, horizon = 160, 900
    gains = baseline_gains(nao_model, weights, n_preview)
    A, B, C = nao_model.A, nao_model.B, nao_model.C
    x0 = np.array([0.01, 0.05, -0.2])
    ref = np.zeros(horizon + n_preview + 1)  # back to 0 within the preview: no truncated tail
    ref[1:100] = rng.uniform(-0.03, 0.05, size=99)
    # track in error coordinates: the output error C·X(i) − r(i) with X free
    free, gamma = _stack_predictions(A, B, x0, np.zeros((horizon + 1, 3)), horizon)
    out_free = (free @ C.T)[:, 0] - ref[1 : horizon + 1]
    out_gamma = np.einsum("j,mjk->mk", C[0], gamma)
    lhs = np.vstack([np.sqrt(weights.qe) * out_gamma, np.sqrt(weights.r) * np.eye(horizon)])
    rhs = np.concatenate([-np.sqrt(weights.qe) * out_free, np.zeros(horizon)])
    batch = scipy.linalg.lstsq(lhs, rhs, lapack_driver="gelsy")[0]
    law = -gains.gx @ x0 - gains.gp @ ref[1 : n_preview + 1]
    assert law == pytest.approx(batch[0], rel=1e-6)


def test_invalid_weights_and_horizons_are_refused(nao_model: CartTableModel) -> None:
    with pytest.raises(ControlError, match="Qe > 0"):
        PreviewWeights(qe=0.0)
    with pytest.raises(ControlError, match="shorter than one tick"):
        preview_steps(0.001, 0.01)
    with pytest.raises(ControlError, match="N_L"):
        improved_gains(nao_model, PreviewWeights(), 0)


def test_gains_command_prints_eq13_gains_as_json(
    nao_model: CartTableModel, weights: PreviewWeights
) -> None:
    """`tandem gains --json` prints Gi, Gx (3) and Gp (N_L = preview/ts) equal to the library's."""
    args = ["--ts", "0.01", "--zc", "0.26", "--preview", "1.6", "--qe", "1", "--qx", "0"]
    out = subprocess.run(
        [sys.executable, "-m", "deploy.cli", "gains", *args, "--r", "1e-6", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    document = json.loads(out.stdout)
    assert set(document) == {"Gi", "Gx", "Gp"}
    expected: PreviewGains = improved_gains(nao_model, weights, 160)
    assert len(document["Gx"]) == 3 and len(document["Gp"]) == 160
    assert document["Gi"] == pytest.approx(expected.gi, rel=1e-12)
    np.testing.assert_allclose(document["Gp"], expected.gp, rtol=1e-12)
