"""NAO's step limits: how far one step may take the swing foot from the support foot.

A step is the swing foot's ankle pose in the support foot's ankle frame, mirrored for a right
swing foot so that + is outward: (x forward, y the ankles' lateral separation, turn about z).
NAOqi's ALMotion clips every step it walks three ways, in this order, and so do we:

1. to its maximum gait data, "the clipping value for a right support" (NAOqi 1.14 ALMotion
   reference, "Walk control Tutorial: the foot planner"): maxStepX 0.080 m forward, minStepX
   −0.040 m backward, maxStepY 0.160 m and minFootSeparation 0.088 m between the ankles ("avoids
   foot collisions during lateral motion"), maxStepTheta 0.52359 rad. ros-naoqi's nao_apps
   (nao_footstep_clipping.py) clips to the same numbers with the turn at ±0.5 rad; we take 0.5;
2. to the ellipse through those limits, (x/x_max)² + ((y − y_min)/(y_max − y_min))² ≤ 1
   (nao_apps, clip_footstep_with_ellipse): a step cannot be longest forward and sideways at once;
3. so that the soles do not collide (ALMath avoidFootCollision over the foot boxes, which are
   nao.SOLE_X × nao.SOLE_Y_LEFT): here by separating axes over the two sole outlines, which
   must stay `sole_clearance_m` apart on the ground and all through the swing.

The turn is asymmetric. NAOqi's omnidirectional walk limits "the inner foot rotation in relation
to foot separation": the minimum inner turn at the minimum separation, the maximum step theta at
the maximum, linear between (NAOqi 1.x, "Omni-directional walk"). Turning a foot outward opens
the legs (NAO's one HipYawPitch motor yaws both hips apart); turning it inward swings its toe
towards the other foot. The minimum inner turn is not published with the rule; we take 0.1 rad:
a sole toed in 0.1 rad with its ankle 0.088 m from the other's keeps its inner toe corner
0.088 − 0.038 − (0.038·cos 0.1 + 0.11·sin 0.1) = 1.2 mm clear of the other sole.

NAOqi's default move config (StepX 0.040 m, StepY 0.140 m, StepTheta 0.349 rad; NAOqi 1.14,
"Walk control") is a slower everyday walk inside these limits: `StepLimits(forward_m=0.04, …)`.
How often steps come (MaxStepFrequency) and how high the swing goes (StepHeight) are the gait
timing's, not a step's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import NamedTuple

import numpy as np

from common.control.formation import Pose2
from common.control.gait import Foot, GaitPlan, ankle_xy_m
from common.control.lipm import Array
from common.control.support import separations_m, sole_corners_m, sole_outline_m, soles_corners_m
from common.errors import ControlError

LIMIT_TOLERANCE = 1e-9
"""How far (m or rad) a step may pass a limit and still be within it (rounding)."""

SWING_REACH_M = 0.35
"""How fast (m per rad) the soles' gap can change as the swing foot turns: the support sole's
corners (≤ 0.121 m from its ankle) and the swing ankle (≤ 0.2 m from it) turning about it."""

COARSE_SWING_POSES = 16
"""Poses a swing is first checked at; only a swing these cannot clear is checked finely."""

TURN_GRID = 32
"""Turns tried at once when a turn makes the soles collide: 2 × 32 cells find the largest clear
turn to within 0.5 rad / 32² ≈ 5e-4 rad."""


class Step(NamedTuple):
    """A swing foot's ankle pose in the support foot's ankle frame, outward positive: forward
    x (m), lateral separation y (m), turn (rad)."""

    x_m: float
    y_m: float
    turn_rad: float


@dataclass(frozen=True)
class StepLimits:
    """How far one step may take the swing foot, in the support foot's ankle frame, outward
    positive (the module docstring gives the sources)."""

    forward_m: float = 0.08
    backward_m: float = 0.04
    min_separation_m: float = 0.088
    max_separation_m: float = 0.16
    turn_out_rad: float = 0.5
    turn_in_rad: float = 0.1  # at the minimum separation; turn_out_rad at the maximum
    elliptic: bool = True
    sole_clearance_m: float = 0.001

    def __post_init__(self) -> None:
        (_, _), (y_in, _) = sole_outline_m(Foot.LEFT)
        side_by_side_m = -2 * y_in + self.sole_clearance_m
        if not (self.forward_m > 0 and self.backward_m > 0 and self.sole_clearance_m > 0):
            raise ControlError("step limits: forward_m, backward_m, sole_clearance_m must be > 0")
        if not side_by_side_m < self.min_separation_m < self.max_separation_m:
            raise ControlError(
                f"step limits: need {side_by_side_m:.3f} m (the soles side by side, clear) < "
                f"min_separation_m ({self.min_separation_m}) < max_separation_m "
                f"({self.max_separation_m})"
            )
        if not 0 <= self.turn_in_rad <= self.turn_out_rad:
            raise ControlError("step limits: need 0 ≤ turn_in_rad ≤ turn_out_rad")

    def turn_in_limit_rad(self, separation_m: float) -> float:
        """The largest inward turn at this lateral separation: turn_in_rad at the minimum,
        turn_out_rad at the maximum, linear between."""
        span = self.max_separation_m - self.min_separation_m
        share = min(1.0, max(0.0, (separation_m - self.min_separation_m) / span))
        return self.turn_in_rad + share * (self.turn_out_rad - self.turn_in_rad)

    def ellipse(self, step: Step) -> float:
        """(x/x_max)² + ((y − y_min)/(y_max − y_min))²: ≤ 1 inside the step ellipse."""
        reach = self.forward_m if step.x_m >= 0 else self.backward_m
        width = self.max_separation_m - self.min_separation_m
        return (step.x_m / reach) ** 2 + ((step.y_m - self.min_separation_m) / width) ** 2


def step_between(foot: Foot, support: Pose2, swing: Pose2) -> Step:
    """The step that takes `foot` to the ankle pose `swing` from the other foot at `support`."""
    x, y = support.to_local(swing.origin)
    turn = swing.theta_rad - support.theta_rad
    return Step(float(x), foot.outward * float(y), foot.outward * turn)


def landing(foot: Foot, support: Pose2, step: Step) -> Pose2:
    """The ankle pose `foot` lands at when it takes `step` from the other foot at `support`."""
    x, y = support.to_world(np.array([step.x_m, foot.outward * step.y_m]))
    return Pose2(float(x), float(y), support.theta_rad + foot.outward * step.turn_rad)


def soles_gap_m(foot: Foot, step: Step) -> float:
    """The gap (m) between the swing sole after `step` and the support sole (> 0: apart)."""
    return float(_soles_gaps_m(foot, np.array([step]))[0])


def _soles_gaps_m(foot: Foot, steps: Array) -> Array:
    """soles_gap_m of n steps (n, 3) at once."""
    outward = foot.outward
    swing = soles_corners_m(foot, steps[:, :2] * [1.0, outward], outward * steps[:, 2])
    return separations_m(swing, _support_sole_m(foot.other))


@cache
def _support_sole_m(foot: Foot) -> Array:
    """The corners of a support sole in its own ankle frame (read-only)."""
    corners = sole_corners_m(foot, np.zeros(2), 0.0)
    corners.flags.writeable = False
    return corners


def swing_gap_m(foot: Foot, lift_off: Step, step: Step, limits: StepLimits) -> float:
    """The smallest gap (m) between the soles as the swing foot travels from `lift_off` to
    `step` (both in the support foot's frame; x, y and turn move together, as the gait moves
    them), sampled from lift-off to landing at most every 2·sole_clearance_m of travel. The gap
    changes by at most 1 m per m moved and SWING_REACH_M per rad turned, so a swing whose
    sampled gap exceeds sole_clearance_m never touches the support sole in between."""
    reach = _swing_reach_m(lift_off, step)
    return float(
        _swing_gaps_m(foot, lift_off, step, math.ceil(reach / (2 * limits.sole_clearance_m))).min()
    )


def swing_clears(foot: Foot, lift_off: Step, step: Step, limits: StepLimits) -> bool:
    """swing_gap_m > sole_clearance_m, first tried on COARSE_SWING_POSES + 1 poses: their
    smallest gap less the most it can dip between two of them, if over the clearance, is
    enough."""
    n = COARSE_SWING_POSES
    coarse = _swing_gaps_m(foot, lift_off, step, n).min()
    if coarse - _swing_reach_m(lift_off, step) / (2 * n) > limits.sole_clearance_m:
        return True
    return swing_gap_m(foot, lift_off, step, limits) > limits.sole_clearance_m


def _swing_reach_m(lift_off: Step, step: Step) -> float:
    """How much the soles' gap can change over a swing at most (m)."""
    moved = math.hypot(step.x_m - lift_off.x_m, step.y_m - lift_off.y_m)
    return moved + SWING_REACH_M * abs(step.turn_rad - lift_off.turn_rad)


def _swing_gaps_m(foot: Foot, lift_off: Step, step: Step, intervals: int) -> Array:
    """The soles' gaps at intervals + 1 poses evenly along a swing, lift-off and landing too."""
    start, end = np.asarray(lift_off), np.asarray(step)
    travel = np.linspace(0.0, 1.0, max(1, intervals) + 1)[:, None]
    return _soles_gaps_m(foot, start + travel * (end - start))


def step_problems(foot: Foot, step: Step, limits: StepLimits) -> list[str]:
    """Every limit `step` breaks, worded with its numbers; empty when it is within them all."""
    tol = LIMIT_TOLERANCE
    problems = []
    if not -limits.backward_m - tol <= step.x_m <= limits.forward_m + tol:
        problems.append(f"x {step.x_m:+.4f} m outside −{limits.backward_m} … {limits.forward_m} m")
    if not limits.min_separation_m - tol <= step.y_m <= limits.max_separation_m + tol:
        problems.append(
            f"separation {step.y_m:+.4f} m outside {limits.min_separation_m} … "
            f"{limits.max_separation_m} m"
        )
    if limits.elliptic and limits.ellipse(step) > 1 + tol:
        problems.append(f"outside the step ellipse ({limits.ellipse(step):.4f} > 1)")
    if step.turn_rad > limits.turn_out_rad + tol:
        problems.append(f"turn out {step.turn_rad:.4f} rad > {limits.turn_out_rad} rad")
    turn_in = limits.turn_in_limit_rad(step.y_m)
    if -step.turn_rad > turn_in + tol:
        problems.append(f"turn in {-step.turn_rad:.4f} rad > {turn_in:.4f} rad")
    if (gap := soles_gap_m(foot, step)) <= limits.sole_clearance_m:
        problems.append(f"the soles {gap * 1000:+.1f} mm apart ≤ {limits.sole_clearance_m} m")
    return problems


def clip_step(foot: Foot, step: Step, limits: StepLimits) -> Step:
    """The step within the limits nearest `step`, clipped in NAOqi's order: x and y to their
    ranges, (x, y) onto the ellipse, the turn to its range at that separation, then the turn
    brought towards 0 until the soles are clear. A step within the limits is its own nearest."""
    if not step_problems(foot, step, limits):
        return step
    x = min(limits.forward_m, max(-limits.backward_m, step.x_m))
    y = min(limits.max_separation_m, max(limits.min_separation_m, step.y_m))
    if limits.elliptic and (e := limits.ellipse(Step(x, y, 0.0))) > 1:
        scale = 1 / math.sqrt(e)
        x, y = x * scale, limits.min_separation_m + (y - limits.min_separation_m) * scale
    turn = min(limits.turn_out_rad, max(-limits.turn_in_limit_rad(y), step.turn_rad))
    return Step(x, y, _clear_turn(foot, x, y, turn, limits))


def _clear_turn(foot: Foot, x_m: float, y_m: float, turn_rad: float, limits: StepLimits) -> float:
    """The turn nearest `turn_rad` (towards 0) at which the soles are clear: `turn_rad` when
    they are, else found on two grids of TURN_GRID turns, the second inside the first's cell
    where they stop being clear (at 0 the soles are parallel, min_separation_m apart: clear)."""
    clear, colliding = 0.0, turn_rad
    for _ in range(2):
        turns = np.linspace(clear, colliding, TURN_GRID + 1)
        steps = np.column_stack([np.full_like(turns, x_m), np.full_like(turns, y_m), turns])
        ok = _soles_gaps_m(foot, steps) > limits.sole_clearance_m
        if ok[-1]:
            return float(turns[-1])
        last = int(np.flatnonzero(ok).max())
        clear, colliding = float(turns[last]), float(turns[last + 1])
    return clear


class WalkStep(NamedTuple):
    """One footstep of a walk as the legs take it: its foot and ankle poses (robot frame)."""

    number: int  # its place in the walk
    foot: Foot
    support: Pose2  # the other foot's ankle
    lift_off: Pose2  # the swing foot's ankle where it leaves
    swing: Pose2  # … and where it lands


def walk_steps(gait: GaitPlan) -> list[WalkStep]:
    """Every footstep of a walk (the closing step too), from the robot standing on both feet."""
    feet = {f: _ankle_pose(f, p, 0.0, gait.zmp_inset_m) for f, p in gait.initial_feet_zmp.items()}
    steps = []
    for i, footstep in enumerate(gait.footsteps):
        foot = footstep.foot
        swing = _ankle_pose(foot, footstep.point, footstep.heading_rad, gait.zmp_inset_m)
        steps.append(WalkStep(i, foot, feet[foot.other], feet[foot], swing))
        feet[foot] = swing
    return steps


def walk_problems(gait: GaitPlan, limits: StepLimits | None = None) -> list[str]:
    """Every footstep of a walk (walk_steps) that breaks a step limit or whose swing comes
    within sole_clearance_m of the support sole: "step i (foot): problem"; empty when all are
    within."""
    limits = limits or StepLimits()
    problems = []
    for i, foot, support, lift_off_pose, swing in walk_steps(gait):
        step = step_between(foot, support, swing)
        found = step_problems(foot, step, limits)
        lift_off = step_between(foot, support, lift_off_pose)
        if not swing_clears(foot, lift_off, step, limits):
            gap = swing_gap_m(foot, lift_off, step, limits)
            found.append(f"the swing passes {gap * 1000:+.1f} mm from the support sole")
        problems += [f"step {i} ({foot}): {p}" for p in found]
    return problems


def _ankle_pose(foot: Foot, zmp_point_m: Array, heading_rad: float, zmp_inset_m: float) -> Pose2:
    """The ankle pose of a foot whose ZMP target is `zmp_point_m`."""
    x, y = ankle_xy_m(foot, zmp_point_m, heading_rad, zmp_inset_m)
    return Pose2(float(x), float(y), heading_rad)
