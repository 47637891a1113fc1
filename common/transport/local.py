"""An in-process bus with a Zenoh session's face (`Bus`): processes played by threads of one
process talk through it as they would over Zenoh — messages encoded, authenticated and decoded
as on the wire, each receiver's inbox bounded, liveliness tokens seen come and go. The loops
cannot tell it from a network, so an in-process run is the same run (common/robot/inprocess.py).
"""

from __future__ import annotations

import threading
import time
from collections import Counter, defaultdict
from collections.abc import Callable
from typing import Any

from common.protocol.auth import RunAuth
from common.protocol.codec import Codec, Rejections
from common.transport.session import Inbox, Publisher


def _matches(expression: str, key: str) -> bool:
    """Zenoh's key-expression match for what the loops use: exact keys and a trailing `*`
    (one chunk)."""
    if expression.endswith("/*"):
        prefix = expression[:-1]
        return key.startswith(prefix) and "/" not in key[len(prefix) :]
    return expression == key


class LocalBus:
    """The shared medium: who listens on which key, which liveliness tokens exist."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._inboxes: dict[str, list[Inbox[Any]]] = defaultdict(list)
        self._tokens: Counter[str] = Counter()
        self._watchers: list[tuple[str, Callable[[str, bool], None]]] = []

    def session(
        self, auth: RunAuth | None = None, now_ns: Callable[[], int] = time.time_ns
    ) -> LocalSession:
        """One process's view of the bus (with `auth`, tagging and verifying as over Zenoh)."""
        return LocalSession(self, auth, now_ns)

    def send(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        with self._lock:
            receivers = list(self._inboxes.get(key, ()))
        for inbox in receivers:
            inbox.deliver(payload, attachment)

    def attach(self, inbox: Inbox[Any]) -> None:
        with self._lock:
            self._inboxes[inbox.key].append(inbox)

    def detach(self, inbox: Inbox[Any]) -> None:
        with self._lock:
            if inbox in self._inboxes[inbox.key]:
                self._inboxes[inbox.key].remove(inbox)

    def token(self, key: str, alive: bool) -> None:
        with self._lock:
            before = self._tokens[key] > 0
            self._tokens[key] += 1 if alive else -1
            after = self._tokens[key] > 0
            watchers = [cb for expression, cb in self._watchers if _matches(expression, key)]
        if before != after:
            for callback in watchers:
                callback(key, after)

    def watch(self, expression: str, callback: Callable[[str, bool], None]) -> None:
        with self._lock:
            self._watchers.append((expression, callback))
            present = [k for k, n in self._tokens.items() if n > 0 and _matches(expression, k)]
        for key in present:
            callback(key, True)

    def unwatch(self, callback: Callable[[str, bool], None]) -> None:
        with self._lock:
            self._watchers = [(e, cb) for e, cb in self._watchers if cb is not callback]


class LocalSession:
    """A process's session on a LocalBus: the `Bus` protocol, closed like a Zenoh session (its
    tokens go, its inboxes stop)."""

    def __init__(self, bus: LocalBus, auth: RunAuth | None, now_ns: Callable[[], int]) -> None:
        self.bus = bus
        self.auth = auth
        self.now_ns = now_ns
        self.rejections = Rejections()
        self.overflows: Counter[str] = Counter()
        self._closers: list[Callable[[], None]] = []

    def publisher(self, key: str) -> Publisher:
        bus = self.bus

        def send(payload: bytes, attachment: bytes | None) -> None:
            bus.send(key, payload, attachment)

        publisher = Publisher(key, send, None if self.auth is None else self.auth.attach)
        self._closers.append(publisher.close)
        return publisher

    def inbox(self, key: str, kind: Any, maxsize: int = 256) -> Inbox[Any]:
        verify = None if self.auth is None else self.auth.verify
        inbox: Inbox[Any] = Inbox(
            key, Codec(kind), maxsize, self.rejections, self.overflows, self.now_ns, verify
        )
        self.bus.attach(inbox)
        inbox.on_close = lambda: self.bus.detach(inbox)
        self._closers.append(inbox.close)
        return inbox

    def liveliness_token(self, key: str) -> None:
        self.bus.token(key, True)
        self._closers.append(lambda: self.bus.token(key, False))

    def on_liveliness(self, key: str, callback: Callable[[str, bool], None]) -> None:
        self.bus.watch(key, callback)
        self._closers.append(lambda: self.bus.unwatch(callback))

    def close(self) -> None:
        closers, self._closers = self._closers, []
        for closer in reversed(closers):
            closer()

    def __enter__(self) -> LocalSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
