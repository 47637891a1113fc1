"""One process's Zenoh session, for loops that wait with deadlines (the robots' and the world's
tick loops) and, through `common.transport.node`, for asyncio code.

Callbacks run on zenoh-owned threads: each decodes and validates the payload (msgspec takes
microseconds and never blocks; a bad payload is counted and dropped there) and hands the
message to an `Inbox`: a C-level queue that a waiting thread takes from with a timeout, woken
directly (no event loop between: decision record 0003). Every wait has a deadline.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Generic, Protocol, TypeVar

import zenoh

from common.protocol.codec import Codec, ProtocolError, Rejections, encode
from common.protocol.messages import Message
from common.transport.config import SessionConfig, TransportError

M = TypeVar("M", bound=Message)

log = logging.getLogger("tandem.transport")


def callback_handler(
    callback: Callable[[Any], None], drop: Callable[[], None] | None = None
) -> zenoh.handlers.Callback[Any]:
    """A zenoh callback handler: every callback here only decodes, copies and queues (or, for
    time replies, reads a clock): none blocks."""
    return zenoh.handlers.Callback(callback, drop)


@dataclass(frozen=True)
class Arrival(Generic[M]):
    """A decoded message and when it arrived (the session's clock, ns)."""

    arrived_ns: int
    message: M


Verify = Callable[[str, bytes, bytes | None], bytes]
"""(key, payload, attachment) → the payload to decode, or ProtocolError (a message's
authentication: common/protocol/auth.py RunAuth.verify)."""
Attach = Callable[[str, bytes], bytes]
"""(key, payload) → the attachment to send with it (RunAuth.attach)."""


class Inbox(Generic[M]):
    """Decoded messages of one key, newest last; bounded (the oldest goes when full, counted).

    `get(timeout_s)` blocks the calling thread (never an event loop's); `take_all()` does not
    wait; `latest` is the newest message ever received. `on_arrival` (set by the asyncio face)
    is called on the delivering thread after each message is queued.
    """

    def __init__(
        self,
        key: str,
        codec: Codec[M],
        maxsize: int,
        rejections: Rejections,
        overflows: Counter[str],
        now_ns: Callable[[], int],
        verify: Verify | None = None,
    ) -> None:
        self.key = key
        self.maxsize = maxsize
        self._codec = codec
        self._rejections = rejections
        self._overflows = overflows
        self._verify = verify
        self._now_ns = now_ns
        self._queue: queue.SimpleQueue[Arrival[M]] = queue.SimpleQueue()
        self.received = 0
        self.latest: Arrival[M] | None = None
        self.on_arrival: Callable[[], None] | None = None
        self.on_close: Callable[[], None] | None = None
        self.closed = False
        self._last_seq = -1

    def deliver(self, payload: bytes, attachment: bytes | None = None) -> None:
        """One payload off the wire: verified, decoded, queued; a bad one counted and dropped.
        A key has one publisher, whose messages arrive in order, so one whose `seq` is not
        after the last one taken is a replay: dropped at the door (a flood of replays never
        pushes a genuine message out of the bounded queue)."""
        if self.closed:
            return
        try:
            if self._verify is not None:
                payload = self._verify(self.key, payload, attachment)
            message = self._codec.decode(self.key, payload)
            if message.seq <= self._last_seq:
                raise ProtocolError(
                    self.key, f"replayed: seq {message.seq} ≤ {self._last_seq}", kind="replayed"
                )
        except ProtocolError as error:
            self._rejections.record(error)
            return
        self._last_seq = message.seq
        arrival = Arrival(self._now_ns(), message)
        self.received += 1
        self.latest = arrival
        if self._queue.qsize() >= self.maxsize:
            try:
                self._queue.get_nowait()
                self._overflows[self.key] += 1
            except queue.Empty:
                pass
        self._queue.put(arrival)
        hook = self.on_arrival
        if hook is not None:
            hook()

    def get_arrival(self, timeout_s: float) -> Arrival[M]:
        """The next message with its arrival time; TimeoutError (naming the key) after
        timeout_s."""
        try:
            return self._queue.get(timeout=max(timeout_s, 0.0))
        except queue.Empty:
            raise TimeoutError(f"no valid message on {self.key} within {timeout_s} s") from None

    def get(self, timeout_s: float) -> M:
        """The next message; TimeoutError (naming the key) after timeout_s."""
        return self.get_arrival(timeout_s).message

    def poll(self) -> Arrival[M] | None:
        """The next message already here, or None."""
        try:
            return self._queue.get_nowait()
        except queue.Empty:
            return None

    def take_all(self) -> list[M]:
        """Every message already here, oldest first, without waiting."""
        out = []
        while (arrival := self.poll()) is not None:
            out.append(arrival.message)
        return out

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            if self.on_close is not None:
                self.on_close()


class Publisher:
    """Puts messages on one key."""

    def __init__(
        self, key: str, send: Callable[[bytes, bytes | None], None], attach: Attach | None = None
    ) -> None:
        self.key = key
        self._send = send
        self._attach = attach
        self.on_close: Callable[[], None] | None = None
        self.closed = False

    def put(self, message: Message) -> None:
        self.put_raw(encode(message))

    def put_raw(self, payload: bytes) -> None:
        """Bytes as they are (also for tests of what receivers do with garbage)."""
        if not self.closed:
            attachment = None if self._attach is None else self._attach(self.key, payload)
            self._send(payload, attachment)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            if self.on_close is not None:
                self.on_close()


class Bus(Protocol):
    """What a process's loops need of the network: a Zenoh session, or an in-process bus
    (common/transport/local.py) that behaves alike. With a RunAuth every message it publishes
    is tagged as its role's and every message it receives is verified before it is decoded
    (common/protocol/auth.py)."""

    rejections: Rejections
    overflows: Counter[str]

    def publisher(self, key: str) -> Publisher: ...

    def inbox(self, key: str, kind: Any, maxsize: int = 256) -> Inbox[Any]: ...

    def liveliness_token(self, key: str) -> None: ...

    def on_liveliness(self, key: str, callback: Callable[[str, bool], None]) -> None: ...


class ZenohSession:
    """A Zenoh session (`with ZenohSession(config) as session:`): publishers, inboxes,
    liveliness; every entity is undeclared and the session closed on exit (a zenoh-python
    process with an open session does not exit)."""

    def __init__(self, config: SessionConfig, now_ns: Callable[[], int] = time.time_ns) -> None:
        self.config = config
        self.auth = config.auth
        self.now_ns = now_ns  # what arrivals are stamped with
        self.rejections = Rejections()
        self.overflows: Counter[str] = Counter()
        self._session: zenoh.Session | None = None
        self._closers: list[Callable[[], None]] = []
        self._lock = threading.Lock()

    @property
    def raw(self) -> zenoh.Session:
        if self._session is None:
            raise TransportError("the zenoh session is not open: use `with ZenohSession(...)`")
        return self._session

    def open(self) -> ZenohSession:
        try:
            self._session = zenoh.open(self.config.to_zenoh())
        except zenoh.ZError as exc:
            cfg = self.config
            raise TransportError(
                f"cannot open a zenoh session ({cfg.mode}, listen={list(cfg.listen)}, "
                f"connect={list(cfg.connect)}): {exc}; is the port free?"
            ) from exc
        return self

    def __enter__(self) -> ZenohSession:
        return self.open()

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        with self._lock:
            closers, self._closers = self._closers, []
        for closer in reversed(closers):
            try:
                closer()
            except Exception:  # a half-declared entity must not keep the session open
                log.exception("closing a zenoh entity failed")
        if self._session is not None:
            session, self._session = self._session, None
            session.close()

    def _keep(self, closer: Callable[[], None]) -> None:
        with self._lock:
            self._closers.append(closer)

    def publisher(self, key: str) -> Publisher:
        """A publisher on key, batched (not `express`): an express message is a batch of its
        own and a link's queue holds only a few batches, so a receiver starved of CPU for a
        millisecond made Zenoh drop lockstep commands (docs/decisions); batched, the queue
        holds hundreds."""
        raw = self.raw.declare_publisher(key)

        def send(payload: bytes, attachment: bytes | None) -> None:
            raw.put(payload, attachment=attachment)

        publisher = Publisher(key, send, None if self.auth is None else self.auth.attach)
        publisher.on_close = raw.undeclare
        self._keep(publisher.close)
        return publisher

    def inbox(self, key: str, kind: Any, maxsize: int = 256) -> Inbox[Any]:
        """Decoded messages of one type (or a union of types) on key (verified first)."""
        verify = None if self.auth is None else self.auth.verify
        inbox: Inbox[Any] = Inbox(
            key, Codec(kind), maxsize, self.rejections, self.overflows, self.now_ns, verify
        )

        def on_sample(sample: zenoh.Sample) -> None:
            attachment = sample.attachment
            inbox.deliver(
                sample.payload.to_bytes(), None if attachment is None else attachment.to_bytes()
            )

        subscriber = self.raw.declare_subscriber(key, callback_handler(on_sample))
        inbox.on_close = subscriber.undeclare
        self._keep(inbox.close)
        return inbox

    def liveliness_token(self, key: str) -> None:
        token = self.raw.liveliness().declare_token(key)
        self._keep(token.undeclare)

    def on_liveliness(self, key: str, callback: Callable[[str, bool], None]) -> None:
        """callback(key, alive) on the zenoh thread for every token under `key`, present ones
        first (it must not block)."""

        def on_sample(sample: zenoh.Sample) -> None:
            callback(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        subscriber = self.raw.liveliness().declare_subscriber(
            key, callback_handler(on_sample), history=True
        )
        self._keep(subscriber.undeclare)
