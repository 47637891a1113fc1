"""The transport task as a consensus plan: stand, grasp, lift, walk the footsteps, place,
release, stand (section 4.1, Fig. 8); without the stretcher (`[task] carry = false`) stand,
walk, stand."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from common.clock import from_datetime, to_datetime
from common.control.gait import Foot, Footstep, GaitPlan
from common.protocol.messages import PlanAction, PlannedStep

if TYPE_CHECKING:  # the scenario's loader imports this module: no cycle at run time
    from common.scenario.schema import TaskSettings

STEP_TOLERANCE = 1e-9
"""How far (m, rad) a carried footstep may differ from the one a robot derives itself."""

_NS = 1_000_000_000


def task_actions(
    start_ns: int,
    timing: TaskSettings,
    gait: GaitPlan,
    load_kg: float,
    walks: Mapping[str, GaitPlan] | None = None,
) -> list[PlanAction]:
    """The plan's actions, each `after` the previous one, from start_ns + lead; the lift takes
    up `load_kg` in each robot's hands (its share of the stretcher); the walk carries the
    footsteps of `walks` (by role, each in its robot's frame)."""
    rows: list[tuple[str, float, dict[str, float]]] = [
        ("stand", timing.lead_s, {}),
        ("grasp", timing.settle_s, {"duration_s": timing.grasp_s}),
        (
            "lift",
            timing.grasp_s,
            {
                "height_m": timing.lift_height_m,
                "duration_s": timing.lift_s,
                "load_kg": load_kg,
            },
        ),
        (
            "walk",
            timing.lift_s,
            {"steps": float(len(gait.footsteps)), "step_s": gait.timing.step_s},
        ),
        (
            "place",
            gait.duration_s,
            {"height_m": timing.lift_height_m, "duration_s": timing.place_s},
        ),
        ("release", timing.place_s, {"duration_s": timing.release_s}),
        ("stand", timing.release_s, {"duration_s": timing.final_stand_s}),
    ]
    if not timing.carry:  # walking alone: stand, walk, stand
        walk, final = rows[3], rows[6]
        rows = [rows[0], (walk[0], timing.settle_s, walk[2]), (final[0], gait.duration_s, final[2])]
    t = start_ns
    actions = []
    carried = {role: planned_steps(walk) for role, walk in (walks or {}).items()}
    for command, after_s, params in rows:
        t += round(after_s * _NS)
        extra = {"walks": carried} if command == "walk" and carried else {}
        actions.append(
            PlanAction(command=command, execute_at=to_datetime(t), params=params, **extra)
        )
    return actions


APPROACH_COMMANDS = ("approach", "ready")
"""The approach's actions (`[approach]`), ahead of the task's in the plan."""


APPROACH_LEAD_S = 0.1
"""The plan's `approach` this long after its start: the whole budget is the approach's (the
follower takes actions due at least 0.05 s after it validates them, at the same sim time)."""


def approach_actions(start_ns: int, budget_s: float) -> list[PlanAction]:
    """The approach's plan rows: `approach` (look, walk to the grasp pose) APPROACH_LEAD_S
    after start_ns, and `ready` budget_s after start_ns, the hand-over to the task (each robot
    then stands at its grasp pose, the follower having said so, or both stop)."""
    return [
        PlanAction(
            command="approach",
            execute_at=to_datetime(start_ns + round(APPROACH_LEAD_S * _NS)),
            params={"budget_s": budget_s},
        ),
        PlanAction(command="ready", execute_at=to_datetime(start_ns + round(budget_s * _NS))),
    ]


def task_part(actions: list[PlanAction]) -> list[PlanAction]:
    """A plan's actions without the approach's: the task's own."""
    return [a for a in actions if a.command not in APPROACH_COMMANDS]


def approach_disagreements(actions: list[PlanAction], budget_s: float | None) -> list[str]:
    """Where a plan's approach differs from the robot's own scenario (`budget_s`: its
    `[approach] budget_s`, None without an approach): the world closes the hands when the
    scenario says, so the hand-over must come when it does."""
    rows = {a.command: a for a in actions if a.command in APPROACH_COMMANDS}
    if budget_s is None:
        return [f"{c}: this robot's scenario has no [approach]" for c in sorted(rows)]
    if set(rows) != set(APPROACH_COMMANDS):
        return ["the plan has no approach (approach, ready); this robot's scenario has one"]
    carried = rows["approach"].params.get("budget_s")
    if carried is None or abs(carried - budget_s) > STEP_TOLERANCE:
        return [f"approach: budget_s = {carried}, this robot's scenario says {budget_s}"]
    return []


def planned_steps(gait: GaitPlan) -> list[PlannedStep]:
    """A walk's given footsteps (its closing step is the gait's own) as the plan carries them."""
    return [
        PlannedStep(step.foot.value, step.x_m, step.y_m, step.heading_rad)
        for step in gait.given_footsteps
    ]


def walk_of(actions: list[PlanAction], role: str, own: GaitPlan) -> GaitPlan:
    """A robot's walk as the agreed plan carries it: its footsteps from the plan's walk, the
    rest (start, timing, stance) its own gait's; its own gait when the plan carries none."""
    walk = next((a for a in actions if a.command == "walk"), None)
    if walk is None or role not in walk.walks:
        return own
    steps = [Footstep(Foot(s.foot), s.x_m, s.y_m, s.heading_rad) for s in walk.walks[role]]
    return GaitPlan(
        own.start_zmp_m, steps, own.timing, own.stance_width_m, own.zmp_inset_m, own.close
    )


def walk_disagreements(actions: list[PlanAction], walks: Mapping[str, GaitPlan]) -> list[str]:
    """Where a plan's walk differs from the walks a robot derives itself (by role): one
    reason per robot's walk; [] when they agree to STEP_TOLERANCE (or it carries none)."""
    walk = next((a for a in actions if a.command == "walk"), None)
    if walk is None or not walk.walks:
        return []
    problems = []
    for role, gait in walks.items():
        carried, own = walk.walks.get(role), planned_steps(gait)
        if carried is None:
            problems.append(f"walk: the plan carries no footsteps for the {role}")
            continue
        if len(carried) != len(own):
            problems.append(
                f"walk: the {role}'s {len(carried)} footsteps, not the {len(own)} of the formation"
            )
            continue
        for i, (a, b) in enumerate(zip(carried, own, strict=True)):
            far = max(abs(a.x_m - b.x_m), abs(a.y_m - b.y_m), abs(a.heading_rad - b.heading_rad))
            if a.foot != b.foot or far > STEP_TOLERANCE:
                problems.append(
                    f"walk: the {role}'s footstep {i} is {a.foot} ({a.x_m:.4f}, {a.y_m:.4f}, "
                    f"{a.heading_rad:.4f} rad), the formation gives {b.foot} ({b.x_m:.4f}, "
                    f"{b.y_m:.4f}, {b.heading_rad:.4f} rad)"
                )
                break
    return problems


def task_end_ns(actions: list[PlanAction]) -> int:
    """When the last action's duration runs out."""
    last = actions[-1]
    return from_datetime(last.execute_at) + round(last.params.get("duration_s", 0.0) * _NS)
