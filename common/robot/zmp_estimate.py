"""The ZMP a physical robot's law of Eq. 13 sums: the cart-table's ZMP of its CoM estimate
(Eq. 10's output, with the links' own planned ZMP) plus the soles' slow deviation from it.

The soles' ZMP of a walking body carries what the cart-table does not have: landing impacts,
the swing leg, the stance sole ringing, each a few millimetres for tens of milliseconds. The
cumulative error of Eq. 13 sums all of it, and every such transient then moves the CoM (the
law integrates it). What the sum exists for is the persistent part — a slope, a CoM off its
model — so the soles' deviation from the model is low-passed (time constant `filter_s`) and
the model supplies the fast part: a complementary estimate of p(k) (docs/decisions/0010).

The follower tracks the leader's ZMP as the leader's own law sees it (LeaderZmp): rebuilt from
the leader's published CoM estimate and soles' ZMP and the links' ZMP of the leader's plan,
which the shared plan gives the follower too.
"""

from __future__ import annotations

import numpy as np

from common.control.controller import links_zmp_at
from common.control.lipm import Array, CartTableModel
from common.errors import ControlError


class ZmpEstimate:
    """p̂(k) = C·X̂(k) + p_links(k) + LP_τ(p_soles(k) − C·X̂(k) − p_links(k)), per axis."""

    def __init__(self, model: CartTableModel, filter_s: float) -> None:
        if filter_s <= 0:
            raise ControlError(f"zmp_bias_filter_s must be > 0 s, got {filter_s}")
        self.model = model
        self.alpha = model.ts_s / (model.ts_s + filter_s)
        self.deviation: Array | None = None  # the soles' low-passed deviation from the model

    def update(self, com_state: Array, soles_zmp: Array, links_zmp: Array) -> Array:
        """This tick's estimate (2,) from the CoM state (3, 2), the soles' ZMP (2,) and the
        links' own ZMP (2,) the preview planned for this tick."""
        zx, zy = self.model.zmp(com_state).tolist()
        (lx, ly), (sx, sy) = np.asarray(links_zmp).tolist(), np.asarray(soles_zmp).tolist()
        ex, ey = zx + lx, zy + ly
        dx, dy = sx - ex, sy - ey
        if self.deviation is not None:
            ox, oy = self.deviation.tolist()
            dx, dy = ox + self.alpha * (dx - ox), oy + self.alpha * (dy - oy)
        self.deviation = np.array([dx, dy])
        return np.array([ex + dx, ey + dy])


class LeaderZmp:
    """The leader's ZMP as its Eq. 13 sums it (ZmpEstimate), rebuilt by the follower once per
    new leader tick from the leader's state (its CoM estimate, its soles' ZMP less the held
    load's share) and the links' ZMP (n, 2) the leader's plan gives (None: none), its row 0 the
    run's tick `first_tick` (a body built mid-run: common/robot/segment.py)."""

    def __init__(
        self,
        model: CartTableModel,
        filter_s: float,
        links_zmp: Array | None,
        first_tick: int = 0,
    ) -> None:
        self._estimate = ZmpEstimate(model, filter_s)
        self._links = links_zmp
        self._first_tick = first_tick
        self._tick = -1
        self._value: Array | None = None

    def at(self, tick: int, com_state: Array, soles_zmp: Array) -> Array:
        """The estimate (2,) for the leader's sample of `tick` (a repeated tick: the same)."""
        if self._value is None or tick > self._tick:
            links = links_zmp_at(self._links, tick - self._first_tick)
            self._value = self._estimate.update(com_state, soles_zmp, links)
            self._tick = tick
        return self._value
