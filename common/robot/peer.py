"""The peer's states as this robot is allowed to see them.

A state of tick k leaves as the tick ends: with no injected delay the peer sees it one tick
later, whatever the wall-clock race between the processes (so a run is deterministic).
Injected impairments are decided here, where the state is received, from a seeded draw per
message, in sim time (docs/robots.md). Duplicates and stale states are dropped; a state whose
tick lies outside a window around this robot's own tick is refused (a forged or broken
clock must not blind the robot to the genuine stream).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from common.clock import Timebase
from common.protocol.messages import RobotState
from common.transport.impairment import ImpairedLink


@dataclass
class PeerFeed:
    """Tick-stamped peer states: offered as they arrive, visible once their (impaired) arrival
    time has come."""

    time: Timebase
    link: ImpairedLink | None = None
    window_ticks: int = 1000
    raw_latest_tick: int = -1
    latest: RobotState | None = None
    duplicates: int = 0
    stale: int = 0
    refused: int = 0  # outside the tick window
    latest_arrival_ns: int | None = None  # when the newest visible state arrived (sim)
    missing: int = 0  # ticks of states never received (a gap in the raw stream)
    arrivals: list[tuple[int, int]] = field(default_factory=list)  # (tick, arrived ns) visible
    _pending: list[tuple[int, int, RobotState]] = field(default_factory=list)

    def offer(self, state: RobotState, own_tick: int) -> None:
        """A state off the wire, while this robot is at `own_tick`."""
        if abs(state.tick - own_tick) > self.window_ticks or not (
            state.tick - self.window_ticks <= state.zmp_tick <= state.tick
        ):
            self.refused += 1
            return
        if state.tick <= self.raw_latest_tick:
            self.duplicates += 1
            return
        if self.raw_latest_tick >= 0:
            self.missing += state.tick - self.raw_latest_tick - 1
        self.raw_latest_tick = state.tick
        sent_ns = self.time.ns(state.tick + 1)
        arrivals = [sent_ns] if self.link is None else self.link.plan(sent_ns)
        for arrive_ns in arrivals:
            self._pending.append((arrive_ns, state.seq, state))

    def visible(self, now_ns: int) -> RobotState | None:
        """The newest state arrived by now (sim time)."""
        if not self._pending:
            return self.latest
        ready = [p for p in self._pending if p[0] <= now_ns]
        if not ready:
            return self.latest
        self._pending = [p for p in self._pending if p[0] > now_ns]
        for arrive_ns, _, state in sorted(ready, key=lambda p: p[0]):
            if self.link is not None:
                self.link.on_delivered(state.seq, self.time.ns(state.tick + 1), arrive_ns)
            if self.latest is not None and state.tick <= self.latest.tick:
                self.stale += 1
                continue
            self.latest = state
            self.latest_arrival_ns = arrive_ns
            self.arrivals.append((state.tick, arrive_ns))
        return self.latest

    def take_arrivals(self) -> list[tuple[int, int]]:
        """(tick, arrival time ns, sim) of each state that became visible since the last call
        (what the recording plots as the link's latency)."""
        arrivals, self.arrivals = self.arrivals, []
        return arrivals

    @property
    def lost(self) -> int:
        """States lost on the way: dropped by the injected link, or never received."""
        dropped = self.link.stats.dropped if self.link is not None else 0
        return dropped + self.missing

    def silent_ticks(self, now_ns: int) -> int:
        """Ticks since a new state last arrived (since the epoch when none has yet)."""
        since = self.time.epoch_ns if self.latest_arrival_ns is None else self.latest_arrival_ns
        return (now_ns - since) // self.time.ts_ns
