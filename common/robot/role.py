"""What makes a robot the leader or the follower, as the robot loop (common/robot/loop.py)
runs it: how the plan is agreed, which controller it runs, what it takes from its peer.
leader/role.py and follower/role.py implement it; common/ imports neither."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from common.clock import SimClock
from common.control.controller import LeaderSample, TickController
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import Plan, RobotState
from common.protocol.plan import PlanExecutor
from common.robot.assembly import ControllerInputs
from common.scenario import Scenario
from common.transport.session import Bus


@dataclass(frozen=True)
class RoleContext:
    """What a role needs to agree the plan and to build its controller."""

    scenario: Scenario
    run: str
    bus: Bus
    keys: RunKeys
    clock: SimClock
    stamper: Stamper
    executor: PlanExecutor
    plan_deadline_s: float


class Role(Protocol):
    """A robot's part in the pair."""

    name: str  # "leader" or "follower": its keys and its walk
    peer: str
    received_link: str  # the [network.<link>] its peer's states arrive over

    def make_controller(self, inputs: ControllerInputs) -> TickController:
        """The role's controller, built complete (common/robot/assembly.py)."""
        ...

    def agree(self, context: RoleContext) -> Plan:
        """The consensus plan, agreed with the peer (blocks, within the plan deadline; raises
        PlanError or TimeoutError saying what to check)."""
        ...

    def serve(self, now_ns: int) -> None:
        """Once a tick: answer what the peer sent about the plan (a re-sent plan, an
        amendment)."""
        ...

    def leader_sample(self, tick: int, peer: RobotState | None) -> LeaderSample | None:
        """What this robot's controller takes from its peer's newest state (the follower: the
        leader's ZMP); None when it takes nothing."""
        ...
