"""Clocks: datetime mapping, the sim clock's timers, NTP offset arithmetic."""

from __future__ import annotations

import asyncio
from datetime import UTC, datetime, timedelta, timezone

import pytest

from common.clock import (
    SIM_EPOCH,
    ClockError,
    OffsetSample,
    SimClock,
    best_offset,
    from_datetime,
    to_datetime,
)


def test_datetime_round_trip_at_microsecond_resolution() -> None:
    moment = datetime(2026, 12, 14, 3, 4, 5, 678901, tzinfo=UTC)
    assert to_datetime(from_datetime(moment)) == moment
    shifted = moment.astimezone(timezone(timedelta(hours=5)))
    assert from_datetime(shifted) == from_datetime(moment)
    with pytest.raises(ClockError, match="no timezone"):
        from_datetime(datetime(2026, 1, 1))


async def test_sim_clock_wakes_sleepers_in_time_order() -> None:
    clock = SimClock()
    assert clock.now_ns() == from_datetime(SIM_EPOCH)
    woke: list[tuple[str, int]] = []

    async def sleeper(name: str, at_ns: int) -> None:
        await clock.sleep_until(at_ns)
        woke.append((name, clock.now_ns()))

    start = clock.now_ns()
    tasks = [asyncio.create_task(sleeper(n, start + d)) for n, d in (("b", 20), ("a", 10))]
    await asyncio.sleep(0)
    clock.advance_to(start + 15)
    await asyncio.sleep(0)
    assert woke == [("a", start + 15)]
    clock.advance_to(start + 30)
    await asyncio.gather(*tasks)
    assert [n for n, _ in woke] == ["a", "b"]
    with pytest.raises(ClockError, match="cannot go back"):
        clock.advance_to(start)


async def test_sim_clock_call_at_and_cancel() -> None:
    clock = SimClock(start_ns=0)
    calls: list[int] = []
    clock.call_at(5, lambda: calls.append(clock.now_ns()))
    cancelled = clock.call_at(6, lambda: calls.append(-1))
    cancelled.cancel()
    clock.advance_to(10)
    assert calls == [5]


def test_ntp_offset_is_exact_for_symmetric_delay() -> None:
    """Peer 250 ms ahead, 1 ms each way, 0.2 ms service: offset 250 ms, delay 2 ms."""
    t1 = 1_000_000_000
    t2 = t1 + 1_000_000 + 250_000_000
    t3 = t2 + 200_000
    t4 = t3 - 250_000_000 + 1_000_000
    sample = OffsetSample.from_times(t1, t2, t3, t4)
    assert sample.offset_ns == 250_000_000
    assert sample.delay_ns == 2_000_000


def test_best_offset_keeps_the_lowest_delay_sample() -> None:
    samples = [
        OffsetSample(251e6, 5_000_000),
        OffsetSample(250.1e6, 300_000),
        OffsetSample(249e6, 900_000),
    ]
    assert best_offset(samples).offset_ns == 250.1e6
    with pytest.raises(ClockError):
        best_offset([])


def test_the_timebase_converts_ticks_seconds_and_nanoseconds_both_ways() -> None:
    """Tick k begins at epoch + k·Ts; a reading inside a tick is that tick; seconds since the
    epoch round to the nearest tick (Ts = 10 ms, exact in integer nanoseconds)."""
    from common.clock import SIM_EPOCH, Timebase, from_datetime

    time = Timebase(0.01)
    assert time.epoch_ns == from_datetime(SIM_EPOCH) and time.ts_ns == 10_000_000
    for k in (0, 1, 999, 10**9):
        assert time.tick_at(time.ns(k)) == k
        assert time.tick_at(time.ns(k) + time.ts_ns - 1) == k
        assert time.tick_of_seconds(time.seconds(time.ns(k))) == k
