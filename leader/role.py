"""The leader's part: it authors the consensus plan from the task (section 4.1, Table 3),
sends it until the follower acks it, and tracks the plan's ZMP reference with Eq. 13."""

from __future__ import annotations

from common.control.controller import LeaderSample, TickController
from common.protocol.messages import Plan, PlanAck, PlanNack, RobotState
from common.protocol.plan import build_plan
from common.robot.assembly import ControllerInputs, own_walk_controller
from common.robot.role import RoleContext
from common.transport.plan_exchange import agree_plan


class LeaderRole:
    """The leader (common/robot/role.py's Role)."""

    name = "leader"
    peer = "follower"
    received_link = "follower_to_leader"

    def agree(self, context: RoleContext) -> Plan:
        """The task as a plan from now (sim time), sent until the follower acks it."""
        actions = context.scenario.task_actions(context.clock.now_ns())
        plan = build_plan(context.stamper, f"{context.run}-task", actions)
        keys, bus = context.keys, context.bus
        replies = bus.inbox(keys.ack("follower"), PlanAck | PlanNack)
        publisher = bus.publisher(keys.plan("leader"))
        agree_plan(
            plan, publisher, replies, deadline_s=context.plan_deadline_s, stamper=context.stamper
        )
        return plan

    def serve(self, now_ns: int) -> None:
        """The leader answers nothing once the plan is agreed."""

    def leader_sample(self, tick: int, peer: RobotState | None) -> LeaderSample | None:
        """The leader's controller takes nothing from the follower (Eq. 13)."""
        return None

    def make_controller(self, inputs: ControllerInputs) -> TickController:
        """Eq. 13 on the plan's ZMP reference."""
        return own_walk_controller(inputs)
