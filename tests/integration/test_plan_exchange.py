"""Two real OS processes over Zenoh on loopback agree on a consensus plan and execute it."""

from __future__ import annotations

import asyncio
import uuid
from collections.abc import AsyncIterator
from dataclasses import dataclass
from datetime import timedelta

import msgspec
import pytest

from common.clock import Clock, SimClock, WallClock, from_datetime, to_datetime
from common.protocol.codec import Stamper, encode
from common.protocol.keys import RunKeys
from common.protocol.messages import (
    PlanAck,
    PlanAction,
    PlanNack,
    RobotState,
    SimClockTick,
)
from common.protocol.plan import (
    PlanExecutor,
    PlanRejectedError,
    PlanTimeoutError,
    build_plan,
)
from common.transport.config import SessionConfig
from common.transport.node import ZenohNode
from common.transport.plan_exchange import agree_plan
from common.transport.timesync import estimate_offset, serve_time

from .harness import PeerProcess, free_port

TICK_NS = 10_000_000


@dataclass
class Leader:
    node: ZenohNode
    keys: RunKeys
    port: int
    clock: Clock
    stamper: Stamper

    def peer(self, *extra: str) -> PeerProcess:
        return PeerProcess(
            "tests.peers.plan_peer",
            "--run",
            self.keys.run,
            "--connect",
            f"tcp/127.0.0.1:{self.port}",
            *extra,
        )


async def _leader(clock: Clock) -> AsyncIterator[Leader]:
    port = free_port()
    keys = RunKeys(f"t{uuid.uuid4().hex[:8]}")
    async with ZenohNode(SessionConfig(listen=(f"tcp/127.0.0.1:{port}",)), clock) as node:
        stamper = Stamper("leader", clock.now_ns)
        serve_time(node, keys.time("leader"), clock, stamper)
        yield Leader(node, keys, port, clock, stamper)


@pytest.fixture
async def leader() -> AsyncIterator[Leader]:
    async for value in _leader(WallClock()):
        yield value


@pytest.fixture
async def sim_leader() -> AsyncIterator[Leader]:
    async for value in _leader(SimClock()):
        yield value


def _actions(clock: Clock, *spec: tuple[str, float, dict[str, float]]) -> list[PlanAction]:
    now = clock.now_ns()
    return [
        PlanAction(command=c, execute_at=to_datetime(now + round(dt * 1e9)), params=p)
        for c, dt, p in spec
    ]


async def _ready(leader: Leader, peer: PeerProcess) -> None:
    await peer.wait_for("ready")
    await asyncio.sleep(0.3)  # let the peer's declarations reach the router side


async def test_plan_executes_on_the_same_tick_in_sim_time(sim_leader: Leader) -> None:
    """Sim time: the follower process fires each action on the very tick the leader does."""
    leader = sim_leader
    clock = leader.clock
    assert isinstance(clock, SimClock)
    ticks = leader.node.publisher(leader.keys.sim_clock)
    tick = 0
    leader_ticks: list[int] = []

    async def run_clock(until_tick: int) -> None:
        nonlocal tick
        while tick < until_tick:
            tick += 1
            clock.advance_to(clock.now_ns() + TICK_NS)
            ticks.put(SimClockTick(**leader.stamper.header(), tick=tick, sim_ns=clock.now_ns()))
            await asyncio.sleep(0.001)

    async with leader.peer("--clock", "sim") as peer:
        await _ready(leader, peer)
        await run_clock(20)
        base = clock.now_ns()
        due = [base + n * TICK_NS for n in (50, 77, 120)]  # on tick boundaries
        actions = [
            PlanAction(command=c, execute_at=to_datetime(t), params=p)
            for (c, p), t in zip(
                [("stand", {}), ("walk", {"steps": 7.0}), ("stop", {})], due, strict=True
            )
        ]
        executor = PlanExecutor(clock, lambda _a: leader_ticks.append(tick))
        plan = build_plan(leader.stamper, "sim-plan", actions)
        replies = leader.node.subscribe(leader.keys.ack("follower"), PlanAck | PlanNack)
        clocking = asyncio.create_task(run_clock(10_000))
        await asyncio.to_thread(
            agree_plan, plan, leader.node.publisher(leader.keys.plan("leader")), replies.inbox
        )
        executor.accept(plan)
        await executor.wait_finished()
        for _ in range(3):
            await peer.wait_for("fired", timeout_s=10)
        clocking.cancel()
    peer_ticks = [e["tick"] for e in peer.of_kind("fired")]
    expected = [20 + n for n in (50, 77, 120)]
    assert leader_ticks == expected
    assert peer_ticks == expected


async def test_plan_executes_within_2ms_in_real_time_across_offset_clocks(leader: Leader) -> None:
    """Wall time, follower clock off by 250 ms: it estimates the offset, schedules in the
    leader's time base, and fires within 2 ms of the leader."""
    leader_fired: list[int] = []
    async with leader.peer("--clock-offset-ms", "250", "--sync-offset") as peer:
        await _ready(leader, peer)
        offset = await peer.wait_for("offset")
        assert abs(offset["offset_ns"] + 250e6) < 1e6
        actions = _actions(
            leader.clock, ("stand", 0.6, {}), ("grasp", 0.8, {}), ("lift", 1.0, {"height_m": 0.1})
        )
        plan = build_plan(leader.stamper, "rt-plan", actions)
        replies = leader.node.subscribe(leader.keys.ack("follower"), PlanAck | PlanNack)
        executor = PlanExecutor(leader.clock, lambda _a: leader_fired.append(leader.clock.now_ns()))
        await asyncio.to_thread(
            agree_plan, plan, leader.node.publisher(leader.keys.plan("leader")), replies.inbox
        )
        executor.accept(plan)
        await executor.wait_finished()
        for _ in range(3):
            await peer.wait_for("fired")
    peer_fired = [e["fired_ns"] for e in peer.of_kind("fired")]
    due = [from_datetime(a.execute_at) for a in actions]
    assert len(peer_fired) == len(leader_fired) == 3
    for ours, theirs, when in zip(leader_fired, peer_fired, due, strict=True):
        assert abs(ours - theirs) < 2e6, (ours - theirs) / 1e6
        assert 0 <= ours - when < 2e6


async def test_bad_plan_is_nacked_with_its_reasons(leader: Leader) -> None:
    async with leader.peer() as peer:
        await _ready(leader, peer)
        actions = _actions(leader.clock, ("dance", 1.0, {}), ("lift", 0.5, {"height_m": 2.0}))
        plan = build_plan(leader.stamper, "bad-plan", actions)
        replies = leader.node.subscribe(leader.keys.ack("follower"), PlanAck | PlanNack)
        with pytest.raises(PlanRejectedError) as refused:
            await asyncio.to_thread(
                agree_plan, plan, leader.node.publisher(leader.keys.plan("leader")), replies.inbox
            )
    reasons = " | ".join(refused.value.reasons)
    assert "action 0 (dance): unknown command" in reasons
    assert "action 1 (lift): height_m = 2.0 outside" in reasons
    assert "strictly increase" in reasons
    assert not peer.of_kind("fired")


async def test_lost_acks_are_retried_and_the_plan_runs_once(leader: Leader) -> None:
    """The follower's acks are dropped for its first 1.5 s: the leader re-sends until one
    gets through; the follower re-acks without scheduling the plan twice."""
    async with leader.peer("--ack-partition-s", "1.5") as peer:
        await _ready(leader, peer)
        actions = _actions(leader.clock, ("stand", 2.5, {}), ("stop", 2.8, {}))
        plan = build_plan(leader.stamper, "retry-plan", actions)
        replies = leader.node.subscribe(leader.keys.ack("follower"), PlanAck | PlanNack)
        ack = await asyncio.to_thread(
            agree_plan,
            plan,
            leader.node.publisher(leader.keys.plan("leader")),
            replies.inbox,
            retry_s=0.2,
            deadline_s=4.0,
        )
        assert ack.digest == plan.digest
        for _ in range(2):
            await peer.wait_for("fired")
    stats = peer.of_kind("stats")[0]
    assert stats["ack_link"]["dropped"] >= 2
    assert len(peer.of_kind("verdict")) == 1
    assert [e["command"] for e in peer.of_kind("fired")] == ["stand", "stop"]


async def test_amended_tail_replaces_what_follows_replace_from(leader: Leader) -> None:
    async with leader.peer() as peer:
        await _ready(leader, peer)
        publisher = leader.node.publisher(leader.keys.plan("leader"))
        replies = leader.node.subscribe(leader.keys.ack("follower"), PlanAck | PlanNack)
        first = _actions(
            leader.clock, ("stand", 0.8, {}), ("walk", 1.4, {"steps": 6.0}), ("stop", 1.8, {})
        )
        original = build_plan(leader.stamper, "plan-a", first)
        await asyncio.to_thread(agree_plan, original, publisher, replies.inbox)
        cut = first[0].execute_at + timedelta(seconds=0.3)
        tail = [
            PlanAction(
                command="walk", execute_at=cut + timedelta(seconds=0.2), params={"steps": 3.0}
            ),
            PlanAction(command="place", execute_at=cut + timedelta(seconds=0.5)),
        ]
        amendment = build_plan(leader.stamper, "plan-b", tail, amends="plan-a", replace_from=cut)
        await asyncio.to_thread(agree_plan, amendment, publisher, replies.inbox)
        for _ in range(3):
            await peer.wait_for("fired")
        await asyncio.sleep(0.6)  # past the original plan's stop
    fired = peer.of_kind("fired")
    assert [e["command"] for e in fired] == ["stand", "walk", "place"]
    assert fired[1]["due_ns"] == from_datetime(tail[0].execute_at)


async def test_injected_clock_offset_is_recovered_within_1ms(leader: Leader) -> None:
    async with leader.peer("--clock-offset-ms", "250") as peer:
        await _ready(leader, peer)
        sample = await estimate_offset(
            leader.node, leader.keys.time("follower"), leader.clock, leader.stamper
        )
    assert abs(sample.offset_ns - 250e6) < 1e6
    assert sample.delay_ns < 2e6


async def test_garbage_on_every_key_is_counted_and_the_peer_keeps_working(
    leader: Leader,
) -> None:
    """Garbage bytes, a wrong type, an unknown field, NaN, an out-of-range value and a wrong
    schema version on each key the follower reads: all rejected and counted; a plan after
    them is still acked; SIGTERM then stops the process within 2 s."""
    keys = leader.keys
    header = leader.stamper.header
    wrong_type = encode(PlanAck(**header(), plan_id="x", digest="0" * 64))  # read on no key here
    bad_payloads = [
        b"\x00\xffnot msgpack",
        b"",
        wrong_type,
        msgspec.msgpack.encode({"type": "Plan", "sender": "x", "seq": 0, "sent_ns": 0, "bogus": 1}),
        msgspec.msgpack.encode(
            {
                "type": "RobotState",
                "sender": "leader",
                "seq": 0,
                "sent_ns": 0,
                "tick": 1,
                "com_x": [float("nan"), 0, 0],
                "com_y": [0, 0, 0],
                "zmp_measured": [0, 0],
                "zmp_reference": [0, 0],
                "support": "double",
            }
        ),
        msgspec.msgpack.encode(
            {
                "type": "SimClockTick",
                "sender": "simhost",
                "seq": 0,
                "sent_ns": 0,
                "tick": -5,
                "sim_ns": 0,
            }
        ),
        msgspec.msgpack.encode(
            {
                "type": "Heartbeat",
                "sender": "leader",
                "seq": 0,
                "sent_ns": 0,
                "role": "leader",
                "status": "ready",
                "schema": 2,
            }
        ),
    ]
    targets = [
        keys.plan("leader"),
        keys.state("leader"),
        keys.cmd("follower"),
        keys.sensors("follower"),
        keys.sim_world,
        keys.sim_clock,
        keys.heartbeat("leader"),
    ]
    async with leader.peer() as peer:
        await _ready(leader, peer)
        for key in targets:
            publisher = leader.node.publisher(key)
            for payload in bad_payloads:
                publisher.put_raw(payload)
        await asyncio.sleep(0.3)
        actions = _actions(leader.clock, ("stand", 0.5, {}))
        plan = build_plan(leader.stamper, "after-garbage", actions)
        replies = leader.node.subscribe(keys.ack("follower"), PlanAck | PlanNack)
        await asyncio.to_thread(
            agree_plan, plan, leader.node.publisher(keys.plan("leader")), replies.inbox
        )
        await peer.wait_for("fired")
        status = await peer.stop()
        # the leader's own readers (acks, the follower's state) are just as strict
        follower_state = leader.node.subscribe(keys.state("follower"), RobotState)
        await asyncio.sleep(0.2)
        for key in (keys.ack("follower"), keys.state("follower")):
            publisher = leader.node.publisher(key)
            for payload in bad_payloads:
                publisher.put_raw(payload)
        await asyncio.sleep(0.3)
        assert follower_state.received == 0
    assert status == 0
    assert peer.exit_seconds is not None and peer.exit_seconds < 2.0
    rejections = peer.of_kind("stats")[0]["rejections"]
    for key in targets:
        assert rejections.get(key) == len(bad_payloads), (key, rejections)
    ours = leader.node.rejections.counts
    # on the ack key the stray PlanAck is a valid message (for no plan of ours): 1 fewer
    assert ours[keys.ack("follower")] == len(bad_payloads) - 1
    # the RobotState with NaN is rejected; nothing else on that key is a RobotState
    assert ours[keys.state("follower")] == len(bad_payloads)


async def test_no_follower_means_a_timeout_that_says_what_to_check(leader: Leader) -> None:
    """Nobody answers: the leader gives up at the deadline with a clear error."""
    plan = build_plan(leader.stamper, "lonely", _actions(leader.clock, ("stand", 5.0, {})))
    replies = leader.node.subscribe(leader.keys.ack("follower"), PlanAck | PlanNack)
    with pytest.raises(PlanTimeoutError, match="is the follower running"):
        await asyncio.to_thread(
            agree_plan,
            plan,
            leader.node.publisher(leader.keys.plan("leader")),
            replies.inbox,
            retry_s=0.1,
            deadline_s=0.5,
        )
