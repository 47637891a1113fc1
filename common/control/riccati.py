"""The discrete algebraic Riccati equation of the preview gains (Eqs. 14-16), solved by the
structured doubling algorithm (Chu, Fan, Lin & Wang 2004, "Structure-preserving algorithms
for periodic discrete-time algebraic Riccati equations", Int. J. Control 77(8)): numpy only,
so that a robot does not import scipy.linalg (a quarter of its start-up) for one 4×4 solve.

    P = AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q

With A₀ = A, G₀ = BR⁻¹Bᵀ, H₀ = Q and Wₖ = I + GₖHₖ, the doubling

    Aₖ₊₁ = Aₖ Wₖ⁻¹ Aₖ,   Gₖ₊₁ = Gₖ + Aₖ Wₖ⁻¹ Gₖ Aₖᵀ,   Hₖ₊₁ = Hₖ + Aₖᵀ Hₖ Wₖ⁻¹ Aₖ

converges quadratically, Hₖ → P, for stabilisable (A, B) and detectable (Q, A) (about ten
iterations for the cart-table). tests/test_gains.py checks it against scipy's QZ solver.
"""

from __future__ import annotations

import numpy as np

from common.control.lipm import Array
from common.errors import ControlError

MAX_DOUBLINGS = 60
RELATIVE_TOLERANCE = 1e-15
DIVERGED = 1e100


def solve_dare(A: Array, B: Array, Q: Array, R: Array) -> Array:
    """P, the stabilising solution of the DARE above (ControlError when there is none)."""
    n = A.shape[0]
    identity = np.eye(n)
    a, g, h = A.astype(float), B @ np.linalg.solve(R, B.T), Q.astype(float)
    for _ in range(MAX_DOUBLINGS):
        w = identity + g @ h
        try:
            w_a, w_g = np.linalg.solve(w, a), np.linalg.solve(w, g)
        except np.linalg.LinAlgError as exc:
            raise ControlError(f"the preview DARE has no stabilising solution: {exc}") from exc
        h_next = h + a.T @ h @ w_a
        g = g + a @ w_g @ a.T
        a = a @ w_a
        h_next, g = (h_next + h_next.T) / 2, (g + g.T) / 2
        if not (np.all(np.abs(h_next) < DIVERGED) and np.all(np.abs(a) < DIVERGED)):
            break  # an unstable mode neither the input nor the cost reaches
        converged = np.linalg.norm(h_next - h) <= RELATIVE_TOLERANCE * np.linalg.norm(h_next)
        h = h_next
        if converged:
            closed = A - B @ np.linalg.solve(R + B.T @ h @ B, B.T @ h @ A)
            if np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
                break
            return h
    raise ControlError(
        "the preview DARE has no stabilising solution (is the system stabilisable and the "
        "cost detectable?)"
    )
