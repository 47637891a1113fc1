"""Benchmark: one-way latency of a RobotState through our transport vs raw zenoh-python.

Run by hand: `python bench/bench_transport_latency.py [--messages N]`. Two OS processes on
loopback: this one publishes, in turn, a RobotState through `ZenohNode` (encode, publish;
receiver: strict decode on the zenoh thread, then the event loop), the same through a session
with the run's authentication (the keyed BLAKE2b tag in the attachment, checked before decoding:
common/protocol/auth.py), and the same bytes through a raw zenoh publisher (receiver:
zenoh-python's default callback). All read one host clock, so one-way latency is receive time
− the send time carried in the message. Prints p50/p99 of raw, of ours when the message is
available (decoded and validated; tagged and verified too), and of ours when an asyncio task
sees it (plus the event loop's wake-up). Targets: ours p50 ≤ 1.2 × raw, authenticated ≤ 1.3 ×.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import subprocess
import sys
import time

import msgspec
import numpy as np
import zenoh

from common.clock import WallClock
from common.protocol.auth import RunAuth
from common.protocol.codec import Stamper, encode
from common.protocol.keys import RunKeys
from common.protocol.messages import RobotState
from common.transport.config import SessionConfig
from common.transport.node import ZenohNode

OURS, RAW, DONE = "bench/ours", "bench/raw", "bench/done"
RAW_BESIDE = "bench/raw-beside"  # raw, on the authenticated sessions' own link
KEY = bytes(range(32))  # the benchmark's run key
AUTHENTICATED = RunKeys("bench").state("leader")


def _state(stamper: Stamper, tick: int) -> RobotState:
    return RobotState(
        **stamper.header(),
        tick=tick,
        com_x=(0.1, 0.2, 0.3),
        com_y=(0.0, 0.1, 0.0),
        zmp_measured=(0.1, 0.02),
        zmp_reference=(0.1, 0.03),
        support="left",
    )


def _nodes(endpoint: str, role: str, clock: WallClock) -> tuple[ZenohNode, ZenohNode]:
    """The plain session on `endpoint` and the authenticated one on the next port (the
    follower, receiving, listens on both; the leader connects)."""
    port = int(endpoint.rsplit(":", 1)[1])
    beside = (f"tcp/127.0.0.1:{port + 1}",)
    auth = RunAuth(KEY, "bench", role)
    if role == "follower":
        plain, tagged = SessionConfig(listen=(endpoint,)), SessionConfig(listen=beside, auth=auth)
    else:
        plain, tagged = SessionConfig(connect=(endpoint,)), SessionConfig(connect=beside, auth=auth)
    return ZenohNode(plain, clock), ZenohNode(tagged, clock)


async def receive(endpoint: str) -> None:
    clock = WallClock()
    raw_latency: list[int] = []
    node, checked = _nodes(endpoint, "follower", clock)
    async with node, checked:
        decoder = msgspec.msgpack.Decoder(RobotState)

        def on_raw(sample: zenoh.Sample) -> None:
            now = time.time_ns()
            raw_latency.append(now - decoder.decode(sample.payload.to_bytes()).sent_ns)

        beside_latency: list[int] = []

        def on_raw_beside(sample: zenoh.Sample) -> None:
            now = time.time_ns()
            beside_latency.append(now - decoder.decode(sample.payload.to_bytes()).sent_ns)

        node.raw.declare_subscriber(RAW, zenoh.handlers.Callback(on_raw))
        checked.raw.declare_subscriber(RAW_BESIDE, zenoh.handlers.Callback(on_raw_beside))
        ours = node.subscribe(OURS, RobotState, maxsize=100_000)
        verified = checked.subscribe(AUTHENTICATED, RobotState, maxsize=100_000)
        done = node.subscribe(DONE, RobotState)
        print("ready", flush=True)
        available: list[int] = []
        consumed: list[int] = []
        authenticated: list[int] = []

        async def collect() -> None:
            async for arrival in ours.arrivals():
                consumed.append(clock.now_ns() - arrival.message.sent_ns)
                available.append(arrival.arrived_ns - arrival.message.sent_ns)

        async def collect_verified() -> None:
            async for arrival in verified.arrivals():
                authenticated.append(arrival.arrived_ns - arrival.message.sent_ns)

        collectors = [asyncio.create_task(collect()), asyncio.create_task(collect_verified())]
        await done.next(600)
        await asyncio.sleep(0.2)
        for collector in collectors:
            collector.cancel()
    result = {"raw": raw_latency, "ours": available, "ours_in_asyncio": consumed}
    result |= {"ours_authenticated": authenticated, "raw_beside": beside_latency}
    print(json.dumps(result), flush=True)


async def send(endpoint: str, messages: int, period_s: float) -> None:
    clock = WallClock()
    node, signing = _nodes(endpoint, "leader", clock)
    async with node, signing:
        stamper = Stamper("leader", clock.now_ns)
        ours = node.publisher(OURS)
        signed = signing.publisher(AUTHENTICATED)
        raw = node.raw.declare_publisher(RAW, express=True)
        beside = signing.raw.declare_publisher(RAW_BESIDE, express=True)
        await asyncio.sleep(0.5)
        for tick in range(messages):
            ours.put(_state(stamper, tick))
            await asyncio.sleep(period_s / 4)
            signed.put(_state(stamper, tick))
            await asyncio.sleep(period_s / 4)
            raw.put(encode(_state(stamper, tick)))
            await asyncio.sleep(period_s / 4)
            beside.put(encode(_state(stamper, tick)))
            await asyncio.sleep(period_s / 4)
        node.publisher(DONE).put(_state(stamper, 0))
        await asyncio.sleep(0.3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--messages", type=int, default=5000)
    parser.add_argument("--period-s", type=float, default=0.002)
    parser.add_argument("--port", type=int, default=17447)
    parser.add_argument("--receiver", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    endpoint = f"tcp/127.0.0.1:{args.port}"
    if args.receiver:
        asyncio.run(receive(endpoint))
        return
    receiver = subprocess.Popen(
        [sys.executable, __file__, "--receiver", "--port", str(args.port)],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert receiver.stdout is not None
    assert receiver.stdout.readline().strip() == "ready"
    asyncio.run(send(endpoint, args.messages, args.period_s))
    result = json.loads(receiver.stdout.readline())
    receiver.wait(10)
    warm = args.messages // 10
    labels = {
        "raw": "raw zenoh callback (bytes)",
        "ours": "ours: decoded, validated",
        "raw_beside": "raw, on the authenticated link",
        "ours_authenticated": "ours: tagged, verified, decoded",
        "ours_in_asyncio": "ours: seen by an asyncio task",
    }
    print(f"{'path':34}{'n':>7}{'p50 µs':>10}{'p99 µs':>10}")
    p50 = {}
    for name, label in labels.items():
        values = np.array(result[name][warm:]) / 1e3
        p50[name] = float(np.percentile(values, 50))
        print(f"{label:34}{values.size:7d}{p50[name]:10.1f}{np.percentile(values, 99):10.1f}")
    print(
        f"p50 ratio ours / raw: {p50['ours'] / p50['raw']:.2f}, authenticated / raw on its "
        f"link: {p50['ours_authenticated'] / p50['raw_beside']:.2f} "
        f"(asyncio wake-up adds {p50['ours_in_asyncio'] - p50['ours']:.0f} µs)"
    )


if __name__ == "__main__":
    main()
