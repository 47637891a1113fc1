"""Time for every process: a wall clock and a sim clock behind one interface (docs/protocol.md).

Both count nanoseconds since the Unix epoch, so plan datetimes mean the same on either: the sim
clock starts at SIM_EPOCH. Process code reads time only through a Clock.
"""

from __future__ import annotations

import asyncio
import heapq
import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Protocol

from common.errors import TandemError

SIM_EPOCH = datetime(2024, 5, 30, tzinfo=UTC)
"""Sim time 0 (the paper's publication date)."""

_NS = 1_000_000_000


class ClockError(TandemError):
    """A clock was used in a way it cannot serve (e.g. moved backwards)."""


def to_datetime(t_ns: int) -> datetime:
    """UTC datetime of a clock reading (µs resolution, as datetimes have)."""
    seconds, nanos = divmod(t_ns, _NS)
    return datetime.fromtimestamp(seconds, UTC).replace(microsecond=nanos // 1000)


def from_datetime(moment: datetime) -> int:
    """Clock reading of a timezone-aware datetime."""
    if moment.tzinfo is None:
        raise ClockError(f"datetime {moment.isoformat()} has no timezone")
    delta = moment - datetime(1970, 1, 1, tzinfo=UTC)
    return (delta.days * 86_400 + delta.seconds) * _NS + delta.microseconds * 1000


@dataclass(frozen=True)
class Timebase:
    """A run's ticks, seconds and nanoseconds in one place: tick k begins at the epoch plus
    k·Ts (sim time starts at SIM_EPOCH)."""

    ts_s: float
    epoch_ns: int = field(default_factory=lambda: from_datetime(SIM_EPOCH))

    @property
    def ts_ns(self) -> int:
        return round(self.ts_s * _NS)

    def ns(self, tick: int) -> int:
        """The clock reading at which tick `tick` begins."""
        return self.epoch_ns + tick * self.ts_ns

    def tick_at(self, t_ns: int) -> int:
        """The tick running at clock reading t_ns (the last that began by then)."""
        return (t_ns - self.epoch_ns) // self.ts_ns

    def seconds(self, t_ns: int) -> float:
        """Sim seconds since the epoch of a clock reading."""
        return (t_ns - self.epoch_ns) / _NS

    def tick_of_seconds(self, t_s: float) -> int:
        """The tick nearest a sim time (s since the epoch)."""
        return round(t_s / self.ts_s)


class Cancellable(Protocol):
    def cancel(self) -> None: ...


class Clock(Protocol):
    """What process code may know about time."""

    def now_ns(self) -> int:
        """Now, in ns since the Unix epoch, in this clock's time base."""
        ...

    async def sleep_until(self, t_ns: int) -> None:
        """Return once the clock reads t_ns or later."""
        ...

    def call_at(self, t_ns: int, callback: Callable[[], None]) -> Cancellable:
        """Run callback in the event loop once the clock reads t_ns."""
        ...


class WallClock:
    """UTC wall time, optionally offset (to play a host whose clock is off)."""

    SPIN_S = 0.002  # the last 2 ms of a sleep yield in a loop: asyncio timers are ms-coarse

    def __init__(self, offset_ns: int = 0) -> None:
        self.offset_ns = offset_ns

    def now_ns(self) -> int:
        return time.time_ns() + self.offset_ns

    async def sleep_until(self, t_ns: int) -> None:
        remaining = (t_ns - self.now_ns()) / _NS
        if remaining > self.SPIN_S:
            await asyncio.sleep(remaining - self.SPIN_S)
        while self.now_ns() < t_ns:
            await asyncio.sleep(0)

    def call_at(self, t_ns: int, callback: Callable[[], None]) -> Cancellable:
        delay = max(0.0, (t_ns - self.now_ns()) / _NS)
        return asyncio.get_running_loop().call_later(delay, callback)


class _Timer:
    """A sim-clock timer (hashable by identity, so holders can keep them in sets)."""

    __slots__ = ("callback", "t_ns")

    def __init__(self, t_ns: int, callback: Callable[[], None]) -> None:
        self.t_ns = t_ns
        self.callback: Callable[[], None] | None = callback

    def cancel(self) -> None:
        self.callback = None


class SimClock:
    """Sim time, advanced by the clock master's ticks; sleepers wake when their time comes.

    Used from one event loop thread. Time never moves backwards.
    """

    def __init__(self, start_ns: int | None = None) -> None:
        self._now = from_datetime(SIM_EPOCH) if start_ns is None else start_ns
        self._timers: list[tuple[int, int, _Timer]] = []
        self._order = itertools.count()

    def now_ns(self) -> int:
        return self._now

    def advance_to(self, t_ns: int) -> None:
        """Move to t_ns and run every timer due by then, in time order."""
        if t_ns < self._now:
            raise ClockError(f"sim clock cannot go back from {self._now} to {t_ns} ns")
        while self._timers and self._timers[0][0] <= t_ns:
            _, _, timer = heapq.heappop(self._timers)
            self._now = max(self._now, timer.t_ns)
            if timer.callback is not None:
                timer.callback()
        self._now = t_ns

    def call_at(self, t_ns: int, callback: Callable[[], None]) -> Cancellable:
        timer = _Timer(t_ns, callback)
        if t_ns <= self._now:
            asyncio.get_running_loop().call_soon(callback)
            timer.callback = None
        else:
            heapq.heappush(self._timers, (t_ns, next(self._order), timer))
        return timer

    async def sleep_until(self, t_ns: int) -> None:
        if t_ns <= self._now:
            return
        future: asyncio.Future[None] = asyncio.get_running_loop().create_future()

        def wake() -> None:
            if not future.done():
                future.set_result(None)

        timer = self.call_at(t_ns, wake)
        try:
            await future
        finally:
            timer.cancel()


@dataclass(frozen=True)
class OffsetSample:
    """One NTP exchange: offset = ((t2 − t1) + (t3 − t4)) / 2, delay = (t4 − t1) − (t3 − t2)."""

    offset_ns: float
    delay_ns: int

    @classmethod
    def from_times(cls, t1: int, t2: int, t3: int, t4: int) -> OffsetSample:
        return cls(((t2 - t1) + (t3 - t4)) / 2, (t4 - t1) - (t3 - t2))


def best_offset(samples: list[OffsetSample]) -> OffsetSample:
    """The lowest-delay sample: its offset has the smallest error bound (delay / 2)."""
    if not samples:
        raise ClockError("no clock-offset samples")
    return min(samples, key=lambda s: s.delay_ns)


class OffsetClock:
    """A clock read in a peer's time base: local time plus the estimated offset."""

    def __init__(self, base: WallClock, offset_ns: int) -> None:
        self.base = base
        self.offset_ns = offset_ns

    def now_ns(self) -> int:
        return self.base.now_ns() + self.offset_ns

    async def sleep_until(self, t_ns: int) -> None:
        await self.base.sleep_until(t_ns - self.offset_ns)

    def call_at(self, t_ns: int, callback: Callable[[], None]) -> Cancellable:
        return self.base.call_at(t_ns - self.offset_ns, callback)
