"""NTP-style clock offset between two processes over a Zenoh queryable (design.md, Time)."""

from __future__ import annotations

import asyncio

from common.clock import Clock, OffsetSample, best_offset
from common.protocol.codec import Codec, Stamper, encode
from common.protocol.messages import TimeReply, TimeRequest
from common.transport.node import ZenohNode

_REQUESTS: Codec[TimeRequest] = Codec(TimeRequest)
_REPLIES: Codec[TimeReply] = Codec(TimeReply)


def serve_time(node: ZenohNode, key: str, clock: Clock, stamper: Stamper) -> None:
    """Answer time probes on key with this process's clock (t2 at receipt, t3 at reply)."""

    def answer(payload: bytes) -> bytes:
        t2 = clock.now_ns()
        request = _REQUESTS.decode(key, payload)
        reply = TimeReply(**stamper.header(), t1_ns=request.t1_ns, t2_ns=t2, t3_ns=clock.now_ns())
        return encode(reply)

    node.queryable(key, answer)


async def estimate_offset(
    node: ZenohNode,
    key: str,
    clock: Clock,
    stamper: Stamper,
    samples: int = 16,
    timeout_s: float = 1.0,
    spacing_s: float = 0.01,
) -> OffsetSample:
    """The peer's clock minus ours, from the lowest-delay of `samples` exchanges.

    Its error is bounded by half that sample's round-trip delay (on loopback, tens of µs).
    """
    found: list[OffsetSample] = []
    for _ in range(samples):
        t1 = clock.now_ns()
        request = TimeRequest(**stamper.header(), t1_ns=t1)
        payloads = await node.query(key, encode(request), timeout_s)
        t4 = clock.now_ns()
        reply = _REPLIES.decode(key, payloads[0])
        if reply.t1_ns == t1:
            found.append(OffsetSample.from_times(t1, reply.t2_ns, reply.t3_ns, t4))
        await asyncio.sleep(spacing_s)
    return best_offset(found)
