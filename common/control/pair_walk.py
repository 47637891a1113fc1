"""Both robots' walks in lockstep to a goal pose: the same number of steps, at the same times,
each step within NAO's step limits (step_limits.py), the pair moving as one body.

Each robot walks a route of body poses (the pose midway between its ankles, facing the feet's
common heading) carried by a pivot: the pivot moves in a straight line from its start to its
goal and turns linearly from 0 to the goal's turn, and the robot's body pose rides on it as on
a rigid plate, B(s) = pivot(s) ⊕ (B(0) relative to the pivot's start), s from 0 to 1. Two
robots carrying the stretcher share one pivot, the stretcher's centre: the formation (Eq. 19's
offset) then turns with the pair's heading. A robot walking alone pivots about itself.

A walk may have several legs (through waypoints): each starts where the one before ended.

Each step both robots move their next foot (feet alternate, each robot from its own leading
foot) to where their body pose at one shared s wants it: the largest s (on a grid over what is
left of the route) at which every robot's step is within the limits and its swing clears the
support sole, or the same s again (the foot brought beside the other: how a sideways or
turning walk gets its trailing foot in). The walk ends when a step lands at s = 1; the gait's
closing step (GaitPlan(..., close=True)) brings each robot's other foot beside its last, so
both stand at their goals. Of the leading feet tried (each robot either foot) the plan with
the fewest steps is kept among those whose robots sway in phase (`sway_together`, the
default: every first swing foot on the same side of the shared frame, so that the formation
holds through each step and a stretcher between them is carried, not swung), any other only
when none is found (a pair turning about its centre walks sideways in opposite directions, and
each robot's lead foot must be the one on its side of travel).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from common.control.footstep_planner import foot_pose, footstep_at
from common.control.formation import Pose2, rotation_z
from common.control.gait import Foot, Footstep
from common.control.lipm import Array
from common.control.step_limits import (
    StepLimits,
    step_between,
    step_problems,
    swing_clears,
)
from common.errors import ControlError

GRID = 48
"""Route positions tried per step, from the route's end back to where the last step left it."""

MAX_STEPS = 200
"""A lockstep walk that has not reached its goals after this many steps is given up."""


@dataclass(frozen=True)
class Route:
    """One robot's route, in the shared (leader's) frame: its body pose at the start, the
    pivot carrying it (start and goal point, and the turn from start to goal, rad), and the
    robot's own frame in the shared one (its footsteps are given in that frame)."""

    start: Pose2
    pivot_start_m: tuple[float, float]
    pivot_goal_m: tuple[float, float]
    turn_rad: float
    frame: Pose2

    def body(self, s: float) -> Pose2:
        """The body pose at route position s (0 … 1)."""
        p0, p1 = np.asarray(self.pivot_start_m), np.asarray(self.pivot_goal_m)
        pivot = p0 + s * (p1 - p0)
        turn = s * self.turn_rad
        x, y = pivot + rotation_z(turn) @ (self.start.origin - p0)
        return Pose2(float(x), float(y), self.start.theta_rad + turn)

    @property
    def goal(self) -> Pose2:
        return self.body(1.0)


def _candidates(s_from: float) -> list[float]:
    """Route positions to try, furthest first, ending with s_from itself."""
    left = 1.0 - s_from
    return [1.0] + [s_from + left * j / GRID for j in range(GRID - 1, 0, -1)] + [s_from]


def _step_ok(
    foot: Foot,
    feet: dict[Foot, Pose2],
    target: Pose2,
    limits: StepLimits,
    swing: bool,
    reach_m: float,
) -> bool:
    """Whether `foot` may go to `target` (the limits and the legs' lateral reach; with
    `swing`, its swing clears too)."""
    support = feet[foot.other]
    step = step_between(foot, support, target)
    if step.y_m > reach_m or step_problems(foot, step, limits):
        return False
    return not swing or swing_clears(foot, step_between(foot, support, feet[foot]), step, limits)


def _lockstep(
    legs: Sequence[Sequence[Route]],
    firsts: Sequence[Foot],
    separation_m: float,
    limits: StepLimits,
    reach_m: float,
) -> list[list[tuple[Foot, Pose2]]] | None:
    """The steps of every robot (foot, ankle pose, shared frame) along its routes one leg
    after another (legs[j][i]: robot i's route of leg j), led by `firsts`; None when a step
    finds no place or past MAX_STEPS."""
    feet = [{f: foot_pose(r.start, f, separation_m) for f in Foot} for r in legs[0]]
    nexts = list(firsts)
    steps: list[list[tuple[Foot, Pose2]]] = [[] for _ in legs[0]]
    for routes in legs:
        s, still = 0.0, 0
        while s < 1.0:
            if len(steps[0]) >= MAX_STEPS:
                return None
            chosen, moved = None, False
            for candidate in _candidates(s):
                targets = [
                    foot_pose(r.body(candidate), f, separation_m)
                    for r, f in zip(routes, nexts, strict=True)
                ]
                ok = all(
                    _step_ok(f, ft, t, limits, False, reach_m)
                    for f, ft, t in zip(nexts, feet, targets, strict=True)
                ) and all(
                    _step_ok(f, ft, t, limits, True, reach_m)
                    for f, ft, t in zip(nexts, feet, targets, strict=True)
                )
                if ok:
                    chosen, moved, s = targets, candidate > s, candidate
                    break
            if chosen is None:
                return None
            still = 0 if moved else still + 1
            if still > 2:  # three steps without moving on: stuck
                return None
            for i, target in enumerate(chosen):
                feet[i][nexts[i]] = target
                steps[i].append((nexts[i], target))
                nexts[i] = nexts[i].other
    return steps


def lockstep_walks(
    legs: Sequence[Sequence[Route]],
    *,
    stance_width_m: float,
    zmp_inset_m: float = 0.0,
    limits: StepLimits | None = None,
    reach_m: float | None = None,
    sway_together: bool = True,
) -> list[list[Footstep]]:
    """Every robot's footsteps along its routes (module docstring; legs[j][i] is robot i's
    route of leg j, each leg starting where the one before ends), each list in that robot's
    own frame, all of one length; build each walk with GaitPlan(its start ZMP, steps, timing,
    stance_width_m, zmp_inset_m, close=True). `reach_m` caps the ankles' separation below the
    limits' own (what the legs reach at the walking height); `sway_together`: prefer leading
    feet that sway the robots in phase (module docstring). Raises ControlError naming the
    goals when no lockstep walk is found."""
    limits = limits or StepLimits()
    reach = limits.max_separation_m if reach_m is None else reach_m
    separation = stance_width_m + 2 * zmp_inset_m
    first_leg = legs[0]
    best: list[list[tuple[Foot, Pose2]]] | None = None
    best_key: tuple[bool, int] | None = None
    for firsts in itertools.product(*map(_leading_feet, first_leg)):
        steps = _lockstep(legs, firsts, separation, limits, reach)
        if steps is None:
            continue
        key = (sway_together and not _in_phase(first_leg, firsts), len(steps[0]))
        if best_key is None or key < best_key:
            best, best_key = steps, key
    if best is None:
        goals = "; ".join(
            f"({g.x_m:.3f}, {g.y_m:.3f}, {math.degrees(g.theta_rad):.1f}°)"
            for g in (r.goal for r in legs[-1])
        )
        raise ControlError(f"no lockstep walk within the step limits reaches the goals {goals}")
    return [
        [_own(route.frame, footstep_at(foot, ankle, zmp_inset_m)) for foot, ankle in steps]
        for route, steps in zip(first_leg, best, strict=True)
    ]


def sway_in_phase(routes: Sequence[Route], walks: Sequence[Sequence[Footstep]]) -> bool:
    """Whether lockstep walks along `routes` (as `lockstep_walks` gives them) sway their robots
    in phase (`_in_phase` of their first swing feet)."""
    return all(walks) and _in_phase(routes, [walk[0].foot for walk in walks])


def _in_phase(routes: Sequence[Route], firsts: Sequence[Foot]) -> bool:
    """Whether every robot's first swing foot is on the first robot's side in the shared frame,
    so that the robots sway as one body and the formation holds through each step, as Eq. 17's
    mirrored footsteps do (facing robots lead with opposite feet): a foot's outward direction
    is (−sin θ, cos θ)·outward for a robot facing θ."""
    lead, lead_foot = routes[0].start.theta_rad, firsts[0]
    return all(
        lead_foot.outward * foot.outward * math.cos(route.start.theta_rad - lead) > 1e-9
        for route, foot in zip(routes[1:], firsts[1:], strict=True)
    )


def _leading_feet(route: Route) -> tuple[Foot, Foot]:
    """Both feet, the one on the side the route first turns or goes to first."""
    ahead = route.body(min(1.0, 1.0 / GRID))
    turn = ahead.theta_rad - route.start.theta_rad
    sideways = float(route.start.to_local(ahead.origin)[1])
    lead = Foot.LEFT
    if turn < -1e-12 or (abs(turn) <= 1e-12 and sideways < -1e-12):
        lead = Foot.RIGHT
    return lead, lead.other


def _own(frame: Pose2, step: Footstep) -> Footstep:
    """A footstep in the shared frame, in a robot's own frame `frame`."""
    x, y = frame.to_local(step.point)
    return Footstep(step.foot, float(x), float(y), step.heading_rad - frame.theta_rad)


def body_start(start_zmp_m: Array, frame: Pose2) -> Pose2:
    """A robot's body pose at its start in the shared frame: standing at its start ZMP (its
    own frame), facing its own +x."""
    x, y = frame.to_world(np.asarray(start_zmp_m, dtype=float))
    return Pose2(float(x), float(y), frame.theta_rad)
