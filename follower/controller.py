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
    follower_point,
    follower_reference,
    rotation_z,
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

    A pair that turns gives the follower its own plan (`own_plan`, its frame: the walk the
    formation gives it, Eq. 17 with the offset turned by the pair's heading at each landing)
    and the leader's planned heading per tick: the reference is then that plan plus the
    leader's deviation turned into the follower's frame, P1_ref(k) = P1_plan(k) + R_Fᵀ·d, the
    same as Eq. 17 on the leader's actual ZMP wherever the follower's plan is Eq. 17's image
    of the leader's; the filters act along and across the leader's heading.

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
        own_plan: ReferenceTrack | None = None,
        leader_heading_rad: Array | None = None,
    ) -> None:
        for name, value in (
            ("deviation", deviation_filter_s),
            ("reference", reference_filter_s),
            ("lateral", lateral_filter_s),
        ):
            if value < 0:
                raise ControlError(f"the {name} filter must be ≥ 0 s, got {value}")
        ahead = own_plan
        if ahead is None:  # the preview looks ahead on the leader's plan, in this frame
            local = follower_reference(leader_plan.samples, pose, formation)
            ahead = ReferenceTrack(local, leader_plan.preview_steps, leader_plan.first_tick)
        super().__init__(model, gains, leader_plan, mode, initial_state, options, ahead)
        self.pose = pose
        self.formation = formation
        self._leader_weight = float(ADJACENCY[FOLLOWER_NODE][LEADER_NODE])
        ts = model.ts_s
        lateral = lateral_filter_s if lateral_filter_s > 0 else reference_filter_s
        self._reference_filter = _DeviationFilter(ts, np.array([reference_filter_s, lateral]))
        preview_lateral = lateral_filter_s if lateral_filter_s > 0 else deviation_filter_s
        self._preview_filter = _DeviationFilter(ts, np.array([deviation_filter_s, preview_lateral]))
        if (own_plan is None) != (leader_heading_rad is None):
            raise ControlError(
                "a turning walk needs the follower's own plan and the leader's heading"
            )
        self.own_plan = own_plan
        self._heading = None if leader_heading_rad is None else np.asarray(leader_heading_rad)
        self._deviation_of: LeaderSample | None = None  # the sample _deviation_m is of
        self._deviation_m: Array = np.zeros(2)

    def _formation_error(self, zmp: Array, leader_reference: Array) -> Array:
        """Eq. 20 for the follower, whose only neighbour is the leader (its row of Eq. 11):
        a·(P(k) − P_L,ref(k))."""
        return self._leader_weight * (zmp - leader_reference)

    def _deviation(self, leader: LeaderSample) -> Array:
        """The leader's actual ZMP minus its plan at the sample's tick (leader frame), kept for
        the sample (the reference and the preview both read it each tick; the leader's plan
        never changes under a follower's controller)."""
        if leader is not self._deviation_of:
            self._deviation_of = leader
            self._deviation_m = leader.zmp_m - self.reference.at(leader.tick)
        return self._deviation_m

    def _filtered_deviation(self, leader: LeaderSample) -> Array:
        """The leader's deviation from the plan, low-passed once per new leader tick."""
        return self._preview_filter.update(leader.tick, self._deviation(leader))

    def _turn(self, tick: int) -> Array:
        """The leader's planned heading's rotation at a tick (the last one past the plan)."""
        assert self._heading is not None
        return rotation_z(float(self._heading[min(max(tick, 0), len(self._heading) - 1)]))

    def _along_leader(self, deviation: Array, tick: int) -> Array:
        """A deviation (leader's start frame) in the leader's planned heading at `tick`: the
        filters' x is along its walk and y across it, whatever its heading."""
        return deviation @ self._turn(tick)

    def reference_now(self, k: int, leader: LeaderSample) -> Array:
        """The follower's reference P1_ref(k) in its own frame (the sample carried along the
        plan to tick k, forward or back)."""
        if self.own_plan is not None:
            along = self._along_leader(self._deviation(leader), leader.tick)
            turned = self._turn(k) @ self._reference_filter.update(leader.tick, along)
            return np.asarray(self.own_plan.at(k) + turned @ self.pose.rotation)
        deviation = self._reference_filter.update(leader.tick, self._deviation(leader))
        (px, py), (dx, dy) = self.reference.at(k).tolist(), deviation.tolist()
        return np.array(follower_point((px + dx, py + dy), self.pose, self.formation))

    def _preview_sum(self, k: int, leader: LeaderSample) -> Array:
        """The preview's term of Eq. 22 (2,), its window in the follower's frame being the
        plan's future plus the leader's deviation low-passed, through Eq. 17: the plan's term
        (PreviewSums, once per plan) plus Σ Gp(j) times the deviation, turned into this frame."""
        if self.own_plan is not None:
            along = self._along_leader(self._deviation(leader), leader.tick)
            deviation: Array = self._turn(k) @ self._preview_filter.update(leader.tick, along)
        else:
            deviation = self._filtered_deviation(leader)
        dx, dy = (deviation @ self.pose.rotation).tolist()
        sums = self.preview_sums
        (px, py), total = sums.at(k).tolist(), sums.total
        return np.array([px + total * dx, py + total * dy])

    def step(
        self, k: int, leader: LeaderSample, measured: Measurement | None = None
    ) -> ControlOutput:
        """Control for tick k given the latest leader sample."""
        state, zmp, zmp_tick = self._observe(k, measured)
        reference = self.reference_now(zmp_tick, leader)
        error = self._formation_error(zmp, reference)
        return self._act(state, error, reference, self._preview_sum(k, leader))

    def control(
        self, k: int, measured: Measurement | None, leader: LeaderSample | None
    ) -> ControlOutput:
        if leader is None:
            raise ControlError("the follower's controller needs a leader sample every tick")
        return self.step(k, leader, measured)
