"""The linear inverted pendulum as a cart-table (Eqs. 3, 6-7 and 10).

State per axis X = [x, ẋ, ẍ] (m, m/s, m/s²), input the CoM jerk u (m/s³), output the ZMP p (m).
Both horizontal axes share the model, so states are stored as (3, 2) arrays: column 0 is X,
column 1 is Y.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

from common.errors import ControlError

Array: TypeAlias = npt.NDArray[np.floating[Any]]

STANDARD_GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class CartTableModel:
    """Discrete cart-table model of Eq. 10: X(k+1) = A X(k) + B u(k), p(k) = C X(k)."""

    ts_s: float
    com_height_m: float
    gravity_mps2: float = STANDARD_GRAVITY_MPS2
    A: Array = field(init=False, repr=False, compare=False)
    B: Array = field(init=False, repr=False, compare=False)
    C: Array = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (self.ts_s > 0 and self.com_height_m > 0 and self.gravity_mps2 > 0):
            raise ControlError(
                f"cart-table needs ts, CoM height and gravity > 0, got ts={self.ts_s} s, "
                f"zc={self.com_height_m} m, g={self.gravity_mps2} m/s²"
            )
        ts = self.ts_s
        object.__setattr__(self, "A", np.array([[1.0, ts, ts**2 / 2], [0.0, 1.0, ts], [0, 0, 1]]))
        object.__setattr__(self, "B", np.array([[ts**3 / 6], [ts**2 / 2], [ts]]))
        object.__setattr__(
            self, "C", np.array([[1.0, 0.0, -self.com_height_m / self.gravity_mps2]])
        )

    def step(self, state: Array, jerk: Array, ticks: int = 1) -> Array:
        """Advance (3, 2) state by `ticks` ticks under per-axis jerk (2,) held (Eq. 10):
        A·X + B·u each, written out (A's ones and zeros need no products)."""
        rows = state.tolist()
        jx, jy = float(jerk[0]), float(jerk[1])
        for _ in range(ticks):
            rows = self.step_rows(rows, jx, jy)
        return np.array(rows)

    def step_rows(self, rows: list[list[float]], jx: float, jy: float) -> list[list[float]]:
        """step() on plain floats: the state's rows [[x, y], [ẋ, ẏ], [ẍ, ÿ]]."""
        ts = self.ts_s
        h2, h3 = ts**2 / 2, ts**3 / 6
        (x, y), (vx, vy), (ax, ay) = rows
        return [
            [x + ts * vx + h2 * ax + h3 * jx, y + ts * vy + h2 * ay + h3 * jy],
            [vx + ts * ax + h2 * jx, vy + ts * ay + h2 * jy],
            [ax + ts * jx, ay + ts * jy],
        ]

    def zmp(self, state: Array) -> Array:
        """ZMP (2,) of a (3, 2) state: p = x − (zc/g)·ẍ (Eq. 7)."""
        return (self.C @ state)[0]


def lipm_free_motion(
    x0_m: float, v0_mps: float, t_s: Array, com_height_m: float, gravity_mps2: float
) -> tuple[Array, Array]:
    """Closed-form LIPM motion about a ZMP at the origin (Eq. 3): x(t), ẋ(t).

    x(t) = x0·cosh(t/Tc) + Tc·ẋ0·sinh(t/Tc),  ẋ(t) = x0/Tc·sinh(t/Tc) + ẋ0·cosh(t/Tc),
    with Tc = sqrt(zc/g).
    """
    tc = np.sqrt(com_height_m / gravity_mps2)
    x = x0_m * np.cosh(t_s / tc) + tc * v0_mps * np.sinh(t_s / tc)
    v = x0_m / tc * np.sinh(t_s / tc) + v0_mps * np.cosh(t_s / tc)
    return x, v


def rest_state(position_m: Array) -> Array:
    """(3, 2) state at rest at a horizontal position (2,)."""
    state = np.zeros((3, 2))
    state[0] = position_m
    return state
