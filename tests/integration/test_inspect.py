"""`tandem topics` and `tandem echo` against real runs, through the world's own router and
through `tandem router`: every key of the run with its type, sender and a rate, the processes
alive, and decoded messages."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import pytest

from .harness import PeerProcess, started_run

pytestmark = pytest.mark.slow  # whole runs: outside the fast set

RUN_KEYS = {
    "leader/state": ("RobotState", ["leader"]),
    "follower/state": ("RobotState", ["follower"]),
    "leader/cmd": ("JointCommand", ["leader"]),
    "follower/cmd": ("JointCommand", ["follower"]),
    "leader/sensors": ("Sensors", ["simhost"]),
    "follower/sensors": ("Sensors", ["simhost"]),
}


async def _output(tool: PeerProcess, timeout_s: float = 60.0) -> list[str]:
    async with tool:
        assert tool.process is not None
        status = await asyncio.wait_for(tool.wait(), timeout_s)
        assert status == 0, tool.stderr.decode()[-2000:]
    return [line for line in tool.stdout_lines if line.strip()]


@pytest.mark.parametrize("router", [False, True], ids=["world's router", "tandem router"])
async def test_topics_lists_every_key_with_type_sender_and_rate(
    tmp_path: Path, router: bool
) -> None:
    """Three seconds into a LIPM run: every robot and sensor key of the run, each decoded (no
    payload refused) as its message type and from its one sender at a rate above 10 Hz, a
    mean size of what a message of that type encodes to, every message's tag verified with
    the run's key, and the three processes alive."""
    async with started_run(tmp_path, world="lipm", router=router) as run:
        endpoint = run.endpoint
        topics = PeerProcess(
            "deploy.cli", "topics", "--connect", endpoint, "--run", run.run,
            "--key", str(run.key_file), "--duration", "3", "--json", name="topics",
        )  # fmt: skip
        lines = await _output(topics)
        await run.wait_all()
    (report,) = [json.loads(line) for line in lines]
    rows = {row["key"]: row for row in report["keys"]}
    for leaf, (kind, senders) in RUN_KEYS.items():
        row = rows[f"tandem/{run.run}/{leaf}"]
        assert row["type"] == kind and row["senders"] == senders, row
        assert row["rate_hz"] > 10 and row["count"] > 10 and row["undecoded"] == 0, row
        assert 100 < row["mean_bytes"] < 1000, row
        assert row["tagged"] == row["count"] and row["tag_refused"] == {}, row
    alive = {key.rsplit("/", 1)[-1] for key in report["alive"]}
    assert {"simhost", "leader", "follower"} <= alive


async def test_echo_prints_decoded_messages_of_a_key(tmp_path: Path) -> None:
    """`echo leader/state --count 5`: five of the leader's states, decoded, their tags
    verified, in tick order."""
    async with started_run(tmp_path, world="lipm") as run:
        echo = PeerProcess(
            "deploy.cli", "echo", "leader/state", "--run", run.run, "--connect", run.endpoint,
            "--key", str(run.key_file), "--count", "5", "--json", "--timeout", "30",
            name="echo",
        )  # fmt: skip
        lines = await _output(echo)
        await run.wait_all()
    messages = [json.loads(line) for line in lines]
    assert len(messages) == 5
    for m in messages:
        assert m["key"] == f"tandem/{run.run}/leader/state" and m["type"] == "RobotState"
        assert m["tag"] == "verified"
        assert m["message"]["sender"] == "leader" and len(m["message"]["zmp_measured"]) == 2
    ticks = [m["message"]["tick"] for m in messages]
    assert ticks == sorted(ticks) and len(set(ticks)) == 5
