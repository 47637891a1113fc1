"""A follower-side plan endpoint as its own OS process, for the integration tests.

Connects to the test's Zenoh endpoint, subscribes to every key of the run, answers plans
(validate, ack or nack, execute at the agreed time), serves its clock, and reports on stdout as
JSON lines: ready, verdict, fired, refused, offset; and stats when SIGTERM/SIGINT stops it.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
from typing import Any

from common.clock import Clock, OffsetClock, SimClock, WallClock, from_datetime
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import (
    Heartbeat,
    JointCommand,
    Plan,
    PlanAction,
    RobotState,
    Sensors,
    SimClockTick,
    WorldState,
)
from common.protocol.plan import PlanExecutor
from common.transport.config import SessionConfig
from common.transport.impairment import ImpairedLink, ImpairmentConfig, Window
from common.transport.node import Subscription, ZenohNode
from common.transport.plan_exchange import PlanServer
from common.transport.timesync import estimate_offset, serve_time
from deploy.runtime import run_until_signalled


def emit(event: str, **fields: Any) -> None:
    print(json.dumps({"event": event, **fields}), flush=True)


async def drain(subscription: Subscription[Any]) -> None:
    async for _ in subscription:
        pass


async def follow_sim_clock(
    ticks: Subscription[SimClockTick], clock: SimClock, state: dict[str, int]
) -> None:
    async for tick in ticks:
        state["tick"] = tick.tick
        clock.advance_to(tick.sim_ns)


async def main(args: argparse.Namespace) -> int:
    keys = RunKeys(args.run)
    wall = WallClock(round(args.clock_offset_ms * 1e6))
    sim = SimClock() if args.clock == "sim" else None
    local: Clock = sim if sim is not None else wall
    config = SessionConfig(connect=(args.connect,))
    sim_state = {"tick": -1}
    async with ZenohNode(config, local) as node:
        stamper = Stamper("follower", local.now_ns)
        serve_time(node, keys.time("follower"), local, stamper)
        ack_link = None
        if args.ack_partition_s > 0:
            ack_link = ImpairedLink(
                ImpairmentConfig(partition=Window(0.0, args.ack_partition_s)), local.now_ns()
            )
        replies = node.publisher(keys.ack("follower"), ack_link)
        plans = node.subscribe(keys.plan("leader"), Plan)
        others = [
            node.subscribe(keys.state("leader"), RobotState),
            node.subscribe(keys.cmd("follower"), JointCommand),
            node.subscribe(keys.sensors("follower"), Sensors),
            node.subscribe(keys.sim_world, WorldState),
            node.subscribe(keys.heartbeat("leader"), Heartbeat),
        ]
        tasks = [asyncio.create_task(drain(s)) for s in others]
        if sim is not None:
            ticks = node.subscribe(keys.sim_clock, SimClockTick, maxsize=4096)
            tasks.append(asyncio.create_task(follow_sim_clock(ticks, sim, sim_state)))
        else:
            tasks.append(asyncio.create_task(drain(node.subscribe(keys.sim_clock, SimClockTick))))
        node.liveliness_token(keys.alive("follower"))
        schedule_clock: Clock = local
        if args.sync_offset:
            await asyncio.sleep(0.3)
            sample = await estimate_offset(node, keys.time("leader"), wall, stamper)
            schedule_clock = OffsetClock(wall, round(sample.offset_ns))
            emit("offset", offset_ns=sample.offset_ns, delay_ns=sample.delay_ns)

        def on_action(action: PlanAction) -> None:
            emit(
                "fired",
                command=action.command,
                due_ns=from_datetime(action.execute_at),
                fired_ns=schedule_clock.now_ns(),
                tick=sim_state["tick"],
            )

        executor = PlanExecutor(schedule_clock, on_action)
        server = PlanServer(
            executor,
            replies,
            stamper,
            schedule_clock,
            args.min_lead_s,
            on_verdict=lambda plan, problems: emit(
                "verdict", plan_id=plan.plan_id, problems=problems
            ),
        )
        tasks.append(asyncio.create_task(server.serve(plans)))
        emit("ready")
        try:
            await asyncio.gather(*tasks)
        finally:
            for task in tasks:
                task.cancel()
            for refused in executor.refused:
                emit("refused", command=refused.action.command, reason=refused.reason)
            emit(
                "stats",
                rejections=dict(node.rejections.counts),
                overflows=dict(node.overflows),
                ack_link=ack_link.stats.as_dict() if ack_link else None,
                received={s.key: s.received for s in [plans, *others]},
            )
    return 0


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--run", required=True)
    parser.add_argument("--connect", required=True)
    parser.add_argument("--clock", choices=["wall", "sim"], default="wall")
    parser.add_argument("--clock-offset-ms", type=float, default=0.0)
    parser.add_argument("--ack-partition-s", type=float, default=0.0)
    parser.add_argument("--sync-offset", action="store_true")
    parser.add_argument("--min-lead-s", type=float, default=0.05)
    return parser.parse_args(argv)


if __name__ == "__main__":
    arguments = parse(sys.argv[1:])
    sys.exit(run_until_signalled(lambda: main(arguments), "plan-peer"))
