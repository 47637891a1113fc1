"""Raw taps on an open session, for tools that inspect a run (deploy/inspect.py): every sample
under a key expression as it comes — key, payload bytes, attachment, arrival time — and the
liveliness tokens present. Apart from the typed inboxes the processes read: nothing here decodes,
verifies or queues (the tool decodes with common/protocol/codec.py)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from common.transport.session import ZenohSession, callback_handler


@dataclass(frozen=True)
class RawSample:
    """One sample off the wire."""

    key: str
    payload: bytes
    attachment: bytes | None
    arrived_ns: int  # wall clock (time.time_ns) at the tap


def tap(session: ZenohSession, key_expr: str, on_sample: Callable[[RawSample], None]) -> Any:
    """Call on_sample (on the zenoh thread: it must be quick) for every put under key_expr;
    the subscriber goes with the session."""

    def deliver(sample: zenoh.Sample) -> None:
        if sample.kind != zenoh.SampleKind.PUT:
            return
        attachment = sample.attachment
        on_sample(
            RawSample(
                str(sample.key_expr),
                sample.payload.to_bytes(),
                None if attachment is None else attachment.to_bytes(),
                time.time_ns(),
            )
        )

    return session.raw.declare_subscriber(key_expr, callback_handler(deliver))


def alive_tokens(session: ZenohSession, key_expr: str, timeout_s: float = 1.0) -> list[str]:
    """The liveliness tokens present under key_expr (each process of a run holds one)."""
    replies = session.raw.liveliness().get(key_expr, timeout=timeout_s)
    found = []
    for reply in replies:
        if reply.ok is not None:
            found.append(str(reply.ok.key_expr))
    return sorted(found)
