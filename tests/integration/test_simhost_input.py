"""simhost never steps on garbage: bad commands are refused or clamped, and counted."""

from __future__ import annotations

import asyncio
import json
import math
import uuid
from pathlib import Path

import msgspec
import pytest

from common.clock import WallClock
from common.protocol.auth import RunAuth, write_run_key
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import JointCommand, RobotState, Sensors
from common.robot.nao import JOINT_ORDER, Side, joint_limit
from common.transport.config import SessionConfig
from common.transport.node import ZenohNode

from .harness import ROOT, PeerProcess, free_port

pytestmark = pytest.mark.slow  # whole runs: outside the fast set

KNEE = JOINT_ORDER.index("LKneePitch")


async def test_simhost_refuses_or_clamps_bad_commands(tmp_path: Path) -> None:
    """This test plays both robots. Tick 0: garbage bytes, a NaN target, a command with five
    joints, then a command with the knee far past its limit (for the leader); a good one for
    the follower; each robot's state. The world steps (tick 1 arrives) with the knee
    clamped, counts each bad command, then — both 'robots' falling silent — holds their
    commands, reports, and exits 3: the task was not completed.
    Each 'robot' has its role's session with the run key: the garbage is tagged, so it is
    refused as ill-formed."""
    port = free_port()
    run = f"t{uuid.uuid4().hex[:8]}"
    endpoint = f"tcp/127.0.0.1:{port}"
    keys = RunKeys(run)
    key_file = tmp_path / "run.key"
    run_key = write_run_key(key_file)
    world = PeerProcess(
        "deploy.cli",
        "simhost",
        str(ROOT / "scenarios" / "paper.toml"),
        "--run",
        run,
        "--listen",
        endpoint,
        "--rerun",
        "off",
        "--max-sim-s",
        "1.0",
        "--key",
        str(key_file),
        "--metrics-out",
        str(tmp_path / "world.json"),
    )
    async with world:
        await world.wait_for("ready")
        clock = WallClock()

        def as_robot(role: str) -> ZenohNode:
            auth = RunAuth(run_key, run, role)
            return ZenohNode(SessionConfig(connect=(endpoint,), auth=auth), clock)

        async with as_robot("leader") as leader_node, as_robot("follower") as follower_node:
            nodes = {"leader": leader_node, "follower": follower_node}
            stamper = Stamper("tool", clock.now_ns)
            sensors = {r: nodes[r].subscribe(keys.sensors(r), Sensors) for r in nodes}
            commands = {r: nodes[r].publisher(keys.cmd(r)) for r in nodes}
            # the world re-sends a tick's sensors only to the robot it is waiting for: the
            # leader first, then the follower
            first_leader = await sensors["leader"].next(20.0)
            assert first_leader.tick == 0
            standing = list(first_leader.joint_angles)
            leader = commands["leader"]
            leader.put_raw(b"\xde\xad\xbe\xef")
            leader.put_raw(
                msgspec.msgpack.encode(
                    {
                        "type": "JointCommand",
                        "sender": "leader",
                        "seq": 0,
                        "sent_ns": 0,
                        "tick": 0,
                        "positions": [math.nan] * len(JOINT_ORDER),
                    }
                )
            )
            leader.put(JointCommand(**stamper.header(), tick=0, positions=[0.0] * 5))
            bent = list(standing)
            bent[KNEE] = 3.0  # rad: past 2.1126
            leader.put(JointCommand(**stamper.header(), tick=0, positions=bent))
            first_follower = await sensors["follower"].next(20.0)
            commands["follower"].put(
                JointCommand(
                    **stamper.header(), tick=0, positions=list(first_follower.joint_angles)
                )
            )
            for role, node in nodes.items():  # each state after its command, as a robot's
                node.publisher(keys.state(role)).put(_state(stamper, role, 0))
            while (reading := await sensors["leader"].next(10.0)).tick < 1:
                pass
            assert reading.joint_angles[KNEE] <= joint_limit(Side.LEFT, "KneePitch").high + 1e-6
        assert world.process is not None
        status = await asyncio.wait_for(world.process.wait(), 60)
    assert status == 3
    ended = world.of_kind("summary")[0]
    assert ended["reason"] == (
        "the leader stopped answering after tick 0; the follower stopped answering after tick 0"
    )
    summary = ended["metrics"]
    written = json.loads((tmp_path / "world.json").read_text())  # the file says it too
    assert written["outcome"] == {"status": 3, "reason": ended["reason"]}
    leader_report = summary["robots"]["leader"]
    assert leader_report["malformed_commands"] == 1
    assert leader_report["clamped_commands"] == 1
    assert summary["rejected_messages"][keys.cmd("leader")] == {"ill-formed": 2}
    assert b"holding its last command" in world.stderr


def _state(stamper: Stamper, role: str, tick: int) -> RobotState:
    """A robot's state of `tick`, standing."""
    return RobotState(
        **stamper.header(), tick=tick, com_x=(0.0, 0.0, 0.0), com_y=(0.0, 0.0, 0.0),
        zmp_measured=(0.0, 0.0), zmp_reference=(0.0, 0.0), support="double", zmp_tick=tick,
    )  # fmt: skip
