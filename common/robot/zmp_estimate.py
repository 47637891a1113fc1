"""The ZMP a physical robot's law of Eq. 13 sums: the cart-table's ZMP of its CoM estimate
(Eq. 10's output, with the links' own planned ZMP) plus the soles' slow deviation from it.

The soles' ZMP of a walking body carries what the cart-table does not have: landing impacts,
the swing leg, the stance sole ringing, each a few millimetres for tens of milliseconds. The
cumulative error of Eq. 13 sums all of it, and every such transient then moves the CoM (the
law integrates it). What the sum exists for is the persistent part — a slope, a CoM off its
model — so the soles' deviation from the model is low-passed (time constant `filter_s`) and
the model supplies the fast part: a complementary estimate of p(k) (docs/decisions/0010).
In the final stand after its walk the lateral deviation is
low-passed over `standing_y_filter_s` instead: a standing body has no sway to keep out of the
sum, and what the filter held of the walk's sway must not linger in the stand (decision 0020).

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
    """p̂(k) = C·X̂(k) + p_links(k) + LP_τ(p_soles(k) − C·X̂(k) − p_links(k)), per axis; τ is
    `filter_s`, in y while standing `standing_y_filter_s` (None: `filter_s`)."""

    def __init__(
        self, model: CartTableModel, filter_s: float, standing_y_filter_s: float | None = None
    ) -> None:
        standing_s = filter_s if standing_y_filter_s is None else standing_y_filter_s
        for name, value in (("zmp_bias_filter_s", filter_s), ("standing_y_filter_s", standing_s)):
            if value <= 0:
                raise ControlError(f"{name} must be > 0 s, got {value}")
        self.model = model
        self.alpha = model.ts_s / (model.ts_s + filter_s)
        self.standing_alpha_y = model.ts_s / (model.ts_s + standing_s)
        self.deviation: Array | None = None  # the soles' low-passed deviation from the model

    def update(
        self, com_state: Array, soles_zmp: Array, links_zmp: Array, standing: bool = False
    ) -> Array:
        """This tick's estimate (2,) from the CoM state (3, 2), the soles' ZMP (2,), the links'
        own ZMP (2,) the preview planned for this tick and whether the robot stands."""
        zx, zy = self.model.zmp(com_state).tolist()
        (lx, ly), (sx, sy) = np.asarray(links_zmp).tolist(), np.asarray(soles_zmp).tolist()
        ex, ey = zx + lx, zy + ly
        dx, dy = sx - ex, sy - ey
        if self.deviation is not None:
            ox, oy = self.deviation.tolist()
            ay = self.standing_alpha_y if standing else self.alpha
            dx, dy = ox + self.alpha * (dx - ox), oy + ay * (dy - oy)
        self.deviation = np.array([dx, dy])
        return np.array([ex + dx, ey + dy])


class LeaderZmp:
    """The leader's ZMP as its Eq. 13 sums it (ZmpEstimate), rebuilt by the follower once per
    new leader tick from the leader's state (its CoM estimate, its soles' ZMP less the held
    load's share), the links' ZMP (n, 2) the leader's plan gives (None: none) and the ticks
    (n,) it stands on (None: never; beyond the table's end: standing, the plan's final stand),
    their row 0 the run's tick `first_tick` (a body built mid-run: common/robot/segment.py)."""

    def __init__(
        self,
        model: CartTableModel,
        filter_s: float,
        links_zmp: Array | None,
        first_tick: int = 0,
        standing: Array | None = None,
        standing_y_filter_s: float | None = None,
    ) -> None:
        self._estimate = ZmpEstimate(model, filter_s, standing_y_filter_s)
        self._links = links_zmp
        self._standing = standing
        self._first_tick = first_tick
        self._tick = -1
        self._value: Array | None = None

    def at(self, tick: int, com_state: Array, soles_zmp: Array) -> Array:
        """The estimate (2,) for the leader's sample of `tick` (a repeated tick: the same)."""
        if self._value is None or tick > self._tick:
            row = tick - self._first_tick
            links = links_zmp_at(self._links, row)
            table = self._standing
            standing = table is not None and (row >= len(table) or bool(table[max(row, 0)]))
            self._value = self._estimate.update(com_state, soles_zmp, links, standing)
            self._tick = tick
        return self._value
