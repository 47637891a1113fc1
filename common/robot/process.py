"""A robot process (leader or follower), written as if it ran on the robot: it talks to its
hardware (sensors in, joint targets out) and to its peer over Zenoh, never to a simulator.

Lockstep sim time: each world tick brings this robot's Sensors; the robot answers with its
JointCommand and RobotState for that tick. The follower first waits (briefly, wall time) for
the leader's state of the previous tick, so that runs are deterministic; injected network
impairments on the leader → follower link are applied where the follower receives, in sim
time, from a seeded decision per message.

Safety (design.md): a deadline on the peer's stream (ticks), the peer's liveliness token, and
the peer's own stop flag. On any of them both robots stop together: finish the step into
double support, hold the arms (the load), stand; one log line says why. Exit status: 0 when the
plan ran to its end, 3 after a safety stop or a refused plan, 130 when interrupted.
"""

from __future__ import annotations

import asyncio
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from common.clock import SIM_EPOCH, SimClock, from_datetime
from common.control.follower import FollowerController, LeaderSample
from common.control.gains import ControllerKind, gains_for
from common.control.leader import LeaderController
from common.control.lipm import rest_state
from common.control.preview import LoopMode, ReferenceTrack
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import (
    JointCommand,
    Plan,
    PlanAck,
    PlanAction,
    PlanNack,
    RobotState,
    Sensors,
)
from common.protocol.plan import PlanError, PlanExecutor, build_plan
from common.robot.body_control import BodyControl
from common.robot.motion import Motion
from common.robot.multibody import multibody_zmp_offset, planned_com
from common.robot.stabiliser import StabiliserConfig
from common.robot.task import task_end_ns
from common.scenario import Scenario
from common.transport.config import SessionConfig
from common.transport.impairment import ImpairedLink
from common.transport.node import Subscription, ZenohNode
from common.transport.plan_exchange import PlanServer, agree_plan
from common.viz.recorder import RunRecorder

log = logging.getLogger("tandem.robot")

EXIT_OK, EXIT_STOPPED, EXIT_INTERRUPTED = 0, 3, 130
AIRBORNE_TICKS = 5  # soles without weight this long: stop


@dataclass(frozen=True)
class RobotOptions:
    role: str  # "leader" or "follower"
    run: str
    session: SessionConfig
    kind: ControllerKind = ControllerKind.IMPROVED
    naive: bool = False  # follower: use the latest leader state as if it were current
    plan_deadline_s: float = 5.0
    rerun: str = "off"  # save | spawn | connect=URL | off
    rerun_dir: str | None = None
    stabiliser: bool | None = None  # run the sole-sensor stabiliser (None: as the scenario says)


@dataclass
class PeerFeed:
    """The peer's states as this robot is allowed to see them: tick-stamped, duplicates and
    stale ones dropped, impaired (receiver side, sim time) when a link is given."""

    ts_ns: int
    epoch_ns: int
    link: ImpairedLink | None = None
    raw_latest_tick: int = -1
    latest: RobotState | None = None
    _pending: list[tuple[int, int, RobotState]] = field(default_factory=list)
    duplicates: int = 0
    stale: int = 0
    latest_arrival_ns: int | None = None  # when the newest visible state arrived (sim)

    def offer(self, state: RobotState) -> None:
        if state.tick <= self.raw_latest_tick:
            self.duplicates += 1
            return
        self.raw_latest_tick = state.tick
        # a tick's state leaves as the tick ends: with no injected delay the peer sees it one
        # tick later, whatever the wall-clock race between the processes (determinism)
        sent_ns = self.epoch_ns + (state.tick + 1) * self.ts_ns
        arrivals = [sent_ns] if self.link is None else self.link.plan(sent_ns)
        for arrive_ns in arrivals:
            self._pending.append((arrive_ns, state.seq, state))

    def visible(self, now_ns: int) -> RobotState | None:
        """The newest state arrived by now (sim time)."""
        ready = [p for p in self._pending if p[0] <= now_ns]
        self._pending = [p for p in self._pending if p[0] > now_ns]
        for arrive_ns, _, state in sorted(ready, key=lambda p: p[0]):
            if self.link is not None:
                self.link.on_delivered(
                    state.seq, self.epoch_ns + (state.tick + 1) * self.ts_ns, arrive_ns
                )
            if self.latest is not None and state.tick <= self.latest.tick:
                self.stale += 1
                continue
            self.latest = state
            self.latest_arrival_ns = arrive_ns
        return self.latest

    def silent_ticks(self, now_ns: int) -> int:
        """Ticks since a new state last arrived (since the epoch when none has yet)."""
        since = self.epoch_ns if self.latest_arrival_ns is None else self.latest_arrival_ns
        return (now_ns - since) // self.ts_ns


def emit(event: str, **fields: Any) -> None:
    """One JSON line on stdout for supervisors and tests."""
    print(json.dumps({"event": event, **fields}), flush=True)


class RobotProcess:
    """One robot's process: plan, control loop, safety."""

    def __init__(self, scenario: Scenario, options: RobotOptions) -> None:
        self.scenario = scenario
        self.options = options
        self.role = options.role
        self.peer = "follower" if self.role == "leader" else "leader"
        self.keys = RunKeys(options.run)
        self.clock = SimClock()
        self.epoch_ns = from_datetime(SIM_EPOCH)
        self.ts_ns = round(scenario.model.ts_s * 1e9)
        self.stamper = Stamper(self.role, self.clock.now_ns)
        self.stop_reason: str | None = None
        self.stop_tick: int | None = None
        self.standing_tick: int | None = None
        self.finished = False
        self.actions: list[PlanAction] = []
        self.peer_alive = True
        self.world_alive = True
        self.plan_refused: str | None = None
        directory = Path(options.rerun_dir or f"runs/{options.run}")
        self.recorder = RunRecorder(
            options.run, self.role, options.rerun, directory, scenario.model.ts_s
        )

    # --- construction -------------------------------------------------------------------
    def _motion(self, own: bool) -> Motion:
        """This robot's walk (own), or the leader's (the shared plan's reference)."""
        return Motion(self.scenario.gait_of(self.role if own else "leader"), self.epoch_ns)

    def _body(self) -> BodyControl:
        scenario = self.scenario
        model = scenario.model
        n_preview = scenario.controller.preview_steps(model.ts_s)
        gains = gains_for(self.options.kind, model, scenario.controller.weights, n_preview)
        end_tick = (task_end_ns(self.actions) - self.epoch_ns) // self.ts_ns + 1
        ticks = np.arange(end_tick)
        leader_motion = self._motion(own=False)
        leader_motion.schedule(self.actions)
        leader_track = ReferenceTrack(leader_motion.zmp_reference(ticks, model.ts_s), n_preview)
        own = self._motion(own=True)
        own.schedule(self.actions)
        start = own.gait.start_zmp_m
        if self.role == "leader":
            controller: LeaderController | FollowerController = LeaderController(
                model, gains, leader_track, scenario.controller.loop, rest_state(start)
            )
        else:
            controller = FollowerController(
                model,
                gains,
                leader_track,
                scenario.follower_pose,
                scenario.formation,
                scenario.controller.loop,
                rest_state(start),
                scenario.controller.deviation_filter_s,
            )
        on = scenario.stabiliser_on if self.options.stabiliser is None else self.options.stabiliser
        if not on:
            return BodyControl(model, own, controller, start)
        config = StabiliserConfig.from_settings(scenario.settings)
        controller.error_share = np.array([1.0, config.cumulative_error_y_share])
        if isinstance(controller, FollowerController):
            controller.filter_reference(
                config.follower_reference_filter_s, config.follower_lateral_filter_s
            )
        if config.multibody_feedforward > 0:
            own_track = ReferenceTrack(own.zmp_reference(ticks, model.ts_s), n_preview)
            dry = LeaderController(model, gains, own_track, LoopMode.OPEN, rest_state(start))
            plan = planned_com(dry, len(ticks))
            offset = multibody_zmp_offset(
                model, own, plan, delay_s=config.multibody_feedforward_delay_s
            )
            controller.preview_offset = config.multibody_feedforward * offset
        return BodyControl(model, own, controller, start, config, config.observer_pole)

    # --- safety -----------------------------------------------------------------------------
    def stop(self, k: int, reason: str, body: BodyControl | None, executor: PlanExecutor) -> None:
        if self.stop_reason is not None:
            return
        self.stop_reason = reason
        self.stop_tick = k
        log.error("%s STOPPING at tick %d: %s", self.role, k, reason)
        emit("stopping", role=self.role, tick=k, reason=reason)
        executor.clear_pending()
        if body is not None:
            t = k * self.scenario.model.ts_s
            body.motion.stop(t)
            body.track_own_stop(k, horizon_ticks=round(10.0 / self.scenario.model.ts_s))

    async def _watch(self, node: ZenohNode) -> None:
        async for key, alive in node.watch_liveliness(self.keys.alive_all):
            if key == self.keys.alive(self.peer) and not alive:
                self.peer_alive = False
            if key == self.keys.alive("simhost") and not alive:
                self.world_alive = False

    # --- plan ------------------------------------------------------------------------------
    async def _agree_as_leader(self, node: ZenohNode) -> None:
        scenario = self.scenario
        self.actions = scenario.task_actions(self.clock.now_ns())
        plan = build_plan(self.stamper, f"{self.options.run}-task", self.actions)
        replies = node.subscribe(self.keys.ack("follower"), PlanAck | PlanNack)
        await agree_plan(
            plan,
            node.publisher(self.keys.plan("leader")),
            replies,
            deadline_s=self.options.plan_deadline_s,
        )
        self.plan = plan

    async def _agree_as_follower(self, node: ZenohNode, executor: PlanExecutor) -> None:
        plans = node.subscribe(self.keys.plan("leader"), Plan)
        replies = node.publisher(self.keys.ack("follower"))
        accepted: asyncio.Future[Plan] = asyncio.get_running_loop().create_future()

        def on_verdict(plan: Plan, problems: list[str]) -> None:
            if not problems and not accepted.done():
                accepted.set_result(plan)
            elif problems:
                self.plan_refused = "; ".join(problems)

        server = PlanServer(executor, replies, self.stamper, self.clock, on_verdict=on_verdict)
        self._plan_server = asyncio.create_task(server.serve(plans))
        async with asyncio.timeout(self.options.plan_deadline_s + 5.0):
            self.plan = await accepted
        self.actions = list(self.plan.actions)

    # --- the loop ----------------------------------------------------------------------------
    async def run(self) -> int:
        options = self.options
        async with ZenohNode(options.session, self.clock) as node:
            node.liveliness_token(self.keys.alive(self.role))
            watcher = asyncio.create_task(self._watch(node))
            sensors = node.subscribe(self.keys.sensors(self.role), Sensors, maxsize=64)
            peer_states = node.subscribe(self.keys.state(self.peer), RobotState, maxsize=4096)
            state_out = node.publisher(self.keys.state(self.role))
            cmd_out = node.publisher(self.keys.cmd(self.role))
            executor = PlanExecutor(self.clock, lambda a: None, late_tolerance_s=0.011, polled=True)
            try:
                if self.role == "leader":
                    await self._agree_as_leader(node)
                else:
                    await self._agree_as_follower(node, executor)
            except (PlanError, TimeoutError) as exc:
                log.error("%s STOPPING before the walk: no agreed plan: %s", self.role, exc)
                emit("stopping", role=self.role, tick=0, reason=f"no agreed plan: {exc}")
                emit("summary", role=self.role, status=EXIT_STOPPED, reason=str(exc))
                watcher.cancel()
                return EXIT_STOPPED
            executor.accept_polled(self.plan)
            emit(
                "plan",
                role=self.role,
                plan_id=self.plan.plan_id,
                actions=[a.command for a in self.actions],
            )
            try:
                status = await self._loop(node, sensors, peer_states, state_out, cmd_out, executor)
            finally:
                self.recorder.close()
            watcher.cancel()
            return status

    async def _loop(
        self,
        node: ZenohNode,
        sensors: Subscription[Sensors],
        peer_states: Subscription[RobotState],
        state_out: Any,
        cmd_out: Any,
        executor: PlanExecutor,
    ) -> int:
        scenario = self.scenario
        safety = scenario.safety
        body = self._body()
        link_name = "leader_to_follower" if self.role == "follower" else "follower_to_leader"
        link_config = scenario.link(link_name)
        feed = PeerFeed(
            self.ts_ns,
            self.epoch_ns,
            None
            if link_config.is_clean and link_config.seed == 0
            else ImpairedLink(link_config, self.epoch_ns),
        )

        def on_action(action: PlanAction) -> None:
            t_s = body.motion.seconds(from_datetime(action.execute_at))
            body.motion.on_action(action, t_s)
            emit(
                "action",
                role=self.role,
                command=action.command,
                tick=round(t_s / scenario.model.ts_s),
            )

        executor.on_action = on_action
        end_ns = task_end_ns(self.actions)
        peer_responsive = True
        first = True
        last_tick = -1
        while True:
            reading = await self._next_sensors(sensors, 10.0 if first else safety.sensor_timeout_s)
            if reading is None:
                emit(
                    "summary",
                    role=self.role,
                    status=EXIT_STOPPED,
                    reason="world gone",
                    tick=last_tick,
                )
                return EXIT_STOPPED
            first = False
            if reading.tick <= last_tick:
                continue  # a re-sent sample of a tick already answered
            k = last_tick = reading.tick
            self.clock.advance_to(max(self.clock.now_ns(), reading.sim_ns))
            # lockstep: the peer's state of the previous tick (it left before the peer's
            # command, which the world needed before this tick), unless the peer has gone
            # quiet (then no more waiting until its states catch up again). Both robots wait,
            # so what each sees of the other is the same whatever the race: a leader that did
            # not wait once took a follower starved of CPU for a silent one and stopped. The
            # first ticks wait longer: the leader starts its loop only once the plan is acked.
            self._drain(peer_states, feed)
            if feed.raw_latest_tick >= k - 1:
                peer_responsive = True
            if peer_responsive and k > 0:
                wait_s = safety.peer_wait_s if k > 5 else 10.0
                peer_responsive = await self._await_peer(peer_states, feed, k - 1, wait_s)
            now = self.clock.now_ns()
            executor.poll(now)
            peer = feed.visible(now)
            reason = self._safety_reason(k, peer, feed.silent_ticks(now), body)
            if reason is not None:
                self.stop(k, reason, body, executor)
            leader_sample = None
            if self.role == "follower":
                leader_sample = self._leader_sample(k, peer)
            result = body.step(k, reading, leader_sample)
            t = k * scenario.model.ts_s
            stopping = self.stop_reason is not None
            if stopping and self.standing_tick is None and body.motion.standing(t):
                self.standing_tick = k
                emit("standing", role=self.role, tick=k, reason=self.stop_reason)
            done = (not stopping) and now >= end_ns and executor.finished
            cmd_out.put(  # first: the world steps when both commands are in
                JointCommand(**self.stamper.header(), tick=k, positions=result.joint_targets)
            )
            state = self._state(k, body, result, stopping, done)
            state_out.put(state)
            self._log(k, state, feed)
            gave_up = stopping and self.stop_tick is not None and k > self.stop_tick + 300
            if (
                done
                or gave_up
                or (stopping and self.standing_tick is not None and k >= self.standing_tick + 10)
            ):
                status = EXIT_OK if done else EXIT_STOPPED
                emit(
                    "summary",
                    role=self.role,
                    status=status,
                    tick=k,
                    reason=self.stop_reason,
                    stop_tick=self.stop_tick,
                    standing_tick=self.standing_tick,
                    duplicates=feed.duplicates,
                    stale=feed.stale,
                    link=feed.link.stats.as_dict() if feed.link else None,
                    rejections=dict(node.rejections.counts),
                )
                await asyncio.sleep(0.05)  # let the last messages leave
                return status

    async def _next_sensors(
        self, sensors: Subscription[Sensors], timeout_s: float
    ) -> Sensors | None:
        """The world's next sample; None when the world is gone (its token went, or nothing
        came within timeout_s wall: without a world there is nothing to stand on)."""
        give_up = asyncio.get_running_loop().time() + timeout_s
        while asyncio.get_running_loop().time() < give_up:
            if not self.world_alive:
                log.error("%s: the world (simhost) is gone: exiting", self.role)
                return None
            try:
                return await sensors.next(0.1)
            except TimeoutError:
                continue
        log.error(
            "%s: no sensors from the world within %.1f s: is simhost running?", self.role, timeout_s
        )
        return None

    def _log(self, k: int, state: RobotState, feed: PeerFeed) -> None:
        """This tick's own view into the run's recording."""
        recorder = self.recorder
        if not recorder.enabled:
            return
        role = self.role
        for axis, i in (("x", 0), ("y", 1)):
            recorder.scalar(k, f"{role}/zmp/measured/{axis}", state.zmp_measured[i])
            recorder.scalar(k, f"{role}/zmp/reference/{axis}", state.zmp_reference[i])
            recorder.scalar(
                k, f"{role}/zmp/error/{axis}", state.zmp_measured[i] - state.zmp_reference[i]
            )
        recorder.scalar(k, f"{role}/com/estimate/x", state.com_x[0])
        recorder.scalar(k, f"{role}/com/estimate/y", state.com_y[0])
        if feed.latest is not None:
            recorder.scalar(k, f"network/{self.peer}_to_{role}/age_ticks", k - feed.latest.tick)

    def _drain(self, peer_states: Subscription[RobotState], feed: PeerFeed) -> None:
        for state in peer_states.take_all():
            feed.offer(state)

    async def _await_peer(
        self, peer_states: Subscription[RobotState], feed: PeerFeed, tick: int, wait_s: float
    ) -> bool:
        """Until the peer's state of `tick` has arrived (wall timeout: then unresponsive)."""
        self._drain(peer_states, feed)
        if feed.raw_latest_tick >= tick:
            return True
        try:
            async with asyncio.timeout(wait_s):
                while feed.raw_latest_tick < tick:
                    feed.offer(await peer_states.next(wait_s))
                    self._drain(peer_states, feed)
            return True
        except TimeoutError:
            log.warning(
                "%s: %s's state of tick %d not here within %.2f s; not waiting for it any more",
                self.role,
                self.peer,
                tick,
                wait_s,
            )
            return False

    def _safety_reason(
        self, k: int, peer: RobotState | None, silent_ticks: int, body: BodyControl
    ) -> str | None:
        if self.stop_reason is not None:
            return None
        if body.ik_failure is not None:
            return f"the legs cannot reach the CoM target: {body.ik_failure}"
        if body.airborne_ticks > AIRBORNE_TICKS:
            return f"no weight on the soles for {body.airborne_ticks} ticks (fallen?)"
        deadline = self.scenario.safety.deadline_ticks
        if not self.world_alive:
            return "the world (simhost) is gone"
        if not self.peer_alive:
            return f"the {self.peer}'s liveliness token is gone (process lost)"
        if peer is not None and peer.stopping:
            return f"the {self.peer} is stopping"
        if peer is None:  # the first state is as late as the link is slow: the age limit
            deadline = self.scenario.safety.max_age_ticks
        if silent_ticks > deadline:
            last = peer.tick if peer is not None else None
            return (
                f"the {self.peer}'s state stream is silent: no new state for {silent_ticks} "
                f"ticks (deadline {deadline}); newest of tick {last}, now {k}"
            )
        age_limit = self.scenario.safety.max_age_ticks
        if peer is not None and k - peer.tick > age_limit:
            return (
                f"the {self.peer}'s newest state is {k - peer.tick} ticks old "
                f"(limit {age_limit}): tick {peer.tick}, now {k}"
            )
        return None

    def _leader_sample(self, k: int, peer: RobotState | None) -> LeaderSample:
        if peer is None:  # nothing yet: the leader is where the plan says it stands
            return LeaderSample(0, np.asarray(self.scenario.leader_gait.start_zmp_m))
        zmp = np.subtract(peer.zmp_measured, peer.zmp_load_shift)  # the leader's body's ZMP
        tick = k if self.options.naive else peer.zmp_tick
        return LeaderSample(tick, zmp)

    def _state(
        self, k: int, body: BodyControl, result: Any, stopping: bool, done: bool
    ) -> RobotState:
        x = body.observer.state
        t = k * self.scenario.model.ts_s
        return RobotState(
            **self.stamper.header(),
            tick=k,
            com_x=(float(x[0, 0]), float(x[1, 0]), float(x[2, 0])),
            com_y=(float(x[0, 1]), float(x[1, 1]), float(x[2, 1])),
            zmp_measured=(float(result.zmp_measured[0]), float(result.zmp_measured[1])),
            zmp_reference=(
                float(result.output.reference_m[0] + result.load_shift[0]),
                float(result.output.reference_m[1] + result.load_shift[1]),
            ),
            zmp_load_shift=(float(result.load_shift[0]), float(result.load_shift[1])),
            support=body.motion.support(t),  # type: ignore[arg-type]
            zmp_tick=result.zmp_tick,
            stopping=stopping,
            finished=done,
        )
