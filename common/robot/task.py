"""The transport task as a consensus plan: stand, grasp, lift, walk the footsteps, place,
release, stand (section 4.1, Fig. 8); without the stretcher (`[task] carry = false`) stand,
walk, stand."""

from __future__ import annotations

from common.clock import from_datetime, to_datetime
from common.control.gait import GaitPlan
from common.protocol.messages import PlanAction
from common.scenario.schema import TaskSettings

_NS = 1_000_000_000


def task_actions(
    start_ns: int, timing: TaskSettings, gait: GaitPlan, load_kg: float
) -> list[PlanAction]:
    """The plan's actions, each `after` the previous one, from start_ns + lead; the lift takes
    up `load_kg` in each robot's hands (its share of the stretcher)."""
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
    for command, after_s, params in rows:
        t += round(after_s * _NS)
        actions.append(PlanAction(command=command, execute_at=to_datetime(t), params=params))
    return actions


def task_end_ns(actions: list[PlanAction]) -> int:
    """When the last action's duration runs out."""
    last = actions[-1]
    return from_datetime(last.execute_at) + round(last.params.get("duration_s", 0.0) * _NS)
