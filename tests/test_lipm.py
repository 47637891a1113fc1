"""The cart-table (Eq. 10) against the continuous model (Eq. 6) and the LIPM closed form (Eq. 3)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from common.control.lipm import CartTableModel, lipm_free_motion, rest_state
from common.errors import ControlError


def test_discrete_model_matches_continuous_integration_of_piecewise_constant_jerk(
    nao_model: CartTableModel, rng: np.random.Generator
) -> None:
    """Eq. 10 is the exact zero-order-hold discretisation of Eq. 6: agreement to 1e-9."""
    jerks = rng.normal(0.0, 5.0, size=(50, 2))
    state = rest_state(np.array([0.1, -0.05]))
    continuous = state.copy()
    for jerk in jerks:
        state = nao_model.step(state, jerk)
        for axis in range(2):
            sol = solve_ivp(
                lambda _t, s, j=jerk[axis]: [s[1], s[2], j],
                (0.0, nao_model.ts_s),
                continuous[:, axis],
                rtol=1e-12,
                atol=1e-14,
            )
            continuous[:, axis] = sol.y[:, -1]
    np.testing.assert_allclose(state, continuous, atol=1e-9)


def test_zmp_output_is_cart_table_equation(nao_model: CartTableModel) -> None:
    """p = x − zc/g·ẍ (Eq. 7)."""
    state = np.array([[0.2, 0.1], [0.3, 0.0], [1.5, -2.0]])
    expected = state[0] - 0.26 / nao_model.gravity_mps2 * state[2]
    np.testing.assert_allclose(nao_model.zmp(state), expected, rtol=1e-15)


def test_closed_form_lipm_solves_the_pendulum_ode() -> None:
    """Eq. 3 against a numerical solution of ẍ = (g/zc)·x, to 1e-8 m."""
    zc, g = 0.26, 9.80665
    t = np.linspace(0.0, 1.0, 21)
    x, v = lipm_free_motion(0.02, -0.1, t, zc, g)
    sol = solve_ivp(
        lambda _t, s: [s[1], g / zc * s[0]], (0, 1), [0.02, -0.1], t_eval=t, rtol=1e-12, atol=1e-14
    )
    np.testing.assert_allclose(x, sol.y[0], atol=1e-8)
    np.testing.assert_allclose(v, sol.y[1], atol=1e-8)


def _lipm_tracking_error(ts: float, duration_s: float = 0.5) -> float:
    """Max |x_model − x_Eq.3| when Eq. 10 is driven by the closed form's tick-averaged jerk."""
    model = CartTableModel(ts, 0.26)
    zc, g = model.com_height_m, model.gravity_mps2
    n = round(duration_s / ts)
    t = np.arange(n + 1) * ts
    x, v = lipm_free_motion(0.01, 0.05, t, zc, g)
    acc = g / zc * x  # along Eq. 3 the ZMP stays at the origin
    state = np.zeros((3, 2))
    state[:, 0] = [x[0], v[0], acc[0]]
    worst = 0.0
    for k in range(n):
        state = model.step(state, np.array([(acc[k + 1] - acc[k]) / ts, 0.0]))
        worst = max(worst, abs(state[0, 0] - x[k + 1]))
    return worst


def test_cart_table_converges_to_the_closed_form_lipm_at_second_order() -> None:
    """Eq. 10 follows Eq. 3 with an O(Ts²) error: < 0.1 mm at 10 ms, ×4 smaller at 5 ms (±0.5)."""
    coarse, fine = _lipm_tracking_error(0.01), _lipm_tracking_error(0.005)
    assert coarse < 1e-4
    assert 3.5 < coarse / fine < 4.5


def test_bad_model_parameters_are_refused() -> None:
    with pytest.raises(ControlError, match="CoM height"):
        CartTableModel(ts_s=0.01, com_height_m=0.0)
