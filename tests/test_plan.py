"""The consensus plan: digest, validation, and execution on a clock (sim time)."""

from __future__ import annotations

import asyncio
from datetime import timedelta

from common.clock import SimClock, from_datetime, to_datetime
from common.protocol.codec import Stamper
from common.protocol.messages import PlanAction
from common.protocol.plan import PlanExecutor, build_plan, plan_digest, validate_plan

MS = 1_000_000


def _action(clock: SimClock, command: str, after_ms: int, **params: float) -> PlanAction:
    return PlanAction(
        command=command, execute_at=to_datetime(clock.now_ns() + after_ms * MS), params=params
    )


def _stamper(clock: SimClock) -> Stamper:
    return Stamper("leader", clock.now_ns)


def test_digest_covers_content_and_is_stable() -> None:
    clock = SimClock()
    actions = [_action(clock, "stand", 100), _action(clock, "walk", 200, steps=6)]
    assert plan_digest("p", actions, None, None) == plan_digest("p", list(actions), None, None)
    changed = [actions[0], _action(clock, "walk", 200, steps=7)]
    assert plan_digest("p", actions, None, None) != plan_digest("p", changed, None, None)
    assert plan_digest("p", actions, None, None) != plan_digest("q", actions, None, None)


def test_valid_plan_has_no_problems() -> None:
    clock = SimClock()
    plan = build_plan(
        _stamper(clock),
        "p",
        [_action(clock, "stand", 100), _action(clock, "lift", 300, height_m=0.1)],
    )
    assert validate_plan(plan, clock.now_ns(), 0.05) == []


def test_every_problem_is_named() -> None:
    clock = SimClock(start_ns=from_datetime(to_datetime(10**18)))
    actions = [
        _action(clock, "lift", 10),  # too soon; missing height_m
        _action(clock, "teleport", 200),
        _action(clock, "walk", 150, steps=3, speed=2),  # earlier than the previous; unknown param
    ]
    plan = build_plan(_stamper(clock), "p", actions)
    problems = validate_plan(plan, clock.now_ns(), 0.05)
    joined = " | ".join(problems)
    assert "action 0 (lift): executes at" in joined and "too soon" in joined
    assert "action 0 (lift): missing parameter 'height_m'" in joined
    assert "action 1 (teleport): unknown command" in joined
    assert "action 2 (walk): unknown parameter 'speed'" in joined
    assert "action 2 (walk): execution times must strictly increase" in joined


def test_tampered_plan_fails_its_digest() -> None:
    clock = SimClock()
    plan = build_plan(_stamper(clock), "p", [_action(clock, "stand", 100)])
    tampered = build_plan(_stamper(clock), "p", [_action(clock, "stop", 100)])
    forged = type(plan)(
        **{**{f: getattr(plan, f) for f in plan.__struct_fields__}, "actions": tampered.actions}
    )
    assert "digest does not match the plan's content" in validate_plan(forged, clock.now_ns(), 0.0)


def test_amendment_must_name_the_current_plan() -> None:
    clock = SimClock()
    cut = to_datetime(clock.now_ns() + 500 * MS)
    amendment = build_plan(
        _stamper(clock), "b", [_action(clock, "stop", 600)], amends="a", replace_from=cut
    )
    assert validate_plan(amendment, clock.now_ns(), 0.05, current_plan_id="a") == []
    problems = validate_plan(amendment, clock.now_ns(), 0.05, current_plan_id="z")
    assert any("current plan is 'z'" in p for p in problems)


async def test_executor_fires_on_time_and_refuses_what_is_past() -> None:
    """Each action fires when the clock reaches it; one whose time went by while the clock
    jumped (a stalled process) is refused, not run late."""
    clock = SimClock(start_ns=0)
    fired: list[str] = []
    executor = PlanExecutor(clock, lambda a: fired.append(a.command), late_tolerance_s=0.01)
    plan = build_plan(
        _stamper(clock),
        "p",
        [
            _action(clock, "stand", 100),
            _action(clock, "walk", 200, steps=2),
            _action(clock, "stop", 300),
        ],
    )
    executor.accept(plan)
    await asyncio.sleep(0)
    clock.advance_to(100 * MS)
    await asyncio.sleep(0)
    assert fired == ["stand"]
    clock.advance_to(250 * MS)  # walk's time went by 50 ms ago
    await asyncio.sleep(0)
    clock.advance_to(300 * MS)
    await executor.wait_finished()
    assert fired == ["stand", "stop"]
    assert [r.action.command for r in executor.refused] == ["walk"]
    assert "not run late" in executor.refused[0].reason
    assert executor.fired[0].fired_ns == executor.fired[0].due_ns == 100 * MS


async def test_amendment_replaces_the_tail_only() -> None:
    clock = SimClock(start_ns=0)
    fired: list[tuple[str, int]] = []
    executor = PlanExecutor(clock, lambda a: fired.append((a.command, clock.now_ns() // MS)))
    first = build_plan(
        _stamper(clock),
        "a",
        [
            _action(clock, "stand", 100),
            _action(clock, "walk", 300, steps=4),
            _action(clock, "stop", 500),
        ],
    )
    executor.accept(first)
    await asyncio.sleep(0)
    for t in (100, 150):
        clock.advance_to(t * MS)
        await asyncio.sleep(0)
    cut = to_datetime(200 * MS)
    tail = [
        PlanAction(
            command="walk", execute_at=cut + timedelta(milliseconds=200), params={"steps": 2}
        ),
        PlanAction(command="place", execute_at=cut + timedelta(milliseconds=400)),
    ]
    executor.accept(build_plan(_stamper(clock), "b", tail, amends="a", replace_from=cut))
    for t in range(200, 800, 50):
        clock.advance_to(t * MS)
        await asyncio.sleep(0)
    await executor.wait_finished()
    assert fired == [("stand", 100), ("walk", 400), ("place", 600)]
