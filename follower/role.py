"""The follower's part: it checks and acks the leader's plan (and any amendment), predicts the
leader from its states, and tracks the leader's actual ZMP through Eq. 17 with Eq. 22."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from common.control.controller import LeaderSample, TickController
from common.protocol.messages import Plan, RobotState
from common.protocol.plan import PlanRejectedError
from common.robot.assembly import ControllerInputs
from common.robot.role import RoleContext
from common.robot.task import approach_disagreements, walk_disagreements
from common.robot.zmp_estimate import LeaderZmp
from common.transport.plan_exchange import PlanServer
from common.transport.session import Inbox
from follower.controller import FollowerController

PLAN_WAIT_EXTRA_S = 5.0  # the follower waits this much longer than the leader sends


@dataclass
class FollowerRole:
    """The follower (common/robot/role.py's Role). `naive`: the leader's newest state is taken
    as if it were of the current tick (the latency experiments' strawman)."""

    naive: bool = False
    name: str = "follower"
    peer: str = "leader"
    received_link: str = "leader_to_follower"
    start_zmp_m: tuple[float, float] = (0.0, 0.0)  # the leader's, before its first state
    _plans: Inbox[Plan] | None = field(default=None, repr=False)
    _server: PlanServer | None = field(default=None, repr=False)
    _leader_zmp: LeaderZmp | None = field(default=None, repr=False)  # a physical pair's

    def agree(self, context: RoleContext) -> Plan:
        """Wait for the leader's plan, check it, answer; the first one accepted is the plan."""
        keys, bus = context.keys, context.bus
        start = context.scenario.leader_gait.start_zmp_m
        self.start_zmp_m = (float(start[0]), float(start[1]))
        self._plans = bus.inbox(keys.plan("leader"), Plan)
        replies = bus.publisher(keys.ack("follower"))
        accepted: list[Plan] = []
        refused: list[str] = []

        def on_verdict(plan: Plan, problems: list[str]) -> None:
            if problems:
                refused.extend(problems)
            elif not accepted:
                accepted.append(plan)

        scenario = context.scenario
        walks = {"leader": scenario.leader_gait, "follower": scenario.follower_gait}
        budget = scenario.approach.budget_s if scenario.approach.enabled else None
        self._server = PlanServer(
            context.executor,
            replies,
            context.stamper,
            context.clock,
            on_verdict=on_verdict,
            check=lambda plan: [
                *approach_disagreements(plan.actions, budget),
                *walk_disagreements(plan.actions, walks),
            ],
        )
        give_up = time.monotonic() + context.plan_deadline_s + PLAN_WAIT_EXTRA_S
        while not accepted:
            remaining = give_up - time.monotonic()
            if remaining <= 0:
                if refused:
                    raise PlanRejectedError("leader's plan", refused)
                raise TimeoutError(
                    f"no plan from the leader within {context.plan_deadline_s + PLAN_WAIT_EXTRA_S}"
                    " s: is the leader running and connected?"
                )
            try:
                self._server.handle(self._plans.get(remaining))
            except TimeoutError:
                continue
        return accepted[0]

    def serve(self, now_ns: int) -> None:
        """Answer re-sent plans (our ack was lost) and amendments."""
        if self._plans is None or self._server is None:
            return
        for plan in self._plans.take_all():
            self._server.handle(plan)

    def leader_sample(self, tick: int, peer: RobotState | None) -> LeaderSample | None:
        """The leader's body ZMP (its soles' less the held load's share) at the tick it was
        measured; before its first state, where the plan says it stands."""
        if peer is None:
            return LeaderSample(0, np.asarray(self.start_zmp_m))
        (mx, my), (sx, sy) = peer.zmp_measured, peer.zmp_load_shift
        zmp = np.array([mx - sx, my - sy])
        if self._leader_zmp is not None:  # as the leader's own law sums it (ZmpEstimate)
            com = np.array([peer.com_x, peer.com_y]).T
            zmp = self._leader_zmp.at(peer.zmp_tick, com, zmp)
        return LeaderSample(tick if self.naive else peer.zmp_tick, zmp)

    def make_controller(self, inputs: ControllerInputs) -> TickController:
        """Eq. 22 on the leader's actual ZMP (Eq. 17) with the formation offset (Eq. 19); a
        physical body follows the leader's slow deviations only ([follower] settings)."""
        scenario = inputs.scenario
        settings = scenario.settings.follower
        if inputs.physical:
            estimator = scenario.settings.estimator
            self._leader_zmp = LeaderZmp(
                scenario.model,
                estimator.zmp_bias_filter_s,
                inputs.leader_links_zmp,
                inputs.first_tick,
                inputs.leader_standing,
                estimator.standing_y_filter_s,
            )
        return FollowerController(
            scenario.model,
            inputs.gains,
            inputs.leader_plan,
            scenario.follower_pose,
            scenario.formation,
            scenario.controller.loop,
            inputs.initial_state,
            scenario.controller.deviation_filter_s,
            settings.reference_filter_s if inputs.physical else 0.0,
            settings.lateral_filter_s if inputs.physical else 0.0,
            inputs.options,
            inputs.own_plan,
            inputs.leader_heading_rad,
        )
