"""A swing foot that meets the floor before its plan lands it, held where it met it.

The plan lands a swing foot at the end of single support; a body that rolls over its stance
foot and a stance leg that gives put it down earlier (in MuJoCo ≈ 0.1 s early, with the plan's
sole still 2.5 mm up: docs/physics.md). Sent on down its path, the leg then pushes the planted
foot into the floor and, through the leg's slant, along it: the feet push apart with 10–15 N
for those 0.1 s and the stance sole slips, where no encoder sees it. Held at the target it
touched down at, the foot waits for double support, which takes it from the plan again.
"""

from __future__ import annotations

from common.robot.leg_ik import Vec3
from common.robot.nao import Side
from common.robot.stabiliser import LOADED_N


class EarlyTouchdown:
    """The swing foot's target through one single support: the plan's, until its sole, once in
    the air (below LOADED_N), carries LOADED_N again while the plan brings it straight down
    (its travel done: a load then is its landing, not a scuff on the way); from then the
    target it was sent to as it touched down, until the single support ends."""

    def __init__(self) -> None:
        self._side: Side | None = None  # the swinging foot
        self._airborne = False
        self._last: Vec3 | None = None  # its target sent last tick
        self._held: Vec3 | None = None  # the target it touched down at

    def target(self, swing: Side, planned: Vec3, load_n: float, coming_down: bool) -> Vec3:
        """The swinging foot's (x, y, z) target given the plan's, its sole's load (N) now and
        whether the plan only lowers it now."""
        if swing is not self._side:
            self._side, self._airborne, self._held, self._last = swing, False, None, None
        if load_n < LOADED_N:
            self._airborne = True
        elif coming_down and self._airborne and self._held is None and self._last is not None:
            self._held = self._last
        self._last = planned if self._held is None else self._held
        return self._last

    def standing(self) -> None:
        """Double support: the next single support starts afresh."""
        self._side = None
