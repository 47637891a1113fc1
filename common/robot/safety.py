"""When a robot must stop: a pure monitor fed one tick's observations (no clock, no I/O).

Zenoh's link lease is 10 s, far too slow: the deadlines here count sim ticks. A robot stops
when its legs cannot reach their target, when no sole carries weight (fallen), when the world
or the peer is gone (their liveliness tokens), when it stalled past the world's command
timeout or the world stepped ticks without it (it was paused or starved), when the peer says
it is stopping, when the peer's state stream falls silent, or when its newest state is too
old. The first reason stops the robot; the monitor then stays quiet (one stop, one reason).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from common.protocol.messages import RobotState
from common.scenario.schema import SafetySettings

AIRBORNE_TICKS = 5  # soles without weight this long: fallen


class StopKind(enum.StrEnum):
    NO_PLAN = "no_plan"
    UNREACHABLE = "unreachable"
    FALLEN = "fallen"
    WORLD_GONE = "world_gone"
    PEER_GONE = "peer_gone"
    PEER_STOPPING = "peer_stopping"
    PEER_SILENT = "peer_silent"
    PEER_STALE = "peer_stale"
    MISSED_TICKS = "missed_ticks"
    STALLED = "stalled"
    NOT_SEEN = "not_seen"  # the approach: no stretcher in the camera's frames
    NOT_READY = "not_ready"  # the approach: a robot not at its grasp pose by the task's start


@dataclass(frozen=True)
class StopReason:
    kind: StopKind
    text: str

    def __str__(self) -> str:
        return self.text


@dataclass(frozen=True)
class Observations:
    """What a robot knows at one tick that bears on safety."""

    tick: int
    peer: RobotState | None  # the peer's newest visible state (authenticated, in its window)
    silent_ticks: int  # ticks since a new peer state last arrived
    peer_alive: bool  # its liveliness token
    world_alive: bool
    ik_failure: str | None = None
    airborne_ticks: int = 0
    missed_ticks: int = 0  # world ticks stepped since this robot's last (paused, starved)
    held_ticks: int = 0  # ticks the world stepped on this robot's held command (its count)


class SafetyMonitor:
    """The first stop reason of a robot's run (see the module docstring)."""

    def __init__(self, settings: SafetySettings, peer: str) -> None:
        self.settings = settings
        self.peer = peer
        self.reason: StopReason | None = None

    def check(self, seen: Observations) -> StopReason | None:
        """The reason to stop now, once (None after the first, and while all is well)."""
        if self.reason is not None:
            return None
        self.reason = self._reason(seen)
        return self.reason

    def _reason(self, seen: Observations) -> StopReason | None:
        s, peer = self.settings, self.peer
        if seen.ik_failure is not None:
            return StopReason(
                StopKind.UNREACHABLE, f"the legs cannot reach the CoM target: {seen.ik_failure}"
            )
        if seen.airborne_ticks > AIRBORNE_TICKS:
            return StopReason(
                StopKind.FALLEN, f"no weight on the soles for {seen.airborne_ticks} ticks (fallen?)"
            )
        if not seen.world_alive:
            return StopReason(StopKind.WORLD_GONE, "the world (simhost) is gone")
        if seen.held_ticks > 0:
            return StopReason(
                StopKind.STALLED,
                f"the world stepped {seen.held_ticks} ticks on this robot's held command: it "
                f"did not answer within {s.command_timeout_s} s (wall) (was it paused or starved "
                f"of CPU?); now at tick {seen.tick}",
            )
        if seen.missed_ticks > 0:
            return StopReason(
                StopKind.MISSED_TICKS,
                f"the world stepped {seen.missed_ticks} ticks without this robot's commands "
                f"(was it paused or starved of CPU?); now at tick {seen.tick}",
            )
        if not seen.peer_alive:
            return StopReason(
                StopKind.PEER_GONE, f"the {peer}'s liveliness token is gone (process lost)"
            )
        state = seen.peer
        if state is not None and state.stopping:
            return StopReason(StopKind.PEER_STOPPING, f"the {peer} is stopping")
        # the first state is as late as the link is slow: until then the age limit holds
        deadline = s.deadline_ticks if state is not None else s.max_age_ticks
        if seen.silent_ticks > deadline:
            last = state.tick if state is not None else None
            return StopReason(
                StopKind.PEER_SILENT,
                f"the {peer}'s state stream is silent: no new state for {seen.silent_ticks} "
                f"ticks (deadline {deadline}); newest of tick {last}, now {seen.tick}",
            )
        if state is not None and seen.tick - state.tick > s.max_age_ticks:
            return StopReason(
                StopKind.PEER_STALE,
                f"the {peer}'s newest state is {seen.tick - state.tick} ticks old "
                f"(limit {s.max_age_ticks}): tick {state.tick}, now {seen.tick}",
            )
        return None
