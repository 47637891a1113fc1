"""Agreeing the consensus plan (Table 3): the leader sends until acked, the follower checks
and answers; lost acks, refusals, silence; the roles over the in-process bus with the run's
authentication, and a forged plan refused."""

from __future__ import annotations

import queue
import threading
from typing import Any

import pytest

from common.clock import SIM_EPOCH, SimClock, from_datetime
from common.protocol.auth import RunAuth, new_run_key
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import Plan, PlanAction
from common.protocol.plan import PlanExecutor, PlanRejectedError, PlanTimeoutError, build_plan
from common.robot.role import RoleContext
from common.scenario import load_scenario
from common.transport.local import LocalBus
from common.transport.plan_exchange import PlanServer, agree_plan
from follower.role import FollowerRole
from leader.role import LeaderRole

from .conftest import ROOT

PAPER = load_scenario(ROOT / "scenarios" / "paper.toml")
EPOCH = from_datetime(SIM_EPOCH)


class Channel:
    """One direction of a link: put() queues (unless told to drop), get() waits."""

    def __init__(self, drop_first: int = 0) -> None:
        self.items: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self.drop_first = drop_first
        self.sent = 0

    def put(self, message: Any) -> None:
        self.sent += 1
        if self.sent > self.drop_first:
            self.items.put(message)

    def get(self, timeout_s: float) -> Any:
        try:
            return self.items.get(timeout=timeout_s)
        except queue.Empty:
            raise TimeoutError from None


def _plan(actions: list[PlanAction] | None = None) -> Plan:
    clock = SimClock()
    return build_plan(Stamper("leader", clock.now_ns), "p1", actions or PAPER.task_actions(EPOCH))


def _follower(replies: Channel) -> tuple[PlanServer, PlanExecutor]:
    clock = SimClock()
    executor = PlanExecutor(clock, lambda action: None, polled=True)
    return PlanServer(executor, replies, Stamper("follower", clock.now_ns), clock), executor


def _serve(server: PlanServer, plans: Channel, stop: threading.Event) -> threading.Thread:
    def loop() -> None:
        while not stop.is_set():
            try:
                server.handle(plans.get(0.01))
            except TimeoutError:
                continue

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    return thread


def test_lost_acks_are_retried_and_the_plan_is_scheduled_once() -> None:
    """The first two acks are lost: the leader sends three times, the follower acks the same
    plan each time and schedules it once."""
    plans, replies = Channel(), Channel(drop_first=2)
    server, executor = _follower(replies)
    stop = threading.Event()
    thread = _serve(server, plans, stop)
    plan = _plan()
    ack = agree_plan(plan, plans, replies, retry_s=0.05, deadline_s=5.0)
    stop.set()
    thread.join()
    assert (ack.plan_id, ack.digest) == (plan.plan_id, plan.digest)
    assert plans.sent == 3 and replies.sent == 3
    assert executor.plan_id == plan.plan_id and len(server.accepted) == 1


def test_a_refused_plan_raises_with_every_reason() -> None:
    plans, replies = Channel(), Channel()
    server, _ = _follower(replies)
    stop = threading.Event()
    thread = _serve(server, plans, stop)
    bad = [PlanAction(command="fly", execute_at=SIM_EPOCH)]
    with pytest.raises(PlanRejectedError) as caught:
        agree_plan(_plan(bad), plans, replies, retry_s=0.05, deadline_s=5.0)
    stop.set()
    thread.join()
    text = str(caught.value)
    assert "fly" in text


def test_silence_is_a_timeout_that_says_what_to_check() -> None:
    with pytest.raises(PlanTimeoutError, match="is the follower running"):
        agree_plan(_plan(), Channel(), Channel(), retry_s=0.02, deadline_s=0.1)


def _context(bus: LocalBus, key: bytes, role: str, run: str) -> RoleContext:
    clock = SimClock()
    stamper = Stamper(role, clock.now_ns)
    executor = PlanExecutor(clock, lambda action: None, polled=True)
    session = bus.session(RunAuth(key, run, role))
    return RoleContext(PAPER, run, session, RunKeys(run), clock, stamper, executor, 3.0)


def test_the_roles_agree_over_the_bus_and_a_forged_plan_is_refused() -> None:
    """A plan put on the leader's key by a session with the run's key but the role `tool`
    (and one by a session without the key) is refused before decoding and counted; the
    follower agrees the leader's genuine plan."""
    run, key = "agree", new_run_key()
    bus = LocalBus()
    follower_context = _context(bus, key, "follower", run)
    results: dict[str, Any] = {}
    role = FollowerRole()

    def follower() -> None:
        results["follower"] = role.agree(follower_context)

    thread = threading.Thread(target=follower, daemon=True)
    thread.start()
    for _ in range(500):  # until the follower listens for plans
        if role._plans is not None:
            break
        threading.Event().wait(0.01)
    forged = build_plan(Stamper("mallory", lambda: 0), "forged", PAPER.task_actions(EPOCH))
    keys = RunKeys(run)
    bus.session(RunAuth(key, run, "tool")).publisher(keys.plan("leader")).put(forged)
    bus.session().publisher(keys.plan("leader")).put(forged)
    plan = LeaderRole().agree(_context(bus, key, "leader", run))
    thread.join(5.0)
    assert results["follower"].plan_id == plan.plan_id != "forged"
    refused = follower_context.bus.rejections.as_dict()[keys.plan("leader")]
    assert refused == {"wrong sender": 1, "no tag": 1}
