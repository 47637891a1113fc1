"""The follower's controller: Eq. 22 tracking the leader through Eqs. 17, 19 and 20."""

from __future__ import annotations

import numpy as np

from common.control.controller import (
    NO_OPTIONS,
    ControlOutput,
    LawOptions,
    LeaderSample,
    PreviewController,
)
from common.control.formation import (
    ADJACENCY,
    NODES,
    FormationMatrix,
    Pose2,
    follower_reference,
)
from common.control.gains import PreviewGains
from common.control.lipm import Array, CartTableModel
from common.control.preview import LoopMode, Measurement, ReferenceTrack
from common.errors import ControlError

LEADER_NODE = NODES.index("leader")
FOLLOWER_NODE = NODES.index("follower")


class _DeviationFilter:
    """A first-order low-pass of the leader's deviation per axis, stepped once per new leader
    tick (time constant 0: the deviation as it is)."""

    def __init__(self, ts_s: float, time_constant_s: float | Array) -> None:
        tau = np.broadcast_to(np.asarray(time_constant_s, dtype=float), (2,))
        self.time_constant_s = tau
        self.alpha = np.where(tau > 0, ts_s / (np.maximum(tau, 0.0) + ts_s), 1.0)
        self._alpha = self.alpha.tolist()
        self.value: Array | None = None
        self.tick = -1
        self.passes = bool(np.all(self.alpha >= 1.0))  # time constant 0 on both axes

    def update(self, tick: int, deviation: Array) -> Array:
        if self.passes:
            return deviation
        if self.value is None:
            self.value = deviation.copy()
        elif tick > self.tick:
            steps = tick - self.tick
            (ax, ay), (vx, vy) = self._alpha, self.value.tolist()
            kx, ky = (1.0 - ax) ** steps, (1.0 - ay) ** steps
            dx, dy = float(deviation[0]), float(deviation[1])
            self.value = np.array([kx * vx + (1.0 - kx) * dx, ky * vy + (1.0 - ky) * dy])
        self.tick = max(self.tick, tick)
        return self.value


class FollowerController(PreviewController):
    """Tracks the leader's actual ZMP (Eq. 17) plus the formation offset (Eq. 19) with Eq. 22.

    The reference now is the leader's actual ZMP, P1_ref(k) = T(p_L(k_s) + p_plan(k) −
    p_plan(k_s)) with T of Eq. 17 and k_s ≤ k the tick of the latest leader sample (the shared
    plan carries a delayed sample forward). The future of the leader's actual ZMP is unknown:
    the preview predicts it as the plan plus the leader's deviation from the plan, low-passed
    with time constant `deviation_filter_s`. The deviation's fast part (the leader's own
    transients, non-minimum-phase in the ZMP) cannot be predicted, and shifting the whole
    preview by it makes the follower overshoot; the slow part (a bias, a drift) is what the
    follower must follow. The error of Eq. 20 always uses the unfiltered reference.

    `reference` (of the base class) holds the leader's plan ZMP, in the leader's frame.

    `reference_filter_s` > 0 low-passes the leader's deviation in the reference itself too (not
    only in the preview): the follower then follows the leader's slow deviations (its CoM
    lagging, a bias) but not the fast ones its body makes alone (landing spikes, the ZMP's
    travel under the foot); 0 is Eq. 17's actual ZMP. `lateral_filter_s` > 0 low-passes the
    lateral (y) deviation that long in the reference and the preview both: the follower then
    sways as its plan does and follows only the leader's slow lateral drift, not its body's
    response to its own sway.
    """

    def __init__(
        self,
        model: CartTableModel,
        gains: PreviewGains,
        leader_plan: ReferenceTrack,
        pose: Pose2,
        formation: FormationMatrix,
        mode: LoopMode,
        initial_state: Array,
        deviation_filter_s: float = 0.5,
        reference_filter_s: float = 0.0,
        lateral_filter_s: float = 0.0,
        options: LawOptions = NO_OPTIONS,
    ) -> None:
        for name, value in (
            ("deviation", deviation_filter_s),
            ("reference", reference_filter_s),
            ("lateral", lateral_filter_s),
        ):
            if value < 0:
                raise ControlError(f"the {name} filter must be ≥ 0 s, got {value}")
        super().__init__(model, gains, leader_plan, mode, initial_state, options)
        self.pose = pose
        self.formation = formation
        self._leader_weight = float(ADJACENCY[FOLLOWER_NODE][LEADER_NODE])
        ts = model.ts_s
        lateral = lateral_filter_s if lateral_filter_s > 0 else reference_filter_s
        self._reference_filter = _DeviationFilter(ts, np.array([reference_filter_s, lateral]))
        preview_lateral = lateral_filter_s if lateral_filter_s > 0 else deviation_filter_s
        self._preview_filter = _DeviationFilter(ts, np.array([deviation_filter_s, preview_lateral]))

    def _formation_error(self, zmp: Array, leader_reference: Array) -> Array:
        """Eq. 20 for the follower, whose only neighbour is the leader (its row of Eq. 11):
        a·(P(k) − P_L,ref(k))."""
        return self._leader_weight * (zmp - leader_reference)

    def _deviation(self, leader: LeaderSample) -> Array:
        """The leader's actual ZMP minus its plan at the sample's tick (leader frame)."""
        return leader.zmp_m - self.reference.at(leader.tick)

    def _filtered_deviation(self, leader: LeaderSample) -> Array:
        """The leader's deviation from the plan, low-passed once per new leader tick."""
        return self._preview_filter.update(leader.tick, self._deviation(leader))

    def reference_now(self, k: int, leader: LeaderSample) -> Array:
        """The follower's reference P1_ref(k) in its own frame (the sample carried along the
        plan to tick k, forward or back)."""
        deviation = self._reference_filter.update(leader.tick, self._deviation(leader))
        actual = self.reference.at(k) + deviation
        return follower_reference(actual, self.pose, self.formation)

    def step(
        self, k: int, leader: LeaderSample, measured: Measurement | None = None
    ) -> ControlOutput:
        """Control for tick k given the latest leader sample."""
        state, zmp, zmp_tick = self._observe(k, measured)
        reference = self.reference_now(zmp_tick, leader)
        error = self._formation_error(zmp, reference)
        predicted = self.reference.window(k) + self._filtered_deviation(leader)
        preview = self._preview(k, follower_reference(predicted, self.pose, self.formation))
        return self._act(state, error, reference, preview)

    def control(
        self, k: int, measured: Measurement | None, leader: LeaderSample | None
    ) -> ControlOutput:
        if leader is None:
            raise ControlError("the follower's controller needs a leader sample every tick")
        return self.step(k, leader, measured)
