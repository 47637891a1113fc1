"""Agreeing on a consensus plan over the network: the leader's send-until-acked and the
follower's validate-and-answer loop."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import msgspec

from common.clock import Clock
from common.protocol.codec import Stamper
from common.protocol.messages import Plan, PlanAck, PlanNack
from common.protocol.plan import (
    PlanExecutor,
    PlanRejectedError,
    PlanTimeoutError,
    ack_for,
    nack_for,
    validate_plan,
)

log = logging.getLogger("tandem.plan")

PlanReply = PlanAck | PlanNack


class Sends(Protocol):
    def put(self, message: Any) -> None: ...


class Receives(Protocol):
    def get(self, timeout_s: float) -> Any: ...


def agree_plan(
    plan: Plan,
    publisher: Sends,
    replies: Receives,
    retry_s: float = 0.2,
    deadline_s: float = 3.0,
    stamper: Stamper | None = None,
) -> PlanAck:
    """Publish the plan and re-publish every retry_s until the follower answers it (blocks the
    calling thread; asyncio code runs it with `asyncio.to_thread`). Each re-send is stamped
    anew by `stamper` (receivers drop a message whose seq they have seen: a replay).

    Returns the ack (same id and digest); raises PlanRejectedError on a nack and
    PlanTimeoutError when nothing came within deadline_s (wall time) — is the follower running?
    """
    give_up = time.monotonic() + deadline_s
    attempts = 0
    while time.monotonic() < give_up:
        if attempts and stamper is not None:
            plan = msgspec.structs.replace(plan, **stamper.header())
        publisher.put(plan)
        attempts += 1
        wait_until = min(give_up, time.monotonic() + retry_s)
        while (left := wait_until - time.monotonic()) > 0:
            try:
                reply = replies.get(left)
            except TimeoutError:
                break
            if reply.plan_id != plan.plan_id:
                continue  # an answer to an older plan
            if isinstance(reply, PlanNack):
                raise PlanRejectedError(plan.plan_id, list(reply.reasons))
            if reply.digest == plan.digest:
                if attempts > 1:
                    log.info("plan %s acked after %d sends", plan.plan_id, attempts)
                return reply
    raise PlanTimeoutError(
        f"plan {plan.plan_id}: no ack within {deadline_s} s after {attempts} sends; "
        "is the follower running and connected?"
    )


@dataclass(eq=False)
class PlanServer:
    """The follower's side: validate each plan, ack or nack it, hand accepted ones to the
    executor. A plan already accepted (same id and digest) is acked again without rescheduling:
    the leader is retrying because our ack was lost."""

    executor: PlanExecutor
    replies: Sends
    stamper: Stamper
    clock: Clock
    min_lead_s: float = 0.05
    on_verdict: Callable[[Plan, list[str]], None] | None = None
    check: Callable[[Plan], list[str]] | None = None  # the robot's own, beyond validate_plan
    accepted: set[tuple[str, str]] = field(default_factory=set, init=False)

    def handle(self, plan: Plan) -> list[str]:
        """Answer one plan; returns its problems ([] when acked)."""
        if (plan.plan_id, plan.digest) in self.accepted:
            self.replies.put(ack_for(self.stamper, plan))
            return []
        problems = validate_plan(plan, self.clock.now_ns(), self.min_lead_s, self.executor.plan_id)
        if self.check is not None:
            problems += self.check(plan)
        if problems:
            log.error("refusing plan %s: %s", plan.plan_id, "; ".join(problems))
            self.replies.put(nack_for(self.stamper, plan, problems))
        else:
            self.executor.accept(plan)
            self.accepted.add((plan.plan_id, plan.digest))
            self.replies.put(ack_for(self.stamper, plan))
        if self.on_verdict is not None:
            self.on_verdict(plan, problems)
        return problems
