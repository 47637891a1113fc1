"""An asyncio face over `ZenohSession` (zenoh-python has no asyncio API of its own), for the
plan exchange, clock sync and tools.

Callbacks run on zenoh-owned threads: they decode into the session's `Inbox` (never blocking)
and, when a coroutine waits, wake the event loop with `call_soon_threadsafe`. A bad payload is
counted and skipped: a receiver never dies of its input.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections import Counter
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any, Generic, TypeVar, overload

import zenoh

from common.clock import Cancellable, Clock
from common.protocol.codec import Rejections, encode
from common.protocol.messages import Message
from common.transport.config import SessionConfig, TransportError
from common.transport.impairment import ImpairedLink
from common.transport.session import Arrival, Inbox, ZenohSession

M = TypeVar("M", bound=Message)

log = logging.getLogger("tandem.transport")

__all__ = ["Arrival", "Publisher", "Subscription", "ZenohNode"]


class _Waker:
    """Wakes one coroutine waiting on the event loop from a zenoh thread."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop
        self._waiter: asyncio.Future[None] | None = None

    def arm(self) -> asyncio.Future[None]:
        self._waiter = self._loop.create_future()
        return self._waiter

    def disarm(self) -> None:
        self._waiter = None

    def wake(self) -> None:
        waiter = self._waiter
        if waiter is not None:
            with contextlib.suppress(RuntimeError):  # a closed loop: the process is going away
                self._loop.call_soon_threadsafe(_resolve, waiter)


def _resolve(waiter: asyncio.Future[None]) -> None:
    if not waiter.done():
        waiter.set_result(None)


class Subscription(Generic[M]):
    """Decoded messages of one key for coroutines: `await next(timeout_s)`, `async for`,
    `take_all()`, `latest` (the session's Inbox underneath)."""

    def __init__(self, inbox: Inbox[M], loop: asyncio.AbstractEventLoop) -> None:
        self._inbox = inbox
        self._waker = _Waker(loop)
        inbox.on_arrival = self._waker.wake
        self.key = inbox.key

    @property
    def inbox(self) -> Inbox[M]:
        """The blocking face of the same messages (for code run in a thread)."""
        return self._inbox

    @property
    def latest(self) -> Arrival[M] | None:
        return self._inbox.latest

    @property
    def received(self) -> int:
        return self._inbox.received

    async def next_arrival(self, timeout_s: float) -> Arrival[M]:
        """The next valid message with its arrival time (TimeoutError names the key)."""
        loop = asyncio.get_running_loop()
        give_up = loop.time() + timeout_s
        while True:
            waiter = self._waker.arm()  # armed first: a message arriving now wakes us
            arrival = self._inbox.poll()
            if arrival is not None:
                self._waker.disarm()
                return arrival
            if self._inbox.closed:
                self._waker.disarm()
                raise TransportError(f"subscription to {self.key} was closed")
            remaining = give_up - loop.time()
            try:
                if remaining <= 0:
                    raise TimeoutError
                await asyncio.wait_for(waiter, remaining)
            except TimeoutError:
                self._waker.disarm()
                raise TimeoutError(f"no valid message on {self.key} within {timeout_s} s") from None

    async def next(self, timeout_s: float) -> M:
        """The next valid message within timeout_s (TimeoutError names the key)."""
        return (await self.next_arrival(timeout_s)).message

    async def arrivals(self) -> AsyncIterator[Arrival[M]]:
        """Messages with their arrival times, in arrival order, until the subscription closes."""
        while True:
            try:
                yield await self.next_arrival(3600.0)
            except TransportError:
                return

    def __aiter__(self) -> AsyncIterator[M]:
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[M]:
        async for arrival in self.arrivals():
            yield arrival.message

    def take_all(self) -> list[M]:
        """Every message already here, without waiting."""
        return self._inbox.take_all()

    def close(self) -> None:
        self._inbox.close()
        self._waker.wake()


@dataclass
class _Pending:
    handles: set[Cancellable] = field(default_factory=set)


class Publisher:
    """Puts messages on one key, through an impaired link when one is given (real time: the
    link's delay is a real wait on the node's clock)."""

    def __init__(self, node: ZenohNode, key: str, link: ImpairedLink | None) -> None:
        self.key = key
        self.link = link
        self._clock = node.clock
        self._publisher = node.session.publisher(key)
        self._pending = _Pending()
        self._closed = False

    def put(self, message: Message) -> None:
        payload = encode(message)
        if self.link is None:
            self._publisher.put_raw(payload)
            return
        send_ns = self._clock.now_ns()
        for arrive_ns in self.link.plan(send_ns):
            self._schedule(payload, message.seq, send_ns, arrive_ns)

    def put_raw(self, payload: bytes) -> None:
        """Bytes as they are (for tests of what receivers do with garbage)."""
        self._publisher.put_raw(payload)

    def _schedule(self, payload: bytes, seq: int, send_ns: int, arrive_ns: int) -> None:
        link = self.link
        assert link is not None
        handle: Cancellable | None = None

        def deliver() -> None:
            self._pending.handles.discard(handle)
            if not self._closed:
                link.on_delivered(seq, send_ns, arrive_ns)
                self._publisher.put_raw(payload)

        handle = self._clock.call_at(arrive_ns, deliver)
        self._pending.handles.add(handle)

    def close(self) -> None:
        self._closed = True
        for handle in list(self._pending.handles):
            handle.cancel()
        self._pending.handles.clear()
        self._publisher.close()


class LivelinessWatch:
    """(key, alive) events for liveliness tokens under a key expression, present ones first."""

    def __init__(self, node: ZenohNode, key: str) -> None:
        self.key = key
        self._events: asyncio.Queue[tuple[str, bool] | None] = asyncio.Queue()
        loop = node.loop

        def on_change(changed: str, alive: bool) -> None:
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(self._events.put_nowait, (changed, alive))

        node.session.on_liveliness(key, on_change)

    def __aiter__(self) -> AsyncIterator[tuple[str, bool]]:
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[tuple[str, bool]]:
        while (event := await self._events.get()) is not None:
            yield event

    def close(self) -> None:
        self._events.put_nowait(None)


class ZenohNode:
    """One process's Zenoh session with an asyncio face. Use as `async with ZenohNode(...)`."""

    def __init__(self, config: SessionConfig, clock: Clock) -> None:
        self.config = config
        self.clock = clock
        self._session: ZenohSession | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._closers: list[Callable[[], None]] = []

    @property
    def session(self) -> ZenohSession:
        if self._session is None:
            raise TransportError("the zenoh session is not open: use `async with ZenohNode(...)`")
        return self._session

    @property
    def raw(self) -> zenoh.Session:
        return self.session.raw

    @property
    def rejections(self) -> Rejections:
        return self.session.rejections

    @property
    def overflows(self) -> Counter[str]:
        return self.session.overflows

    @property
    def loop(self) -> asyncio.AbstractEventLoop:
        assert self._loop is not None
        return self._loop

    async def __aenter__(self) -> ZenohNode:
        self._loop = asyncio.get_running_loop()
        session = ZenohSession(self.config, self.clock.now_ns)
        self._session = await asyncio.to_thread(session.open)
        return self

    async def __aexit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.close()

    async def close(self) -> None:
        for closer in reversed(self._closers):
            try:
                closer()
            except Exception:  # a half-declared entity must not keep the session open
                log.exception("closing a zenoh entity failed")
        self._closers.clear()
        if self._session is not None:
            session, self._session = self._session, None
            await asyncio.to_thread(session.close)

    def publisher(self, key: str, link: ImpairedLink | None = None) -> Publisher:
        publisher = Publisher(self, key, link)
        self._closers.append(publisher.close)
        return publisher

    @overload
    def subscribe(self, key: str, kind: type[M], maxsize: int = 256) -> Subscription[M]: ...

    @overload
    def subscribe(self, key: str, kind: object, maxsize: int = 256) -> Subscription[Any]: ...

    def subscribe(self, key: str, kind: Any, maxsize: int = 256) -> Subscription[Any]:
        """Decoded messages of one type (or a union of types) on key."""
        subscription: Subscription[Any] = Subscription(
            self.session.inbox(key, kind, maxsize), self.loop
        )
        self._closers.append(subscription.close)
        return subscription

    def liveliness_token(self, key: str) -> None:
        self.session.liveliness_token(key)

    def watch_liveliness(self, key: str) -> LivelinessWatch:
        watch = LivelinessWatch(self, key)
        self._closers.append(watch.close)
        return watch
