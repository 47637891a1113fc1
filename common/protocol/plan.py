"""The consensus plan (Table 3): build, digest, validate, schedule, amend.

The leader compiles the task into an array of (command, execute_at, params), sends it with an id
and a digest, and both robots execute each action at its time. The follower validates first
and answers ack or nack with every reason. A later plan may replace the tail of the current one
from a time on. An action whose time has already passed is refused, never run late.
"""

from __future__ import annotations

import asyncio
import hashlib
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime

import msgspec

from common.clock import Clock, from_datetime
from common.errors import TandemError
from common.protocol.codec import Stamper
from common.protocol.messages import Plan, PlanAck, PlanAction, PlanNack

log = logging.getLogger("tandem.plan")

_NS = 1_000_000_000


@dataclass(frozen=True)
class CommandSpec:
    """A command's parameters: name → (min, max), and which of them must be given."""

    params: dict[str, tuple[float, float]] = field(default_factory=dict)
    required: frozenset[str] = frozenset()


COMMANDS: dict[str, CommandSpec] = {
    "stand": CommandSpec({"duration_s": (0.0, 600.0)}),
    "grasp": CommandSpec({"duration_s": (0.1, 30.0)}),
    "lift": CommandSpec(
        {"height_m": (0.0, 0.3), "duration_s": (0.1, 30.0), "load_kg": (0.0, 5.0)},
        frozenset({"height_m"}),
    ),
    "walk": CommandSpec({"steps": (1.0, 256.0), "step_s": (0.2, 5.0)}, frozenset({"steps"})),
    "place": CommandSpec({"height_m": (0.0, 0.3), "duration_s": (0.1, 30.0)}),
    "release": CommandSpec({"duration_s": (0.1, 30.0)}),
    "stop": CommandSpec(),
    "approach": CommandSpec({"budget_s": (1.0, 600.0)}, frozenset({"budget_s"})),
    "ready": CommandSpec(),
}
"""What a robot knows how to do; anything else in a plan is a reason to refuse it."""


class PlanError(TandemError):
    """A plan could not be built or agreed."""


class PlanRejectedError(PlanError):
    """The follower refused the plan; carries its reasons."""

    def __init__(self, plan_id: str, reasons: list[str]) -> None:
        self.plan_id = plan_id
        self.reasons = reasons
        super().__init__(f"plan {plan_id} refused by the follower: " + "; ".join(reasons))


class PlanTimeoutError(PlanError):
    """No ack came before the deadline."""


def plan_digest(
    plan_id: str, actions: list[PlanAction], amends: str | None, replace_from: datetime | None
) -> str:
    """sha256 (hex) of the canonical msgpack of everything both robots must agree on."""
    canonical = msgspec.msgpack.encode([plan_id, amends, replace_from, actions], order="sorted")
    return hashlib.sha256(canonical).hexdigest()


def build_plan(
    stamper: Stamper,
    plan_id: str,
    actions: list[PlanAction],
    amends: str | None = None,
    replace_from: datetime | None = None,
) -> Plan:
    """A plan message with its digest."""
    return Plan(
        **stamper.header(),
        plan_id=plan_id,
        digest=plan_digest(plan_id, actions, amends, replace_from),
        actions=actions,
        amends=amends,
        replace_from=replace_from,
    )


def validate_plan(
    plan: Plan, now_ns: int, min_lead_s: float, current_plan_id: str | None = None
) -> list[str]:
    """Every problem with a plan, each naming its action; [] when it can be executed."""
    problems: list[str] = []
    if plan.digest != plan_digest(plan.plan_id, plan.actions, plan.amends, plan.replace_from):
        problems.append("digest does not match the plan's content")
    earliest = now_ns + round(min_lead_s * _NS)
    if plan.amends is not None:
        if plan.amends != current_plan_id:
            problems.append(
                f"amends plan {plan.amends!r}, but the current plan is {current_plan_id!r}"
            )
        if plan.replace_from is None:
            problems.append("an amendment needs replace_from")
        elif from_datetime(plan.replace_from) < earliest:
            problems.append(f"replace_from {plan.replace_from.isoformat()} is not far enough ahead")
    elif not plan.actions:
        problems.append("the plan has no actions")
    previous: datetime | None = None
    for i, action in enumerate(plan.actions):
        where = f"action {i} ({action.command})"
        spec = COMMANDS.get(action.command)
        if spec is None:
            problems.append(f"{where}: unknown command; known: {', '.join(sorted(COMMANDS))}")
        else:
            for name, value in action.params.items():
                if name not in spec.params:
                    problems.append(f"{where}: unknown parameter {name!r}")
                    continue
                low, high = spec.params[name]
                if not low <= value <= high:
                    problems.append(f"{where}: {name} = {value} outside [{low}, {high}]")
            for name in sorted(spec.required - set(action.params)):
                problems.append(f"{where}: missing parameter {name!r}")
        at_ns = from_datetime(action.execute_at)
        if at_ns < earliest:
            problems.append(
                f"{where}: executes at {action.execute_at.isoformat()}, less than {min_lead_s} s "
                "from now (already past or too soon)"
            )
        if previous is not None and action.execute_at <= previous:
            problems.append(f"{where}: execution times must strictly increase")
        if plan.replace_from is not None and action.execute_at < plan.replace_from:
            problems.append(f"{where}: before replace_from")
        previous = action.execute_at
    return problems


@dataclass(frozen=True)
class Fired:
    """An action that ran: when it was due and when it fired (clock ns)."""

    action: PlanAction
    due_ns: int
    fired_ns: int


@dataclass(frozen=True)
class Refused:
    action: PlanAction
    reason: str


class PlanExecutor:
    """Fires each action of the agreed plan at its time on a clock; refuses what is past.

    `on_action` runs in the event loop at the action's time and must not block.
    """

    def __init__(
        self,
        clock: Clock,
        on_action: Callable[[PlanAction], None],
        late_tolerance_s: float = 0.010,
        polled: bool = False,
    ) -> None:
        self.clock = clock
        self.on_action = on_action
        self.late_tolerance_ns = round(late_tolerance_s * _NS)
        self.plan_id: str | None = None
        self.digest: str | None = None
        self.actions: list[PlanAction] = []
        self.fired: list[Fired] = []
        self.refused: list[Refused] = []
        self.polled = polled  # fired by poll() from a tick loop, not by a task
        self._task: asyncio.Task[None] | None = None
        self._next_due: tuple[tuple[object, int, int], int | None] | None = None  # poll's

    def accept(self, plan: Plan) -> None:
        """Take a validated plan: a new one replaces everything, an amendment the tail; a
        task fires the actions on the clock (unless polled)."""
        self.accept_polled(plan)
        if not self.polled:
            self._restart()

    def _restart(self) -> None:
        if self._task is not None:
            self._task.cancel()
        self._task = asyncio.get_running_loop().create_task(self._run(), name="plan-executor")

    @property
    def pending(self) -> list[PlanAction]:
        done = {id(f.action) for f in self.fired} | {id(r.action) for r in self.refused}
        return [a for a in self.actions if id(a) not in done]

    @property
    def finished(self) -> bool:
        return not self.pending

    def _fire_or_refuse(self, action: PlanAction, now_ns: int) -> None:
        """Fire an action that is due now; refuse one whose time went by beyond tolerance."""
        due = from_datetime(action.execute_at)
        if now_ns - due > self.late_tolerance_ns:
            self._refuse(action, f"due {(now_ns - due) / 1e6:.1f} ms ago: not run late")
            return
        self.fired.append(Fired(action, due, now_ns))
        self.on_action(action)

    async def _run(self) -> None:
        for action in self.pending:
            due = from_datetime(action.execute_at)
            if self.clock.now_ns() - due <= self.late_tolerance_ns:
                await self.clock.sleep_until(due)
            self._fire_or_refuse(action, self.clock.now_ns())

    def accept_polled(self, plan: Plan) -> None:
        """Take a validated plan to be fired by poll() (tick-driven processes), no task."""
        if self._task is not None:
            self._task.cancel()
            self._task = None
        if plan.amends is None:
            self.actions = list(plan.actions)
        else:
            assert plan.replace_from is not None
            cut = plan.replace_from
            self.actions = [a for a in self.actions if a.execute_at < cut] + list(plan.actions)
        self.plan_id, self.digest = plan.plan_id, plan.digest

    def poll(self, now_ns: int) -> None:
        """Fire (or refuse) every pending action due by now_ns, in order, right away."""
        due = self._first_due_ns()
        if due is None or due > now_ns:
            return
        for action in self.pending:
            if from_datetime(action.execute_at) > now_ns:
                break
            self._fire_or_refuse(action, now_ns)

    def _first_due_ns(self) -> int | None:
        """When the first pending action is due (None: none is), kept until the actions, the
        fired or the refused change (a tick loop polls every tick)."""
        state = (self.actions, len(self.fired), len(self.refused))
        kept = self._next_due
        if kept is None or kept[0][0] is not state[0] or kept[0][1:] != state[1:]:
            pending = self.pending
            kept = self._next_due = (
                state,
                from_datetime(pending[0].execute_at) if pending else None,
            )
        return kept[1]

    def _refuse(self, action: PlanAction, reason: str) -> None:
        log.error("refused %s at %s: %s", action.command, action.execute_at.isoformat(), reason)
        self.refused.append(Refused(action, reason))

    async def wait_finished(self) -> None:
        """Until every action has fired or been refused (amendments included)."""
        while (task := self._task) is not None:
            await asyncio.wait({task})
            if task is self._task:
                return

    def clear_pending(self) -> None:
        """Drop every action not yet fired or refused (a safety stop)."""
        self.actions = [f.action for f in self.fired] + [r.action for r in self.refused]

    def stop(self) -> None:
        """Cancel whatever has not fired."""
        if self._task is not None:
            self._task.cancel()
            self._task = None


def ack_for(stamper: Stamper, plan: Plan) -> PlanAck:
    return PlanAck(**stamper.header(), plan_id=plan.plan_id, digest=plan.digest)


def nack_for(stamper: Stamper, plan: Plan, reasons: list[str]) -> PlanNack:
    return PlanNack(**stamper.header(), plan_id=plan.plan_id, reasons=reasons[:64])
