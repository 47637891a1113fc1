"""Encoding and strict decoding of wire messages; every rejection is counted and logged."""

from __future__ import annotations

import logging
import threading
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, TypedDict, TypeVar

import msgspec

from common.errors import TandemError
from common.protocol.messages import Message

M = TypeVar("M", bound=Message)

log = logging.getLogger("tandem.protocol")

_ENCODER = msgspec.msgpack.Encoder()


class ProtocolError(TandemError):
    """A payload that is not a valid message for its key."""

    def __init__(self, key: str, reason: str, kind: str = "ill-formed") -> None:
        self.key = key
        self.reason = reason
        self.kind = kind  # the reason's class: ill-formed, no tag, bad tag, wrong sender, …
        super().__init__(f"rejected message on {key}: {reason}")


def encode(message: Message) -> bytes:
    """msgpack bytes of a message (its tag names its type)."""
    return _ENCODER.encode(message)


class Codec(Generic[M]):
    """The typed decoder of one message type, built once (msgspec validates as it decodes)."""

    def __init__(self, kind: Any) -> None:  # a Message type, or a union of them
        self.kind = kind
        self._decoder = msgspec.msgpack.Decoder(kind)

    def decode(self, key: str, payload: bytes) -> M:
        """The message, or ProtocolError naming the key and what is wrong."""
        try:
            return self._decoder.decode(payload)
        except (msgspec.DecodeError, msgspec.ValidationError) as exc:
            raise ProtocolError(key, str(exc)) from exc


@dataclass
class Rejections:
    """Counts of rejected payloads per key, and per key and reason; logs the first few of each
    key and then every 100th."""

    counts: Counter[str] = field(default_factory=Counter)
    by_reason: Counter[tuple[str, str]] = field(default_factory=Counter)
    last_reason: dict[str, str] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def record(self, error: ProtocolError) -> None:
        with self._lock:
            self.counts[error.key] += 1
            self.by_reason[error.key, error.kind] += 1
            self.last_reason[error.key] = error.reason
            n = self.counts[error.key]
        if n <= 3 or n % 100 == 0:
            log.warning("%s (%d rejected on this key)", error, n)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def as_dict(self) -> dict[str, dict[str, int]]:
        """key → reason → count (what a run's metrics report)."""
        out: dict[str, dict[str, int]] = {}
        with self._lock:
            for (key, kind), n in sorted(self.by_reason.items()):
                out.setdefault(key, {})[kind] = n
        return out


class Header(TypedDict):
    """The fields every message starts with (see messages.Message)."""

    sender: str
    seq: int
    sent_ns: int


class Stamper:
    """Fills the common header: sender, a per-sender sequence number and the sender's clock."""

    def __init__(self, sender: str, now_ns: Callable[[], int]) -> None:
        self.sender = sender
        self._now_ns = now_ns
        self._seq = 0
        self._lock = threading.Lock()

    def header(self) -> Header:
        with self._lock:
            seq = self._seq
            self._seq += 1
        return {"sender": self.sender, "seq": seq, "sent_ns": self._now_ns()}
