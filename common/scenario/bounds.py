"""What NAO and its world allow a scenario (docs/nao.md has the facts and their sources): each
bound broken is named by its field with what is allowed, as the loader names every problem."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from common.clock import from_datetime
from common.control.gait import GaitPlan
from common.control.step_limits import LIMIT_TOLERANCE, StepLimits, step_between, walk_steps
from common.robot import nao
from common.robot.body import COM_IN_TORSO
from common.robot.task import task_end_ns
from common.scenario import schema

if TYPE_CHECKING:
    from common.scenario.load import Scenario

HEADING_LIMIT_DEG = 180.0
"""A heading is a pose's, −180° … 180°: a foot or a robot turned further is the same pose."""

STEP_HEIGHT_MAX_M = 0.04
"""NAOqi's StepHeight range tops out at 0.04 m (docs/nao.md, Footstep limits)."""

_ANKLE_ROLL = nao.joint_limit(nao.Side.LEFT, "AnkleRoll")
ANKLE_ROLL_INWARD_RAD = min(-_ANKLE_ROLL.low, _ANKLE_ROLL.high)
"""AnkleRoll's smaller limit (0.3978 rad): the two soles stay flat on a floor tilted across
them no further (one foot rolls each way), and a walk that turns may face any way on it."""

FSR_SPAN_M = min(
    max(p[i] for p in nao.FSR_LEFT.values()) - min(p[i] for p in nao.FSR_LEFT.values())
    for i in (0, 1)
)
"""The FSRs' narrower span (lateral, 0.053 m): a centre of pressure read from them lies
between them, so its error is never wider than that."""

LEG_SPAN_M = 2 * (nao.THIGH_LENGTH + nao.TIBIA_LENGTH) + 2 * nao.HIP_OFFSET_Y
"""The farthest two NAO ankles can be apart (0.506 m): both legs straight out from hips
0.1 m apart. A straight walk is not held to NAOqi's step limits (the suite walks 9 cm steps),
but no step of a NAO is longer than this."""

DCM_CYCLE_S = 0.01
"""NAO's DCM reads its sensors and takes commands every 10 ms (docs/nao.md, Hardware timing):
no control period of a NAO is shorter."""

STRAIGHT_COM_HEIGHT_M = (
    nao.FOOT_HEIGHT + nao.TIBIA_LENGTH + nao.THIGH_LENGTH + nao.HIP_OFFSET_Z + COM_IN_TORSO[2]
)
"""NAO's CoM height with straight legs (0.2976 m, docs/nao.md): the highest a model's CoM
can be put."""

BATTERY_S = 90 * 60.0
"""NAO's autonomy in active use, 90 min (docs/nao.md, Battery): a plan longer than this
outlasts the robots."""


def settings_problems(settings: schema.ScenarioFile) -> list[str]:
    """Every bound the settings alone break: headings, the stance, the floor, the FSRs, the
    formation."""
    return [
        *_heading_problems(settings.gait, settings.formation),
        *_stance_problems(settings.gait),
        *_floor_problems(settings.world),
        *_formation_problems(settings.formation, settings.gait),
        *_model_problems(settings.model),
        *_safety_problems(settings.safety, settings.gait, settings.model),
    ]


def _safety_problems(
    safety: schema.SafetySettings, g: schema.GaitSettings, model: schema.ModelSettings
) -> list[str]:
    """A peer silent, or its newest state old, for longer than a stride (two steps: each robot
    has moved both feet) is caught within it: the pair walks in lockstep, and past that the
    other robot walks on alone with the stretcher, away from a partner that no longer follows."""
    stride_ticks = 2 * g.step_s / model.ts_s
    if stride_ticks < 1:  # a tick longer than a stride: refused with the preview (plan_problems)
        return []
    return [
        f"safety.{name}: {ticks} ticks is {ticks * model.ts_s:g} s, longer than a stride "
        f"(2 gait.step_s = {2 * g.step_s:g} s): a robot would walk on alone; at most "
        f"{math.floor(stride_ticks + 1e-9)}"
        for name, ticks in (
            ("deadline_ticks", safety.deadline_ticks),
            ("max_age_ticks", safety.max_age_ticks),
        )
        if ticks > stride_ticks + 1e-9
    ]


def _model_problems(model: schema.ModelSettings) -> list[str]:
    problems = []
    if model.ts_s < DCM_CYCLE_S:
        problems.append(
            f"model.ts_s: NAO's DCM cycle is {DCM_CYCLE_S} s, no period shorter; got {model.ts_s}"
        )
    if model.com_height_m > STRAIGHT_COM_HEIGHT_M:
        problems.append(
            f"model.com_height_m: NAO's CoM is at most {STRAIGHT_COM_HEIGHT_M:.4f} m high (its "
            f"legs straight); got {model.com_height_m}"
        )
    return problems


def _heading_problems(g: schema.GaitSettings, f: schema.FormationSettings) -> list[str]:
    headings = [(f"gait.footsteps_m[{i}]", s[2]) for i, s in enumerate(g.footsteps_m) if len(s) > 2]
    headings += [(f"gait.waypoints[{i}]", w[2]) for i, w in enumerate(g.waypoints)]
    headings += [("gait.goal", g.goal[2])] if g.goal is not None else []
    headings += [("formation.follower_pose", f.follower_pose[2])]
    return [
        f"{where}: a heading must lie in -180 … 180°, got {deg}°"
        for where, deg in headings
        if abs(deg) > HEADING_LIMIT_DEG
    ]


def _stance_problems(g: schema.GaitSettings) -> list[str]:
    widest = StepLimits().max_separation_m
    problems = []
    if g.stance_width_m + 2 * g.zmp_inset_m > widest:
        problems.append(
            f"gait.stance_width_m: the ankles stand stance_width_m + 2 zmp_inset_m = "
            f"{g.stance_width_m + 2 * g.zmp_inset_m:.3f} m apart; NAO's feet are at most "
            f"{widest} m apart"
        )
    if g.max_separation_m > widest:
        problems.append(
            f"gait.max_separation_m: NAO's limit is {widest} m, got {g.max_separation_m}"
        )
    if g.swing_height_m > STEP_HEIGHT_MAX_M:
        problems.append(
            f"gait.swing_height_m: NAO's StepHeight is at most {STEP_HEIGHT_MAX_M} m, "
            f"got {g.swing_height_m}"
        )
    return problems


def _floor_problems(w: schema.WorldSettings) -> list[str]:
    problems = []
    rises = [math.tan(math.radians(min(abs(a), 90.0))) for a in w.floor_slope_deg]
    tilt = math.atan(math.hypot(*rises))  # 90° or more: a wall, 90°
    if tilt > ANKLE_ROLL_INWARD_RAD:
        problems.append(
            f"world.floor_slope_deg: the floor tilts {math.degrees(tilt):.1f}°; a NAO's soles "
            f"stand flat on at most {math.degrees(ANKLE_ROLL_INWARD_RAD):.1f}° (AnkleRoll's "
            f"{ANKLE_ROLL_INWARD_RAD} rad)"
        )
    if w.zmp_noise_std_m > FSR_SPAN_M:
        problems.append(
            f"world.zmp_noise_std_m: an FSR centre of pressure is never off by more than the "
            f"FSRs' span, {FSR_SPAN_M:.4f} m; got {w.zmp_noise_std_m}"
        )
    return problems


def _formation_problems(f: schema.FormationSettings, g: schema.GaitSettings) -> list[str]:
    """Two NAOs' soles cannot overlap: each robot's reach a sole's length forward of its
    centre and its ankle plus the sole's outer edge aside."""
    aside = g.stance_width_m / 2 + g.zmp_inset_m + nao.SOLE_Y_LEFT[1]
    apart = 2 * math.hypot(nao.SOLE_X[1], aside)
    given = [("formation.follower_pose", f.follower_pose[:2])]
    given += [("formation.offset_m", f.offset_m)] if f.offset_m is not None else []
    return [
        f"{where}: the robots stand {math.hypot(*xy):.3f} m apart; their soles overlap "
        f"nearer than {apart:.3f} m"
        for where, xy in given
        if math.hypot(*xy) < apart
    ]


def plan_problems(scenario: Scenario) -> list[str]:
    """Bounds of the whole plan: each step within the legs' span, its length against NAO's
    battery, each push within it."""
    problems = [
        f"gait.footsteps_m: the {role}'s {p}"
        for role in ("leader", "follower")
        for p in _span_problems(scenario.gait_of(role))
    ]
    actions = scenario.task_actions(0)
    end_s = task_end_ns(actions) / 1e9
    if scenario.controller.preview_s > end_s:
        problems.append(
            f"controller.preview_s: {scenario.controller.preview_s} s looks past the whole "
            f"plan's {end_s:.1f} s"
        )
    if end_s > BATTERY_S:
        problems.append(
            f"task: the plan lasts {end_s:.0f} s (its stands, actions and the gait's walk); "
            f"NAO's battery lasts {BATTERY_S:.0f} s of active use"
        )
    walk_s = next(from_datetime(a.execute_at) for a in actions if a.command == "walk") / 1e9
    for role in ("leader", "follower"):
        for i, push in enumerate(scenario.body_of(role).pushes):
            if not -walk_s <= push.time_s <= end_s - walk_s:
                problems.append(
                    f"world.{role}.pushes[{i}].time_s: the run spans {-walk_s:.2f} … "
                    f"{end_s - walk_s:.2f} s of the walk's start; got {push.time_s}"
                )
    return problems


def _span_problems(gait: GaitPlan) -> list[str]:
    """Each step (walk_steps: the closing one too) whose ankles land further apart than
    LEG_SPAN_M, or wider than NAO's widest separation along the support foot's lateral axis."""
    widest = StepLimits().max_separation_m
    problems = []
    for i, foot, support, _, swing in walk_steps(gait):
        apart = float(np.hypot(*(swing.origin - support.origin)))
        wide = abs(step_between(foot, support, swing).y_m)
        if apart > LEG_SPAN_M:
            problems.append(
                f"step {i} ({foot}) puts the ankles {apart:.3f} m apart; a NAO's legs "
                f"span at most {LEG_SPAN_M:.3f} m"
            )
        elif wide > widest + LIMIT_TOLERANCE:
            problems.append(
                f"step {i} ({foot}) puts the ankles {wide:.3f} m apart sideways; NAO's "
                f"feet are at most {widest} m apart"
            )
    return problems
