"""A scenario's walk to a goal (`[gait] goal`, through `waypoints`): the pair's routes, one
leg per target, the stance the walk stands at, and both robots' footsteps planned in lockstep
(common/control/pair_walk.py). A leg the lockstep search cannot walk in one go is walked in
equal parts along the same path (docs/footsteps.md)."""

from __future__ import annotations

import logging
import math

import numpy as np

from common.control.formation import Pose2
from common.control.gait import Footstep
from common.control.pair_walk import Route, body_start, lockstep_walks, sway_in_phase
from common.control.step_limits import StepLimits
from common.errors import ControlError
from common.scenario import schema

log = logging.getLogger("tandem.scenario")

WIDEST_STANCE_M = 0.08
"""How wide a pair's walk to a goal may stand (the ankles 0.10 m apart with the 1 cm inset) to
find one whose robots sway in phase: a turn about the pair's centre needs it (docs/footsteps.md)."""

MAX_LEG_PARTS = 4  # a leg walked in up to this many equal parts when it cannot be in one

Target = tuple[float, float, float]  # x m, y m, heading ° in the leader's frame


def stance_limits(gait: schema.GaitSettings, stance_width_m: float | None = None) -> StepLimits:
    """NAO's step limits for a walk of this stance (`stance_width_m`, else the scenario's): the
    minimum ankle separation relaxed to the stance's own (+ 2 `zmp_inset_m`) when that is
    narrower, so that a walk planned to a goal stands as one given as footsteps does (the
    paper's 0.08 m)."""
    width = gait.stance_width_m if stance_width_m is None else stance_width_m
    separation = width + 2 * gait.zmp_inset_m
    return StepLimits(min_separation_m=min(StepLimits().min_separation_m, separation))


def goal_walks(
    g: schema.GaitSettings, start: np.ndarray, follower_start: np.ndarray, pose: Pose2
) -> tuple[float, list[list[Footstep]]]:
    """The stance and both robots' footsteps (leader's, follower's; each in its own frame)
    through the waypoints to the goal; `start`, `follower_start`: each robot's start ZMP in
    its own frame, `pose` the follower's frame in the leader's. The stance is the scenario's,
    or, when no walk at it sways both robots in phase, WIDEST_STANCE_M's if one does there (a
    narrower in-phase walk can take half as many steps again: carry-turn-45 64 footsteps at
    0.075 m, 43 at 0.08); failing that, the scenario's mirrored walk. ControlError when none
    is found at the scenario's stance."""
    targets: list[Target] = [*g.waypoints, g.goal] if g.goal is not None else []

    def planned(width: float) -> tuple[list[list[Route]], list[list[Footstep]]]:
        return _in_parts(g, targets, (start, follower_start, pose), width)

    legs, own = planned(g.stance_width_m)
    if sway_in_phase(legs[0], own) or g.stance_width_m >= WIDEST_STANCE_M:
        return g.stance_width_m, own
    try:
        legs, wider = planned(WIDEST_STANCE_M)
    except ControlError:
        return g.stance_width_m, own
    if not sway_in_phase(legs[0], wider):
        return g.stance_width_m, own
    log.info(
        "gait: the walk to the goal stands %.3f m wide (stance_width_m %.3f), where both robots "
        "sway in phase",
        WIDEST_STANCE_M,
        g.stance_width_m,
    )
    return WIDEST_STANCE_M, wider


Starts = tuple[np.ndarray, np.ndarray, Pose2]  # each robot's start ZMP, the follower's frame


def _in_parts(
    g: schema.GaitSettings, targets: list[Target], starts: Starts, width: float
) -> tuple[list[list[Route]], list[list[Footstep]]]:
    """The legs through the targets and their lockstep walks at a stance; where no walk takes
    the legs as given, each is split into 2 … MAX_LEG_PARTS equal parts (its pivot's straight
    line and its turn shared out), with a log line. ControlError when none walks."""
    legs = _legs(g, targets, *starts)
    try:
        return legs, _lockstep(g, legs, width)
    except ControlError as error:
        first = legs[0][0]
        origin = (*first.pivot_start_m, math.degrees(first.start.theta_rad))
        for parts in range(2, MAX_LEG_PARTS + 1):
            split = _legs(g, _split(origin, targets, parts), *starts)
            try:
                walks = _lockstep(g, split, width)
            except ControlError:
                continue
            log.info(
                "gait: the walk to the goal goes in %d equal parts a leg at stance %.3f m (%s)",
                parts,
                width,
                error,
            )
            return split, walks
        raise


def _lockstep(
    g: schema.GaitSettings, legs: list[list[Route]], width: float
) -> list[list[Footstep]]:
    return lockstep_walks(
        legs,
        stance_width_m=width,
        zmp_inset_m=g.zmp_inset_m,
        limits=stance_limits(g, width),
        reach_m=g.max_separation_m,
    )


def _split(origin: Target, targets: list[Target], parts: int) -> list[Target]:
    """The targets with each leg from the one before (the first from `origin`) cut into
    `parts` equal parts: the position along the straight line, the heading shared out."""
    out: list[Target] = []
    (x0, y0, h0) = origin
    for x1, y1, h1 in targets:
        for j in range(1, parts + 1):
            f = j / parts
            out.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0), h0 + f * (h1 - h0)))
        x0, y0, h0 = x1, y1, h1
    return out


def _legs(
    g: schema.GaitSettings,
    targets: list[Target],
    start: np.ndarray,
    follower_start: np.ndarray,
    pose: Pose2,
) -> list[list[Route]]:
    """The pair's routes through the targets (x, y, heading°), one leg per target: about the
    pair's centre (`pivot = "pair"`) or each robot moved as the leader is."""
    shared = Pose2(0.0, 0.0, 0.0)
    starts = {"leader": body_start(start, shared), "follower": body_start(follower_start, pose)}
    frames = {"leader": shared, "follower": pose}
    legs, here = [], dict(starts)
    for gx, gy, heading_deg in targets:
        pivots: dict[str, tuple[np.ndarray, np.ndarray]]
        if g.pivot == "pair":
            centre = 0.5 * (here["leader"].origin + here["follower"].origin)
            pivots = {role: (centre, np.array([gx, gy])) for role in here}
        else:
            moved = np.array([gx, gy]) - here["leader"].origin
            pivots = {role: (b.origin, b.origin + moved) for role, b in here.items()}
        turn = math.radians(heading_deg) - here["leader"].theta_rad
        routes = [
            Route(
                here[role],
                (float(pivots[role][0][0]), float(pivots[role][0][1])),
                (float(pivots[role][1][0]), float(pivots[role][1][1])),
                turn,
                frames[role],
            )
            for role in ("leader", "follower")
        ]
        legs.append(routes)
        here = dict(zip(("leader", "follower"), (r.goal for r in routes), strict=True))
    return legs
