"""An asyncio API over zenoh-python's callbacks (zenoh-python has no asyncio API of its own).

Callbacks run on zenoh-owned threads; they only copy the payload and hand it to the event loop
with `call_soon_threadsafe`, never blocking. Queues are bounded; an overflow drops the oldest
item and is counted. Decoding happens on the event loop, where a bad payload is counted, logged
and skipped: a receiver never dies of its input.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
from collections import Counter
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any, Generic, TypeVar, overload

import zenoh

from common.clock import Cancellable, Clock
from common.protocol.codec import Codec, ProtocolError, Rejections, encode
from common.protocol.messages import Message
from common.transport.config import SessionConfig, TransportError
from common.transport.impairment import ImpairedLink

M = TypeVar("M", bound=Message)
T = TypeVar("T")

log = logging.getLogger("tandem.transport")

_CLOSED = object()


def _callback(
    callback: Callable[[Any], None], drop: Callable[[], None] | None = None
) -> zenoh.handlers.Callback[Any]:
    """A zenoh callback handler. Every callback here only decodes, copies and calls
    call_soon_threadsafe (or, for time replies, reads a clock): none blocks.

    zenoh-python's default (`indirect=True`, a Python thread fed by zenoh's) measured no
    slower than running on zenoh's own thread (bench/bench_transport_latency.py).
    """
    return zenoh.handlers.Callback(callback, drop)


class BoundedInbox(Generic[T]):
    """A queue fed from any thread; when full, the oldest item goes and is counted."""

    def __init__(
        self, loop: asyncio.AbstractEventLoop, maxsize: int, name: str, overflows: Counter[str]
    ) -> None:
        self._loop = loop
        self._queue: asyncio.Queue[object] = asyncio.Queue(maxsize)
        self._name = name
        self._overflows = overflows
        self.closed = False

    def offer_threadsafe(self, item: T) -> None:
        """From a zenoh thread: hand the item over without blocking."""
        with contextlib.suppress(RuntimeError):  # a closed loop: the process is going away
            self._loop.call_soon_threadsafe(self._offer, item)

    def _offer(self, item: object) -> None:
        if self.closed:
            return
        if self._queue.full():
            self._queue.get_nowait()
            self._overflows[self._name] += 1
        self._queue.put_nowait(item)

    def close_threadsafe(self) -> None:
        with contextlib.suppress(RuntimeError):
            self._loop.call_soon_threadsafe(self._close)

    def _close(self) -> None:
        if not self.closed:
            self.closed = True
            if self._queue.full():
                self._queue.get_nowait()
            self._queue.put_nowait(_CLOSED)

    def take_all(self) -> list[T]:
        """Every item already queued, without waiting."""
        items: list[T] = []
        while not self._queue.empty():
            item = self._queue.get_nowait()
            if item is _CLOSED:
                self._queue.put_nowait(item)
                break
            items.append(item)  # type: ignore[arg-type]
        return items

    async def get(self) -> T | None:
        """The next item, or None once closed."""
        if self.closed and self._queue.empty():
            return None
        item = await self._queue.get()
        if item is _CLOSED:
            return None
        return item  # type: ignore[return-value]


@dataclass(frozen=True)
class Arrival(Generic[M]):
    """A decoded message and when it became available (the node's clock, ns)."""

    arrived_ns: int
    message: M


class Subscription(Generic[M]):
    """Decoded messages of one key as an async iterator; bad payloads are counted and skipped.

    Decoding and validation happen on the zenoh thread (msgspec takes microseconds and never
    blocks), so a message is available, stamped with its arrival time, before the event loop
    wakes; `latest` reads the newest one without waiting. The loop's wake-up is what
    `async for` adds (bench/bench_transport_latency.py measures both).
    """

    def __init__(self, node: ZenohNode, key: str, codec: Codec[M], maxsize: int) -> None:
        self.key = key
        self._codec = codec
        self._now_ns = node.clock.now_ns
        self._rejections = node.rejections
        self._inbox: BoundedInbox[Arrival[M]] = BoundedInbox(
            node.loop, maxsize, key, node.overflows
        )
        self._lock = threading.Lock()
        self.received = 0
        self.latest: Arrival[M] | None = None
        self._subscriber = node.session.declare_subscriber(
            key, _callback(self._on_sample, self._inbox.close_threadsafe)
        )

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            message = self._codec.decode(self.key, sample.payload.to_bytes())
        except ProtocolError as error:
            self._rejections.record(error)
            return
        arrival = Arrival(self._now_ns(), message)
        with self._lock:
            self.received += 1
            self.latest = arrival
        self._inbox.offer_threadsafe(arrival)

    def __aiter__(self) -> AsyncIterator[M]:
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[M]:
        async for arrival in self.arrivals():
            yield arrival.message

    async def arrivals(self) -> AsyncIterator[Arrival[M]]:
        """Messages with their arrival times, in arrival order."""
        while (arrival := await self._inbox.get()) is not None:
            yield arrival

    def take_all(self) -> list[M]:
        """Every message already handed to the event loop, without waiting."""
        return [arrival.message for arrival in self._inbox.take_all()]

    async def next(self, timeout_s: float) -> M:
        """The next valid message within timeout_s (TimeoutError names the key)."""
        try:
            async with asyncio.timeout(timeout_s):
                async for message in self:
                    return message
        except TimeoutError:
            raise TimeoutError(f"no valid message on {self.key} within {timeout_s} s") from None
        raise TransportError(f"subscription to {self.key} was closed")

    def close(self) -> None:
        self._subscriber.undeclare()
        self._inbox._close()


@dataclass
class _Pending:
    handles: set[Cancellable] = field(default_factory=set)


class Publisher:
    """Puts messages on one key, through an impaired link when one is given."""

    def __init__(self, node: ZenohNode, key: str, link: ImpairedLink | None) -> None:
        self.key = key
        self.link = link
        self._clock = node.clock
        # not `express`: an express message is a batch of its own, and a link's queue holds
        # only a few batches, so a receiver starved of CPU for a millisecond made Zenoh drop
        # lockstep commands (congestion control DROP); batched, the queue holds hundreds
        self._publisher = node.session.declare_publisher(key)
        self._pending = _Pending()
        self._closed = False

    def put(self, message: Message) -> None:
        payload = encode(message)
        if self.link is None:
            self._publisher.put(payload)
            return
        send_ns = self._clock.now_ns()
        for arrive_ns in self.link.plan(send_ns):
            self._schedule(payload, message.seq, send_ns, arrive_ns)

    def put_raw(self, payload: bytes) -> None:
        """Bytes as they are (for tests of what receivers do with garbage)."""
        self._publisher.put(payload)

    def _schedule(self, payload: bytes, seq: int, send_ns: int, arrive_ns: int) -> None:
        link = self.link
        assert link is not None
        handle: Cancellable | None = None

        def deliver() -> None:
            self._pending.handles.discard(handle)
            if not self._closed:
                link.on_delivered(seq, send_ns, arrive_ns)
                self._publisher.put(payload)

        handle = self._clock.call_at(arrive_ns, deliver)
        self._pending.handles.add(handle)

    def close(self) -> None:
        self._closed = True
        for handle in list(self._pending.handles):
            handle.cancel()
        self._pending.handles.clear()
        self._publisher.undeclare()


class LivelinessWatch:
    """(key, alive) events for liveliness tokens under a key expression, present ones first."""

    def __init__(self, node: ZenohNode, key: str, maxsize: int = 64) -> None:
        self.key = key
        self._inbox: BoundedInbox[tuple[str, bool]] = BoundedInbox(
            node.loop, maxsize, f"liveliness:{key}", node.overflows
        )
        self._subscriber = node.session.liveliness().declare_subscriber(
            key,
            _callback(self._on_sample, self._inbox.close_threadsafe),
            history=True,
        )

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self._inbox.offer_threadsafe((str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

    def __aiter__(self) -> AsyncIterator[tuple[str, bool]]:
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[tuple[str, bool]]:
        while (event := await self._inbox.get()) is not None:
            yield event

    def close(self) -> None:
        self._subscriber.undeclare()
        self._inbox._close()


class ZenohNode:
    """One process's Zenoh session with an asyncio face. Use as `async with ZenohNode(...)`."""

    def __init__(self, config: SessionConfig, clock: Clock) -> None:
        self.config = config
        self.clock = clock
        self.rejections = Rejections()
        self.overflows: Counter[str] = Counter()
        self._session: zenoh.Session | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._closers: list[Callable[[], None]] = []

    @property
    def session(self) -> zenoh.Session:
        if self._session is None:
            raise TransportError("the zenoh session is not open: use `async with ZenohNode(...)`")
        return self._session

    @property
    def loop(self) -> asyncio.AbstractEventLoop:
        assert self._loop is not None
        return self._loop

    async def __aenter__(self) -> ZenohNode:
        self._loop = asyncio.get_running_loop()
        zenoh_config = self.config.to_zenoh()
        try:
            self._session = await asyncio.to_thread(zenoh.open, zenoh_config)
        except zenoh.ZError as exc:
            cfg = self.config
            raise TransportError(
                f"cannot open a zenoh session ({cfg.mode}, listen={list(cfg.listen)}, "
                f"connect={list(cfg.connect)}): {exc}; is the port free?"
            ) from exc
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
        subscription: Subscription[Any] = Subscription(self, key, Codec(kind), maxsize)
        self._closers.append(subscription.close)
        return subscription

    def queryable(self, key: str, answer: Callable[[bytes], bytes]) -> None:
        """Answer queries on key with answer(payload) → reply payload.

        `answer` runs on the zenoh thread (it must be quick and never block): that is what
        makes time replies accurate. An exception becomes an error reply, and is logged.
        """

        def on_query(query: zenoh.Query) -> None:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            try:
                query.reply(query.key_expr, answer(payload))
            except Exception as exc:
                log.warning("queryable %s failed: %s", key, exc)
                query.reply_err(str(exc).encode())

        queryable = self.session.declare_queryable(key, _callback(on_query))
        self._closers.append(queryable.undeclare)

    async def query(self, key: str, payload: bytes, timeout_s: float) -> list[bytes]:
        """Replies' payloads to one query; TimeoutError when none came within timeout_s."""
        inbox: BoundedInbox[bytes] = BoundedInbox(self.loop, 64, f"query:{key}", self.overflows)

        def on_reply(reply: zenoh.Reply) -> None:
            if reply.ok is not None:
                inbox.offer_threadsafe(reply.ok.payload.to_bytes())

        self.session.get(
            key,
            _callback(on_reply, inbox.close_threadsafe),
            payload=payload,
            timeout=timeout_s,
        )
        replies: list[bytes] = []
        try:
            async with asyncio.timeout(timeout_s + 1.0):
                while (item := await inbox.get()) is not None:
                    replies.append(item)
        except TimeoutError:
            pass
        if not replies:
            raise TimeoutError(f"no reply on {key} within {timeout_s} s: is its peer running?")
        return replies

    def liveliness_token(self, key: str) -> None:
        token = self.session.liveliness().declare_token(key)
        self._closers.append(token.undeclare)

    def watch_liveliness(self, key: str) -> LivelinessWatch:
        watch = LivelinessWatch(self, key)
        self._closers.append(watch.close)
        return watch
