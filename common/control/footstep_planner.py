"""Footsteps to a goal pose within NAO's step limits (step_limits.py: the limits and their
sources: NAOqi 1.14 ALMotion's foot planner clipping, maxStepX 0.08 m, minStepX −0.04 m,
minFootSeparation 0.088 m … maxStepY 0.16 m, maxStepTheta 0.52359 rad; ros-naoqi nao_apps'
nao_footstep_clipping with the turn at 0.5 rad; NAOqi's omnidirectional walk for the smaller
inward turn). `walk_to` is what ALMotion's moveTo(x, y, theta) does: it plans the footsteps to
a goal pose on the ground.

The plan is greedy along a route of body poses (the pose midway between the ankles, facing the
feet's common heading): each step puts the swing foot where the current body pose wants it, or
as near as the limits allow (clip_step), landing wider when its swing would pass over the
support sole, and the route moves on to its next pose once a foot lands exactly where the pose
wants it. Three routes are tried, each leading with either foot: straight at the goal pose
(omnidirectional: sideways, backwards and turning at once), turn to face the goal, walk
forward, turn to its heading; and the same walking backwards. The plan with the fewest steps
is kept (on a tie: the foot on the side the route first goes or turns to leads; then the
routes in that order). It ends when a foot lands exactly where the goal wants it; the gait's
closing step (`GaitPlan(..., close=True)`) then puts the other foot beside it, so the walk ends
at the goal to rounding.
"""

from __future__ import annotations

import math

import numpy as np

from common.control.formation import Pose2
from common.control.gait import Foot, Footstep, ankle_xy_m, lateral_offset_m
from common.control.lipm import Array
from common.control.step_limits import (
    Step,
    StepLimits,
    clip_step,
    landing,
    step_between,
    step_problems,
    swing_clears,
)
from common.errors import ControlError

__all__ = ["StepLimits", "clear_footsteps", "foot_pose", "footstep_at", "walk_to", "wrap_angle"]

MAX_STEPS = 400
"""A route that has not reached its goal after this many steps is given up."""

TURN_SHARES = (1.0, 0.75, 0.5, 0.25, 0.0)  # of a step's turn, tried in turn when it cannot clear
WIDENINGS = 8
"""Wider landings tried, up to the maximum separation, when a swing would pass over the support
sole."""


def foot_pose(body: Pose2, foot: Foot, separation_m: float) -> Pose2:
    """The ankle pose of `foot` standing `separation_m` wide about the body pose."""
    x, y = body.to_world(np.array([0.0, foot.outward * separation_m / 2]))
    return Pose2(float(x), float(y), body.theta_rad)


def _walk_route(
    start: Pose2, route: list[Pose2], first: Foot, separation_m: float, limits: StepLimits
) -> list[tuple[Foot, Pose2]] | None:
    """Greedy steps along the body poses of `route` leading with `first`: (foot, ankle pose)
    per step, ending with a foot exactly where the last pose wants it; None past MAX_STEPS."""
    feet = {f: foot_pose(start, f, separation_m) for f in Foot}
    steps: list[tuple[Foot, Pose2]] = []
    foot, index, still = first, 0, 0
    while len(steps) < MAX_STEPS:
        target = foot_pose(route[index], foot, separation_m)
        lifted = feet[foot]
        feet[foot], reached = _take_step(foot, feet[foot.other], lifted, target, limits)
        still = still + 1 if not reached and _same_pose(feet[foot], lifted) else 0
        if still == 2:  # neither foot could move: the greedy walk would repeat to MAX_STEPS
            return None
        steps.append((foot, feet[foot]))
        if reached:
            if index == len(route) - 1:
                return steps
            index += 1
        foot = foot.other
    return None


def _same_pose(a: Pose2, b: Pose2) -> bool:
    return max(abs(a.x_m - b.x_m), abs(a.y_m - b.y_m), abs(a.theta_rad - b.theta_rad)) < 1e-12


def _take_step(
    foot: Foot, support: Pose2, lift_off: Pose2, target: Pose2, limits: StepLimits
) -> tuple[Pose2, bool]:
    """Where the swing foot lands, and whether that is `target`: there when the step is within
    the limits and its swing clears the support sole; else the step clipped, then widened
    until its swing clears (_clear_swing)."""
    wanted = step_between(foot, support, target)
    start = step_between(foot, support, lift_off)
    if not step_problems(foot, wanted, limits) and swing_clears(foot, start, wanted, limits):
        return target, True
    step = _clear_swing(foot, start, clip_step(foot, wanted, limits), limits)
    return landing(foot, support, step), False


def _clear_swing(
    foot: Foot, lift_off: Step, step: Step, limits: StepLimits, clip: bool = True
) -> Step:
    """`step`, or the first of it widened towards the maximum separation (WIDENINGS, each
    clipped unless `clip` is False) whose swing clears the support sole; failing that, the
    same with less of its turn (the rest is turned on later steps), then the foot set down
    where it lifted off. A step whose swing would pass over the support sole is never
    returned."""
    for share in TURN_SHARES:
        turned = Step(step.x_m, step.y_m, step.turn_rad * share)
        for k in range(WIDENINGS + 1):
            y = turned.y_m + k / WIDENINGS * (limits.max_separation_m - turned.y_m)
            candidate = Step(turned.x_m, y, turned.turn_rad)
            if clip:
                candidate = clip_step(foot, candidate, limits)
            if swing_clears(foot, lift_off, candidate, limits):
                return candidate
    return lift_off


def clear_footsteps(
    start_zmp_m: Array,
    footsteps: list[Footstep],
    stance_width_m: float,
    zmp_inset_m: float,
    limits: StepLimits | None = None,
) -> list[Footstep]:
    """Given footsteps (ZMP targets) with each one whose swing would pass over or land on the
    support sole moved out sideways until it clears (as NAOqi's walk clips a footstep that
    would make the feet collide; step lengths are kept as given). The robot stands on both
    feet `stance_width_m` apart about `start_zmp_m` before the first."""
    limits = limits or StepLimits()
    start = np.asarray(start_zmp_m, dtype=float)
    feet = {}
    for f in Foot:
        ankle = ankle_xy_m(
            f, start + np.array([0.0, f.outward * stance_width_m / 2]), 0.0, zmp_inset_m
        )
        feet[f] = Pose2(float(ankle[0]), float(ankle[1]), 0.0)
    out = []
    for footstep in footsteps:
        foot = footstep.foot
        ankle = ankle_xy_m(foot, footstep.point, footstep.heading_rad, zmp_inset_m)
        swing = Pose2(float(ankle[0]), float(ankle[1]), footstep.heading_rad)
        support = feet[foot.other]
        step = step_between(foot, support, swing)
        lift_off = step_between(foot, support, feet[foot])
        if not swing_clears(foot, lift_off, step, limits):
            cleared = _clear_swing(foot, lift_off, step, limits, clip=False)
            swing = landing(foot, support, cleared)
            moved = swing.origin - ankle
            footstep = Footstep(
                foot,
                footstep.x_m + float(moved[0]),
                footstep.y_m + float(moved[1]),
                swing.theta_rad,
            )
        out.append(footstep)
        feet[foot] = swing
    return out


def wrap_angle(angle_rad: float) -> float:
    """The angle in (−π, π]."""
    wrapped = math.remainder(angle_rad, 2 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def _routes(start: Pose2, goal_xy: Array, goal_heading_rad: float) -> list[list[Pose2]]:
    """Body poses to walk through: straight at the goal; facing it, forward; facing away,
    backward (each turns in place, walks, turns to the goal heading the short way)."""
    gx, gy = float(goal_xy[0]), float(goal_xy[1])
    direct = [Pose2(gx, gy, wrap_angle(goal_heading_rad))]
    distance = math.hypot(gx - start.x_m, gy - start.y_m)
    if distance < 1e-9:
        return [direct]
    routes = [direct]
    bearing = math.atan2(gy - start.y_m, gx - start.x_m)
    for facing in (bearing, wrap_angle(bearing + math.pi)):
        final = facing + wrap_angle(goal_heading_rad - facing)
        poses = [Pose2(start.x_m, start.y_m, facing), Pose2(gx, gy, facing), Pose2(gx, gy, final)]
        route = _without_repeats(start, poses)
        if route not in routes:
            routes.append(route)
    return routes


def _without_repeats(start: Pose2, poses: list[Pose2]) -> list[Pose2]:
    """The poses less any equal to the one before (a turn of 0, a walk of 0 m)."""
    kept: list[Pose2] = []
    for pose in poses:
        before = kept[-1] if kept else start
        same_place = math.hypot(pose.x_m - before.x_m, pose.y_m - before.y_m) < 1e-12
        if not (same_place and abs(pose.theta_rad - before.theta_rad) < 1e-12):
            kept.append(pose)
    return kept


def _leading_foot(route: list[Pose2], start: Pose2) -> Foot:
    """The foot on the side the route first moves to: the way it first turns, else the way it
    first goes sideways; the left when neither."""
    first = route[0]
    if abs(first.theta_rad - start.theta_rad) > 1e-9:
        return Foot.LEFT if first.theta_rad > start.theta_rad else Foot.RIGHT
    sideways = float(start.to_local(first.origin)[1])
    return Foot.RIGHT if sideways < -1e-9 else Foot.LEFT


def footstep_at(foot: Foot, ankle: Pose2, zmp_inset_m: float) -> Footstep:
    """The footstep whose ankle lands at `ankle`: its ZMP point `zmp_inset_m` further in."""
    point = ankle.origin - lateral_offset_m(ankle.theta_rad, foot.outward * zmp_inset_m)
    return Footstep(foot, float(point[0]), float(point[1]), ankle.theta_rad)


def walk_to(
    goal_x_m: float,
    goal_y_m: float,
    goal_heading_rad: float,
    *,
    stance_width_m: float,
    zmp_inset_m: float = 0.0,
    start_zmp_m: Array | None = None,
    limits: StepLimits | None = None,
) -> list[Footstep]:
    """The fewest footsteps (of the routes tried) from standing at `start_zmp_m` facing +x to
    standing at the goal, all in the robot frame: the goal is the midpoint of the two feet's
    ZMP points and their common heading (equal to `goal_heading_rad` modulo 2π; the walk turns
    the short way). Feet alternate; the last footstep is followed by the gait's closing step,
    so build the walk with GaitPlan(start_zmp_m, steps, timing, stance_width_m, zmp_inset_m,
    close=True). Empty when the robot already stands at the goal."""
    limits = limits or StepLimits()
    start_xy = np.zeros(2) if start_zmp_m is None else np.asarray(start_zmp_m, dtype=float)
    separation = stance_width_m + 2 * zmp_inset_m
    _check_stance(separation, limits)
    start = Pose2(float(start_xy[0]), float(start_xy[1]), 0.0)
    goal_xy = np.array([goal_x_m, goal_y_m], dtype=float)
    if np.linalg.norm(goal_xy - start_xy) < 1e-12 and abs(wrap_angle(goal_heading_rad)) < 1e-12:
        return []
    steps = _fewest_steps(start, _routes(start, goal_xy, goal_heading_rad), separation, limits)
    if steps is None:
        raise ControlError(
            f"no walk to ({goal_x_m}, {goal_y_m}, {goal_heading_rad} rad) within {MAX_STEPS} steps"
        )
    return [footstep_at(foot, ankle, zmp_inset_m) for foot, ankle in steps]


def _fewest_steps(
    start: Pose2, routes: list[list[Pose2]], separation_m: float, limits: StepLimits
) -> list[tuple[Foot, Pose2]] | None:
    """The shortest of the routes' walks, each led by either foot; on a tie the foot on the
    side the route first goes leads, then the earlier route."""
    best: tuple[tuple[int, int, int], list[tuple[Foot, Pose2]]] | None = None
    for index, route in enumerate(routes):
        preferred = _leading_foot(route, start)
        for first in (preferred, preferred.other):
            steps = _walk_route(start, route, first, separation_m, limits)
            rank = (len(steps or ()), int(first is not preferred), index)
            if steps is not None and (best is None or rank < best[0]):
                best = (rank, steps)
    return None if best is None else best[1]


def _check_stance(separation_m: float, limits: StepLimits) -> None:
    """The stance the walk ends in must itself be a step within the limits."""
    problems = step_problems(Foot.LEFT, Step(0.0, separation_m, 0.0), limits)
    if problems:
        raise ControlError(
            f"the stance ({separation_m:.4f} m between the ankles: stance width + 2 × ZMP inset) "
            f"is not a step within the limits: {'; '.join(problems)}"
        )
