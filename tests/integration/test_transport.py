"""The asyncio bridge over real Zenoh sessions: impairments in sim and real time, bounded
queues, liveliness, clean exits, JSON5 configs."""

from __future__ import annotations

import asyncio
import signal
import socket
import uuid
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from common.clock import Clock, SimClock, WallClock
from common.protocol.auth import write_run_key
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import JointCommand
from common.transport.config import Mode, SessionConfig, TransportError
from common.transport.impairment import ImpairedLink, ImpairmentConfig
from common.transport.node import ZenohNode

from .harness import ROOT, PeerProcess, free_port

PAPER = ROOT / "scenarios" / "paper.toml"


async def _pair(clock: Clock) -> AsyncIterator[tuple[ZenohNode, ZenohNode]]:
    port = free_port()
    listen = SessionConfig(listen=(f"tcp/127.0.0.1:{port}",))
    connect = SessionConfig(connect=(f"tcp/127.0.0.1:{port}",))
    async with ZenohNode(listen, clock) as a, ZenohNode(connect, clock) as b:
        yield a, b


def _beat(stamper: Stamper) -> JointCommand:
    return JointCommand(**stamper.header(), tick=0, positions=[0.0] * 22)


async def test_sim_time_delay_is_counted_in_sim_time() -> None:
    """50 ms of injected delay on a sim clock: nothing arrives, however long we wait in wall
    time, until the sim clock has moved 50 ms; then it arrives."""
    clock = SimClock()
    async for a, b in _pair(clock):
        key = f"t/{uuid.uuid4().hex[:6]}/hb"
        inbox = b.subscribe(key, JointCommand)
        await asyncio.sleep(0.3)
        link = ImpairedLink(ImpairmentConfig(delay_s=0.050), clock.now_ns())
        publisher = a.publisher(key, link)
        publisher.put(_beat(Stamper("leader", clock.now_ns)))
        with pytest.raises(TimeoutError):
            await inbox.next(0.3)
        clock.advance_to(clock.now_ns() + 49_000_000)
        with pytest.raises(TimeoutError):
            await inbox.next(0.2)
        clock.advance_to(clock.now_ns() + 1_000_000)
        message = await inbox.next(2.0)
        assert message.seq == 0
        assert link.stats.delivered == 1 and link.stats.latency_max_s == pytest.approx(0.050)


async def test_real_time_delay_is_a_real_wait() -> None:
    """30 ms injected in wall time: every message arrives at least 30 ms after it was sent."""
    clock = WallClock()
    async for a, b in _pair(clock):
        key = f"t/{uuid.uuid4().hex[:6]}/hb"
        inbox = b.subscribe(key, JointCommand)
        await asyncio.sleep(0.3)
        publisher = a.publisher(key, ImpairedLink(ImpairmentConfig(delay_s=0.030), clock.now_ns()))
        stamper = Stamper("leader", clock.now_ns)
        for _ in range(5):
            publisher.put(_beat(stamper))
        for _ in range(5):
            message = await inbox.next(2.0)
            assert clock.now_ns() - message.sent_ns >= 30_000_000


async def test_a_full_queue_drops_the_oldest_and_counts_it() -> None:
    clock = WallClock()
    async for a, b in _pair(clock):
        key = f"t/{uuid.uuid4().hex[:6]}/hb"
        inbox = b.subscribe(key, JointCommand, maxsize=4)
        await asyncio.sleep(0.3)
        publisher = a.publisher(key)
        stamper = Stamper("leader", clock.now_ns)
        for _ in range(50):
            publisher.put(_beat(stamper))
        await asyncio.sleep(0.5)  # everything has arrived; nobody has read
        seqs = [(await inbox.next(1.0)).seq for _ in range(4)]
        assert seqs == [46, 47, 48, 49]
        assert b.overflows[key] == 46


@pytest.fixture
async def watcher() -> AsyncIterator[tuple[ZenohNode, RunKeys, int]]:
    port = free_port()
    keys = RunKeys(f"t{uuid.uuid4().hex[:8]}")
    async with ZenohNode(SessionConfig(listen=(f"tcp/127.0.0.1:{port}",)), WallClock()) as node:
        yield node, keys, port


def _lone_follower(keys: RunKeys, port: int, tmp_path: Path, plan_wait_s: float) -> PeerProcess:
    """A follower process connected to the watcher, with no leader to send it a plan."""
    key_file = tmp_path / "run.key"
    write_run_key(key_file)
    return PeerProcess(
        "deploy.cli",
        "follower",
        str(PAPER),
        *("--run", keys.run, "--connect", f"tcp/127.0.0.1:{port}", "--key", str(key_file)),
        *("--rerun", "off", "--plan-wait", str(plan_wait_s)),
    )


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
async def test_liveliness_follows_the_peer_and_signals_exit_it_cleanly(
    watcher: tuple[ZenohNode, RunKeys, int], sig: signal.Signals, tmp_path: Path
) -> None:
    """A follower process (waiting for its plan) shows its token; a signal stops it with the
    interrupted status (130: its own handler, not the supervisor's kill, which waits 15 s here
    for a loaded machine; unloaded it takes well under a second), and its token goes."""
    node, keys, port = watcher
    events = node.watch_liveliness(keys.alive_all)
    peer = _lone_follower(keys, port, tmp_path, plan_wait_s=60)  # no deadline within the test
    async with peer:
        async with asyncio.timeout(20):
            async for key, alive in events:
                if key == keys.alive("follower") and alive:
                    break
        status = await peer.stop(sig, timeout_s=15.0)
    assert status == 130
    async with asyncio.timeout(5):
        async for key, alive in events:
            if key == keys.alive("follower") and not alive:
                break


async def test_a_follower_without_a_leader_stops_after_its_plan_wait(
    watcher: tuple[ZenohNode, RunKeys, int], tmp_path: Path
) -> None:
    """`--plan-wait 1`: with no leader the follower waits 1 + 5 s for a plan, then stops with
    the stopped status (3) and says why, naming the wait."""
    _, keys, port = watcher
    peer = _lone_follower(keys, port, tmp_path, plan_wait_s=1)
    async with peer:
        assert peer.process is not None
        assert await asyncio.wait_for(peer.process.wait(), 60) == 3
    summary = peer.of_kind("summary")[0]
    assert "no plan from the leader within 6.0 s" in summary["reason"]


async def test_session_from_a_zenoh_json5_file(tmp_path: Path) -> None:
    """A Zenoh JSON5 file is the base config; a missing one is a clear error."""
    port = free_port()
    path = tmp_path / "peer.json5"
    path.write_text(
        f'{{ mode: "peer", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},\n'
        "  scouting: { multicast: { enabled: false } } }"
    )
    config = SessionConfig(mode=Mode.PEER, config_file=str(path))
    async with ZenohNode(config, WallClock()):
        with socket.create_connection(("127.0.0.1", port), timeout=2.0):
            pass  # the file's listen endpoint is open
    with pytest.raises(TransportError, match="does not exist"):
        SessionConfig(config_file=str(tmp_path / "missing.json5")).to_zenoh()
