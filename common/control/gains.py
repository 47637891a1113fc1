"""Preview-control gains from the discrete algebraic Riccati equation (Eqs. 12-16).

The paper's Eqs. 14-16 are garbled in print; the derivation here is Katayama et al. (1985),
as used for walking by Kajita et al. (2003).

**Improved** (the paper's DMPC with the historical cumulative error). The cost of Eq. 12,
J = Σ Qe·e(i)² + ΔX(i)ᵀ·Qx·ΔX(i) + R·Δu(i)², is posed on the augmented incremental system

    x*(k) = [e(k); ΔX(k)],  x*(k+1) = A*·x*(k) + B*·Δu(k) − I*·Δp_ref(k+1),
    A* = [[1, C·A], [0, A]],  B* = [C·B; B],  I* = [1; 0; 0; 0].

With P* the DARE solution for (A*, B*, diag(Qe, Qx), R) and H = R + B*ᵀ·P*·B*:

    Gi    = H⁻¹·B*ᵀ·P*·I*
    Gx    = H⁻¹·B*ᵀ·P*·[C·A; A]
    Gp(j) = −H⁻¹·B*ᵀ·(Ac*ᵀ)^(j−1)·P*·I*,  Ac* = A* − B*·H⁻¹·B*ᵀ·P*·A*   (so Gp(1) = −Gi)

and summing Δu gives the law of Eq. 13 in its sign convention:
u(k) = −Gi·Σ e(i) − Gx·X(k) − Σ_{j=1..N_L} Gp(j)·p_ref(k+j).

**Baseline** (the paper's reference [24]: no cumulative-error term). Optimal preview tracking of
the cart-table itself, J = Σ Qe·e(i)² + R·u(i)², with P the DARE solution for
(A, B, Cᵀ·Qe·C, R): Gi = 0, Gx = H⁻¹·Bᵀ·P·A, Gp(j) = −H⁻¹·Bᵀ·(Acᵀ)^(j−1)·Cᵀ·Qe.
Qx has no counterpart there (the state increment is not part of that state) and is ignored.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from common.control.lipm import Array, CartTableModel
from common.control.riccati import solve_dare
from common.errors import ControlError


class ControllerKind(enum.StrEnum):
    """Which of the paper's two controllers a set of gains belongs to."""

    BASELINE = "baseline"  # reference [24]: no cumulative-error term
    IMPROVED = "improved"  # the paper's DMPC with the historical cumulative error


@dataclass(frozen=True)
class PreviewWeights:
    """Weights of Eq. 12: Qe on the ZMP error, Qx (scalar × I₃) on ΔX, R on Δu (or u)."""

    qe: float = 1.0
    qx: float = 0.0
    r: float = 1e-6

    def __post_init__(self) -> None:
        if not (self.qe > 0 and self.r > 0 and self.qx >= 0):
            raise ControlError(
                f"preview weights need Qe > 0, R > 0, Qx ≥ 0 (Eq. 12); got "
                f"Qe={self.qe}, Qx={self.qx}, R={self.r}"
            )

    def scaled(self, factor: float) -> PreviewWeights:
        """The same weights times one factor (the optimal gains do not change)."""
        return PreviewWeights(self.qe * factor, self.qx * factor, self.r * factor)


@dataclass(frozen=True)
class RiccatiProblem:
    """The (A, B, Q, R) whose DARE a set of gains came from, with its solution P."""

    A: Array
    B: Array
    Q: Array
    R: Array
    P: Array

    def relative_residual(self) -> float:
        """‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖ / ‖P‖ (Frobenius)."""
        A, B, P = self.A, self.B, self.P
        gain_term = A.T @ P @ B @ np.linalg.solve(self.R + B.T @ P @ B, B.T @ P @ A)
        residual = A.T @ P @ A - P - gain_term + self.Q
        return float(np.linalg.norm(residual) / np.linalg.norm(P))

    def closed_loop(self) -> Array:
        """A − B·K with the optimal feedback K = (R + BᵀPB)⁻¹BᵀPA."""
        A, B, P = self.A, self.B, self.P
        return A - B @ np.linalg.solve(self.R + B.T @ P @ B, B.T @ P @ A)


@dataclass(frozen=True)
class PreviewGains:
    """Gains of Eq. 13: u = −Gi·Σe − Gx·X − Σ Gp(j)·p_ref(k+j)."""

    kind: ControllerKind
    gi: float
    gx: Array  # (3,)
    gp: Array  # (N_L,)
    riccati: RiccatiProblem

    @property
    def preview_steps(self) -> int:
        """N_L, the number of previewed reference samples."""
        return int(self.gp.shape[0])


def preview_steps(preview_s: float, ts_s: float) -> int:
    """N_L = round(preview / Ts), at least 1."""
    steps = round(preview_s / ts_s)
    if steps < 1:
        raise ControlError(f"preview {preview_s} s is shorter than one tick of {ts_s} s")
    return steps


def augmented_system(model: CartTableModel) -> tuple[Array, Array, Array, Array]:
    """A*, B*, I*, F* = [C·A; A] of the incremental system with the error state."""
    A, B, C = model.A, model.B, model.C
    a_aug = np.block([[np.eye(1), C @ A], [np.zeros((3, 1)), A]])
    b_aug = np.vstack([C @ B, B])
    i_aug = np.array([[1.0], [0.0], [0.0], [0.0]])
    f_aug = np.vstack([C @ A, A])
    return a_aug, b_aug, i_aug, f_aug


def _solve(A: Array, B: Array, Q: Array, R: Array) -> RiccatiProblem:
    return RiccatiProblem(A=A, B=B, Q=Q, R=R, P=solve_dare(A, B, Q, R))


def improved_gains(model: CartTableModel, weights: PreviewWeights, n_preview: int) -> PreviewGains:
    """Gains of the controller with the historical cumulative error (Katayama 1985)."""
    if n_preview < 1:
        raise ControlError(f"N_L must be ≥ 1, got {n_preview}")
    a_aug, b_aug, i_aug, f_aug = augmented_system(model)
    q_aug = np.zeros((4, 4))
    q_aug[0, 0] = weights.qe
    q_aug[1:, 1:] = weights.qx * np.eye(3)
    problem = _solve(a_aug, b_aug, q_aug, np.array([[weights.r]]))
    P = problem.P
    h = weights.r + (b_aug.T @ P @ b_aug).item()
    gi = (b_aug.T @ P @ i_aug).item() / h
    gx = (b_aug.T @ P @ f_aug)[0] / h
    ac_t = problem.closed_loop().T
    gp = np.empty(n_preview)
    column = P @ i_aug
    for j in range(n_preview):
        gp[j] = -(b_aug.T @ column).item() / h
        column = ac_t @ column
    return PreviewGains(ControllerKind.IMPROVED, gi, gx, gp, problem)


def baseline_gains(model: CartTableModel, weights: PreviewWeights, n_preview: int) -> PreviewGains:
    """Gains of the preview tracker without a cumulative-error term (reference [24])."""
    if n_preview < 1:
        raise ControlError(f"N_L must be ≥ 1, got {n_preview}")
    A, B, C = model.A, model.B, model.C
    problem = _solve(A, B, weights.qe * (C.T @ C), np.array([[weights.r]]))
    P = problem.P
    h = weights.r + (B.T @ P @ B).item()
    gx = (B.T @ P @ A)[0] / h
    ac_t = problem.closed_loop().T
    gp = np.empty(n_preview)
    column = C.T * weights.qe
    for j in range(n_preview):
        gp[j] = -(B.T @ column).item() / h
        column = ac_t @ column
    return PreviewGains(ControllerKind.BASELINE, 0.0, gx, gp, problem)


def gains_for(
    kind: ControllerKind, model: CartTableModel, weights: PreviewWeights, n_preview: int
) -> PreviewGains:
    """The gains of either controller."""
    solver = improved_gains if kind is ControllerKind.IMPROVED else baseline_gains
    return solver(model, weights, n_preview)
