"""The robot loop: agree the plan with the peer, then one tick per world sample — sensors in,
the peer's state, the plan's due actions, safety, body control, joint targets and state out.

Written as if it ran on the robot: it talks to its hardware (common/robot/hardware.py) and to
its peer over a bus (Zenoh, or the in-process bus), never to a simulator. The role (leader/ or
follower/) says how the plan is agreed and what the controller takes from the peer.

Lockstep sim time: each world tick brings this robot's Sensors; it answers with its
JointCommand and RobotState for that tick. Both robots first wait (briefly, wall time) for the
peer's state of the previous tick, so that what each sees of the other is the same whatever
the race between the processes: runs are deterministic.

With `[approach]` the robot first walks to its grasp pose by its camera
(common/robot/approach_stage.py): until the task's start another body control steps.

On a stop (common/robot/safety.py) the robot finishes its step, moves the ZMP between its feet,
holds its arms (the load) and stands; its state says `stopping`, so the peer stops too. Exit
status: 0 when the plan ran to its end, 3 after a safety stop or a refused plan.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from common.clock import SimClock, Timebase, from_datetime
from common.collector import settle_for_ticks
from common.control.controller import LeaderSample
from common.control.gains import ControllerKind
from common.events import ActionFired, Event, PlanAgreed, Standing, Stopping, Summary, emit
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import JointCommand, Plan, PlanAction, RobotState
from common.protocol.plan import PlanError, PlanExecutor
from common.robot.assembly import build_body
from common.robot.body_control import TickResult
from common.robot.hardware import Hardware, next_sample
from common.robot.peer import PeerFeed
from common.robot.role import Role, RoleContext
from common.robot.safety import Observations, SafetyMonitor, StopKind, StopReason
from common.robot.segment import Segment, walk_segment
from common.robot.task import task_end_ns
from common.robot.tick_log import TickLog
from common.scenario import Scenario
from common.timing import TickProfile
from common.transport.impairment import ImpairedLink
from common.transport.session import Bus
from common.viz.events import record_event
from common.viz.recorder import RunRecorder
from common.viz.style import robot_series

if TYPE_CHECKING:
    from common.robot.approach_stage import ApproachStage

log = logging.getLogger("tandem.robot")

EXIT_OK, EXIT_STOPPED, EXIT_INTERRUPTED = 0, 3, 130
FIRST_SAMPLE_WAIT_S = 10.0  # wall: the world's first sample (it waits for the plan)
EARLY_PEER_WAIT_S = 10.0  # wall: the peer's first states (it may still be agreeing)
EARLY_TICKS = 5
STAND_TICKS = 10  # a stopped robot standing this long ends its run
GIVE_UP_TICKS = 300  # a stop that has not come to a stand after this long ends the run
LATE_TOLERANCE_S = 0.011  # an action fires within a tick of its time, or is refused


@dataclass(frozen=True)
class RobotOptions:
    """How a robot process runs (its command line)."""

    run: str
    kind: ControllerKind = ControllerKind.IMPROVED
    naive: bool = False  # follower: the latest leader state taken as if it were current
    plan_deadline_s: float = 5.0
    stabiliser: bool | None = None  # None: as the scenario says
    rerun: str = "off"  # save | spawn | connect=URL | off
    rerun_dir: str | None = None


class PeerLink:
    """The peer's states in, this robot's out, and the peer's liveliness token."""

    def __init__(
        self,
        bus: Bus,
        keys: RunKeys,
        role: str,
        peer: str,
    ) -> None:
        self.states = bus.inbox(keys.state(peer), RobotState, maxsize=4096)
        self._out = bus.publisher(keys.state(role))
        self.alive = True
        bus.on_liveliness(keys.alive(peer), self._on_token)

    def _on_token(self, key: str, alive: bool) -> None:
        self.alive = alive

    def publish(self, state: RobotState) -> None:
        self._out.put(state)


class RobotLoop:
    """One robot's run: the plan, then the ticks (see the module docstring)."""

    def __init__(
        self,
        role: Role,
        scenario: Scenario,
        options: RobotOptions,
        bus: Bus,
        hardware: Hardware,
        recorder: RunRecorder | None = None,
    ) -> None:
        self.role = role
        self.scenario = scenario
        self.options = options
        self.bus = bus
        self.hardware = hardware
        self.keys = RunKeys(options.run)
        self.clock = SimClock()
        self.time = Timebase(scenario.model.ts_s)
        self.epoch_ns, self.ts_ns = self.time.epoch_ns, self.time.ts_ns
        self.stamper = Stamper(role.name, self.clock.now_ns)
        self.peer = PeerLink(bus, self.keys, role.name, role.peer)
        self.monitor = SafetyMonitor(scenario.safety, role.peer)
        directory = Path(options.rerun_dir or f"runs/{options.run}")
        self.recorder = recorder or RunRecorder(
            options.run, role.name, options.rerun, directory, scenario.model.ts_s
        )
        self.executor = PlanExecutor(
            self.clock, lambda action: None, late_tolerance_s=LATE_TOLERANCE_S, polled=True
        )
        self.context = RoleContext(
            scenario,
            options.run,
            bus,
            self.keys,
            self.clock,
            self.stamper,
            self.executor,
            options.plan_deadline_s,
        )
        self.profile = TickProfile(role.name)
        self.recorder.styles(robot_series(role.name))
        self.tick_log = TickLog(self.recorder, role.name, role.peer, self.time)
        self.tick = 0  # the tick being played (what the event log's lines belong to)
        self.stop_reason: StopReason | None = None
        self.stop_tick: int | None = None
        self.final_tick = 0  # the last tick the run can reach (set when the plan is agreed)
        self._peer_responsive = True  # the peer keeps up: its previous tick is waited for
        self.standing_tick: int | None = None
        self._stage: ApproachStage | None = None  # the approach's, with [approach]

    # --- the run --------------------------------------------------------------------------
    def run(self) -> int:
        """Agree the plan, then tick until the plan's end or a stop has come to a stand."""
        try:
            try:
                plan = self.role.agree(self.context)
            except (PlanError, TimeoutError) as exc:
                reason = f"no agreed plan: {exc}"
                log.error("%s STOPPING before the walk: %s", self.role.name, reason)
                self._event(
                    Stopping(role=self.role.name, tick=0, kind=StopKind.NO_PLAN, reason=reason)
                )
                self._event(Summary(role=self.role.name, status=EXIT_STOPPED, reason=str(exc)))
                return EXIT_STOPPED
            self.executor.accept_polled(plan)
            self._event(
                PlanAgreed(
                    role=self.role.name,
                    plan_id=plan.plan_id,
                    actions=[a.command for a in plan.actions],
                )
            )
            return self._ticks(plan)
        finally:
            if self._stage is not None:
                self._stage.close()
            self.recorder.close()
            self.profile.write()

    @property
    def _physical(self) -> bool:
        if self.options.stabiliser is None:
            return self.scenario.stabiliser_on
        return self.options.stabiliser

    def _body(self, plan: Plan, first_tick: int = 0) -> Segment:
        body = build_body(
            self.scenario,
            self.role.name,
            list(plan.actions),
            self.options.kind,
            self._physical,
            self.role.make_controller,
            first_tick,
        )
        body.profile = self.profile
        return Segment(body, first_tick)

    def _approach(self, plan: Plan) -> ApproachStage | None:
        """The approach's stage when the scenario has one (common/robot/approach_stage.py)."""
        if not self.scenario.approach.enabled:
            return None
        # imported here: the camera's perception (scipy.ndimage) costs a second at start-up
        from common.robot.approach import ApproachDriver
        from common.robot.approach_stage import ApproachStage

        kind, physical = self.options.kind, self._physical
        ready = next(a for a in plan.actions if a.command == "ready")  # the follower checked
        stand = walk_segment(self.scenario, self.role.name, 0, [], kind, physical)
        driver = ApproachDriver(self.scenario, self.role.name, stand, kind, physical)
        return ApproachStage(
            self.scenario, self.role.name, self.bus, self.keys, self.stamper, self.hardware,
            driver, lambda first: self._body(plan, first),
            self.time.tick_at(from_datetime(ready.execute_at)),
        )  # fmt: skip

    def _feed(self) -> PeerFeed:
        config = self.scenario.link(self.role.received_link)
        impaired = (
            None if config.is_clean and config.seed == 0 else ImpairedLink(config, self.epoch_ns)
        )
        return PeerFeed(self.time, impaired, self.scenario.safety.tick_window)

    def _ticks(self, plan: Plan) -> int:
        approach = self._stage = self._approach(plan)
        body = self._body(plan) if approach is None else approach.body()
        profile = self.profile
        feed = self._feed()
        safety = self.scenario.safety
        self.executor.on_action = lambda action: self._fire(body, action)
        end_ns = task_end_ns(list(plan.actions))
        # no sample beyond this tick can be genuine: the plan's end, a stop's longest, a window
        self.final_tick = self.time.tick_at(end_ns) + GIVE_UP_TICKS + safety.tick_window
        last_tick = last_k = -1  # the last sample's tick, the last command's
        settle_for_ticks()
        while True:
            profile.tick()
            profile.mark("other")
            wait_s = FIRST_SAMPLE_WAIT_S if last_tick < 0 else safety.sensor_timeout_s
            reading = next_sample(self.hardware, last_tick, wait_s, self.final_tick, self.role.name)
            profile.mark("waits")
            if reading is None:
                return self._world_gone(last_tick, feed, body)
            k = self.tick = reading.tick + reading.command_lead  # the command's tick
            missed = 0 if last_tick < 0 else k - last_k - 1  # ticks stepped without us
            last_tick, last_k = reading.tick, k
            lead_ns = reading.command_lead * self.ts_ns
            self.clock.advance_to(max(self.clock.now_ns(), reading.sim_ns + lead_ns))
            self._hear_peer(feed, k, reading.command_lead)
            profile.mark("waits")
            now = self.clock.now_ns()
            self.role.serve(now)
            self.executor.poll(now)
            peer = feed.visible(now)
            profile.mark("plan and peer")
            early = None
            if approach is not None:
                early = approach.tick(k, reading)
                body = approach.body()
                profile.mark("approach")
            seen = Observations(
                k, peer, feed.silent_ticks(now), self.peer.alive, self.hardware.alive,
                body.ik_failure, body.airborne_ticks, missed, reading.held_ticks,
            )  # fmt: skip
            reason = self.monitor.check(seen) or early
            if reason is not None and self.stop_reason is None:
                self._stop(k, reason, body)
            profile.mark("safety")
            tasked = approach is None or approach.handed_over  # the role's law takes the peer
            sample = self.role.leader_sample(k, peer) if tasked else None
            result = body.step(k, reading, sample)
            head = (0.0, 0.0) if approach is None else approach.head
            status = self._answer(k, body, result, feed, now >= end_ns, sample, head)
            if status is not None:
                self._event(self._summary(status, k, feed))
                time.sleep(0.05)  # let the last messages leave
                return status

    def _fire(self, body: Segment, action: PlanAction) -> None:
        """A plan's action, due now: the body starts it (the approach's: the stage)."""
        motion = body.body.motion
        t_s = motion.seconds(from_datetime(action.execute_at))
        motion.on_action(action, t_s)
        tick = self.time.tick_of_seconds(t_s) + body.first_tick
        if action.command == "approach" and self._stage is not None:
            self._stage.start(tick)
        self._event(ActionFired(role=self.role.name, command=action.command, tick=tick))

    def _hear_peer(self, feed: PeerFeed, k: int, first_tick: int) -> None:
        """The peer's states so far, and (while the peer keeps up) its state of tick k − 1
        (none before its first, `first_tick`: the first a robot commands)."""
        self._offer(feed, k)
        if feed.raw_latest_tick >= k - 1:
            self._peer_responsive = True
        if self._peer_responsive and k > first_tick:
            wait = self.scenario.safety.peer_wait_s if k > EARLY_TICKS else EARLY_PEER_WAIT_S
            self._peer_responsive = self._await_peer(feed, k, wait)

    def _answer(
        self,
        k: int,
        body: Segment,
        result: TickResult,
        feed: PeerFeed,
        due: bool,
        sample: LeaderSample | None,
        head: tuple[float, float] = (0.0, 0.0),
    ) -> int | None:
        """Send this tick's command (first: the world steps when both are in) and state; the
        exit status when the run is over, else None."""
        stopping = self.stop_reason is not None
        if stopping and self.standing_tick is None and body.standing(k):
            self.standing_tick = k
            self._event(Standing(role=self.role.name, tick=k, reason=str(self.stop_reason)))
        done = (not stopping) and due and self.executor.finished
        self.hardware.write(
            JointCommand(**self.stamper.header(), tick=k, positions=result.joint_targets, head=head)
        )
        state = body.state_message(k, self.stamper.header(), result, stopping, done)
        self.peer.publish(state)
        self.profile.mark("messaging")
        self.tick_log.log(k, state, feed, sample)
        self.profile.mark("logging")
        if done:
            return EXIT_OK
        if stopping and self.stop_tick is not None and k > self.stop_tick + GIVE_UP_TICKS:
            return EXIT_STOPPED
        if stopping and self.standing_tick is not None and k >= self.standing_tick + STAND_TICKS:
            return EXIT_STOPPED
        return None

    # --- waiting ---------------------------------------------------------------------------
    def _offer(self, feed: PeerFeed, own_tick: int) -> None:
        for state in self.peer.states.take_all():
            feed.offer(state, own_tick)

    def _await_peer(self, feed: PeerFeed, k: int, wait_s: float) -> bool:
        """Until the peer's state of tick k − 1 has arrived (it left before the peer's command,
        which the world needed before this tick); False when it did not within wait_s wall
        (then this robot stops waiting until the peer's states catch up again)."""
        give_up = time.monotonic() + wait_s
        while feed.raw_latest_tick < k - 1:
            remaining = give_up - time.monotonic()
            if remaining <= 0:
                log.warning(
                    "%s: %s's state of tick %d not here within %.2f s; not waiting for it any more",
                    self.role.name,
                    self.role.peer,
                    k - 1,
                    wait_s,
                )
                return False
            try:
                feed.offer(self.peer.states.get(remaining), k)
            except TimeoutError:
                continue
            self._offer(feed, k)
        return True

    # --- stopping --------------------------------------------------------------------------
    def _stop(self, k: int, reason: StopReason, body: Segment) -> None:
        """A safety stop: land the swing, stand, hold the load; say so once."""
        self.stop_reason, self.stop_tick = reason, k
        log.error("%s STOPPING at tick %d: %s", self.role.name, k, reason)
        self._event(Stopping(role=self.role.name, tick=k, kind=reason.kind, reason=reason.text))
        self.executor.clear_pending()
        body.stop(k)

    def _world_gone(self, last_tick: int, feed: PeerFeed, body: Segment) -> int:
        """No world: nothing to stand on or to command. Said as a stop, then the run ends."""
        if self.stop_reason is None:
            reason = StopReason(StopKind.WORLD_GONE, "the world (simhost) is gone")
            self._stop(max(last_tick, 0), reason, body)
        self._event(self._summary(EXIT_STOPPED, last_tick, feed, "world gone"))
        return EXIT_STOPPED

    def _summary(self, status: int, k: int, feed: PeerFeed, reason: str | None = None) -> Summary:
        return Summary(
            role=self.role.name,
            status=status,
            tick=k,
            reason=reason or (None if self.stop_reason is None else str(self.stop_reason)),
            stop_tick=self.stop_tick,
            standing_tick=self.standing_tick,
            duplicates=feed.duplicates,
            stale=feed.stale,
            refused=feed.refused,
            link=feed.link.stats.as_dict() if feed.link else None,
            rejections=self.bus.rejections.as_dict(),
            refused_samples=self.hardware.refused,
            viewer=self.recorder.live_report(),
        )

    def _event(self, event: Event) -> None:
        """An event for the supervisor (stdout) and the run's event log."""
        emit(event)
        record_event(self.recorder, getattr(event, "tick", None) or self.tick, event)
