"""The lockstep tick protocol by which a world plays both robots' hardware.

Tick k: each robot's Sensors go out; the world waits for both robots' JointCommand of tick k,
then steps. Strict, a tick's command answers the tick's own sensors: the world waits while the
robots compute. Pipelined (`LockstepOptions.pipelined`, `Sensors.command_lead` = 1), it
answers the previous tick's sensors, as a NAO's DCM applies a cycle's commands at the next
cycle: the world steps tick k while the robots compute the command of tick k + 1 (tick 0 steps
on the servos' initial targets, once both robots have answered its sensors). Either way the
run is the same run whatever the load. The previous tick's books (the observers: metrics,
trace, progress, Rerun) are kept while the robots compute. A robot that does not answer within
the wall timeout is reported, loudly, and its last command held (as NAO's DCM holds the last
command); the world keeps going so that the other robot can stop safely. A robot whose
liveliness token goes is not waited for.

The world takes a robot's command only from that robot's key, once per tick (the first for
tick k), and its metrics only from the first state each robot sent for a tick.
"""

from __future__ import annotations

import faulthandler
import logging
import time
from collections.abc import Callable, Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec

from common.clock import Timebase
from common.collector import settle_for_ticks
from common.events import Ready, Summary, emit
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import JointCommand, RobotState, Sensors
from common.robot.nao import JOINT_ORDER
from common.timing import TickProfile
from common.transport.session import Bus, Inbox, Publisher
from simhost.observers import Observer
from simhost.world import ROLES, RobotPort, Shot, Timeline, World

log = logging.getLogger("tandem.world")

RESEND_S = 0.2  # wall: re-send a tick's sensors while waiting for a robot's command
STALL_MARGIN_S = 0.5  # wall: a tick this much past its waits for the robots dumps the stacks
REARM_S = 0.25  # wall: the stall dump is re-armed this often (each arming starts a thread)
STATE_WAIT_S = 0.05  # wall: how long a tick waits for a robot's state after its command
FIRST_COMMAND_WAIT_S = 30.0  # wall: the first tick waits for the robots to agree a plan
AFTER_TASK_S = 15.0  # sim: a run that has not ended this long after the task's end is stopped
SENSE_ORDER = ("follower", "leader")


@dataclass(frozen=True)
class LockstepOptions:
    """How the world's loop runs (its command line)."""

    run: str
    command_timeout_s: float | None = None  # None: the scenario's [safety]
    max_sim_s: float | None = None
    metrics_out: Path | None = None
    real_time: bool = False  # pace the ticks to the wall clock (else: as fast as lockstep)
    start_wait_s: float = FIRST_COMMAND_WAIT_S  # wall: the first tick's wait for both robots
    pipelined: bool = False  # a tick's command answers the previous tick's sensors


class _StallDump:
    """Every thread's stack to stderr when a tick outlasts its waits for the robots' commands
    (each robot's in turn) and a margin: re-armed every REARM_S (or when the wait changes),
    its timeout that much longer, so no tick is given less than its waits and the margin."""

    def __init__(self, robots: int) -> None:
        self.robots = robots
        self._armed_at = -REARM_S
        self._wait_s = -1.0

    def arm(self, wait_s: float) -> None:
        now = time.monotonic()
        if wait_s != self._wait_s or now - self._armed_at >= REARM_S:
            faulthandler.dump_traceback_later(self.robots * wait_s + STALL_MARGIN_S + REARM_S)
            self._armed_at, self._wait_s = now, wait_s


def world_outcome(
    robots: dict[str, dict[str, Any]],
    gone: Collection[str] = (),
) -> tuple[int, str | None]:
    """The world's exit status from its robots' reports (`LockstepLoop._robots_report`) and
    the robots whose liveliness went (`gone`): 0 when both finished the task, else 3 and why,
    robot by robot (the robots' own status for a stop: docs/robots.md)."""
    why = []
    for role, robot in robots.items():
        if robot.get("fell_at_tick") is not None:
            why.append(f"the {role} fell at tick {robot['fell_at_tick']}")
        elif robot["finished"]:
            continue
        elif robot["last_command_tick"] < 0:
            why.append(f"the {role} never sent a command")
        elif role in gone or not robot["responsive"]:
            lost = "went away" if role in gone else "stopped answering"
            why.append(f"the {role} {lost} after tick {robot['last_command_tick']}")
        else:
            why.append(f"the {role} did not finish the task")
    return (0, None) if not why else (3, "; ".join(why))


class _RobotLink:
    """One robot's side of the protocol: its sensors out, its commands and states in."""

    def __init__(
        self,
        bus: Bus,
        keys: RunKeys,
        role: str,
    ) -> None:
        self.port = RobotPort(role)
        self.sensors: Publisher = bus.publisher(keys.sensors(role))
        self.camera: Publisher = bus.publisher(keys.camera(role))
        self.commands: Inbox[JointCommand] = bus.inbox(keys.cmd(role), JointCommand, 64)
        self.states: Inbox[RobotState] = bus.inbox(keys.state(role), RobotState, 100_000)
        self.by_tick: dict[int, RobotState] = {}
        self.finished_tick: int | None = None  # the first tick whose state says it finished

    def record(self, state: RobotState, now_tick: int, window: int) -> None:
        """A state that came while the world is at `now_tick`: each tick's first kept (a later
        one for the same tick is a duplicate: it never replaces the first); one whose tick
        (or whose ZMP's tick) lies outside the window is refused and counted."""
        if not (now_tick - window <= state.zmp_tick <= state.tick <= now_tick + window):
            self.port.refused += 1
            return
        if state.tick not in self.by_tick:
            self.by_tick[state.tick] = state
            if state.finished and (self.finished_tick is None or state.tick < self.finished_tick):
                self.finished_tick = state.tick

    def record_states(self, now_tick: int, window: int) -> None:
        """Every state already here."""
        for state in self.states.take_all():
            self.record(state, now_tick, window)

    def take(self, k: int) -> JointCommand | None:
        """The robot's command of tick k among those already here."""
        found = None
        for command in self.commands.take_all():
            if found is None and self.usable(command, k):
                found = command
        return found

    def usable(self, command: JointCommand, k: int) -> bool:
        """A command for tick k with every joint (others counted and dropped)."""
        port = self.port
        if command.tick != k:
            if command.tick < k:
                port.late += 1
            return False
        if len(command.positions) != len(JOINT_ORDER):
            port.malformed += 1
            log.error(
                "tick %d: the %s sent %d joint targets, not %d: ignored",
                k,
                port.role,
                len(command.positions),
                len(JOINT_ORDER),
            )
            return False
        return True

    def next_state(self, now_tick: int, window: int, wait_s: float) -> bool:
        """One more of the robot's states recorded, waiting up to wait_s; False if none came."""
        try:
            self.record(self.states.get(wait_s), now_tick, window)
        except TimeoutError:
            return False
        return True

    def state_missed(self, k: int, timeout_s: float) -> None:
        """Its command of tick k came, its state did not: not waited for any more."""
        self.port.responsive = False
        log.error(
            "tick %d: the %s's command came but not its state within %.1f s (wall); holding "
            "its commands from now: is it running?",
            k,
            self.port.role,
            timeout_s,
        )

    def finished(self, by_tick: int | None = None) -> bool:
        """A state of the robot's (of a tick ≤ `by_tick`, when given) says it finished the
        task: a pipelined robot's state of the tick the world is about to step may already be
        here, and the world steps that tick all the same."""
        done = self.finished_tick
        return done is not None and (by_tick is None or done <= by_tick)


class LockstepLoop:
    """Both robots' hardware in lockstep sim time (see the module docstring)."""

    def __init__(
        self,
        world: World,
        bus: Bus,
        options: LockstepOptions,
        observers: list[Observer],
    ) -> None:
        self.world = world
        self.options = options
        self.observers = observers
        scenario = world.scenario
        self.keys = RunKeys(options.run)
        self.ts_s = scenario.model.ts_s
        self.time = Timebase(self.ts_s)
        self.ts_ns, self.epoch_ns = self.time.ts_ns, self.time.epoch_ns
        self.timeline = Timeline.of(scenario)
        self.max_ticks = round(
            (options.max_sim_s or self.timeline.task_end_s + AFTER_TASK_S) / self.ts_s
        )
        self.command_timeout_s = options.command_timeout_s or scenario.safety.command_timeout_s
        self.window = scenario.safety.tick_window  # a state's tick this far behind is refused
        self.stamper = Stamper("simhost", self._sim_ns)
        self.sim_ns = self.epoch_ns
        self.links = {role: _RobotLink(bus, self.keys, role) for role in ROLES}
        self.bus = bus
        self._seen: set[str] = set()
        self.tick = 0  # the tick being played (what the world's log lines belong to)
        self.lead = 1 if options.pipelined else 0  # Sensors.command_lead
        self.profile = TickProfile("simhost")
        self.frame_sinks: list[Callable[[str, Shot], None]] = []  # each camera frame, too
        bus.on_liveliness(self.keys.alive_all, self._on_token)

    def _sim_ns(self) -> int:
        return self.sim_ns

    def _on_token(self, key: str, alive: bool) -> None:
        """A robot whose liveliness token goes is not waited for any more."""
        role = key.rsplit("/", 1)[-1]
        link = self.links.get(role)
        if link is None:
            return
        if alive:
            self._seen.add(role)
            link.port.gone = False
        elif role in self._seen:
            if link.finished():
                log.info("the %s has finished and left", role)
            else:
                log.error("the %s's liveliness token is gone", role)
            link.port.gone = True

    # --- the run --------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Tick until both robots are done (or gone), then the run's metrics. A tick longer
        than its waits for the robots (each robot's command timeout in turn) and a margin (the
        world stuck, not waiting for a robot) writes every thread's stack to stderr (the
        process's log), to say where (_StallDump)."""
        try:
            return self._run()
        finally:
            faulthandler.cancel_dump_traceback_later()

    def _run(self) -> dict[str, Any]:
        emit(Ready(role="simhost"))
        wall_start = timed_from = time.monotonic()
        stepped = 0
        profile = self.profile
        previous: dict[str, Sensors] = {}  # the sensors a pipelined tick's commands answer
        first: dict[str, JointCommand | None] = {}  # a pipelined run's commands of tick 1
        stall = _StallDump(len(self.links))
        settle_for_ticks()
        for k in range(self.max_ticks):
            self.tick = k
            profile.tick()
            stall.arm(self._command_wait(k))
            if k > self.lead:  # a robot's first state is of the first tick it commands
                self._await_states(k - 1)
                profile.mark("waits")
                if self._over(k - 1):
                    self._book(k - 1)
                    break
            if k == 1:
                timed_from = time.monotonic()
            if self.options.real_time:
                time.sleep(max(0.0, wall_start + k * self.ts_s - time.monotonic()))
                profile.mark("pacing")
            readings = self._sense(k)
            if k > 0:
                self._book(k - 1)  # the last tick's books while the robots compute
                profile.mark("books")
            if self.lead == 0:
                for role, link in self.links.items():
                    self._command(link, k, readings[role])
            elif k == 0:  # tick 0 steps on the servos' initial targets once both robots are in
                first = {r: self._receive(link, 1, readings[r]) for r, link in self.links.items()}
            else:
                for role, link in self.links.items():
                    command = first.pop(role) if k == 1 else self._receive(link, k, previous[role])
                    self._act(link, command)
            profile.mark("waits")
            previous = readings
            self.world.advance()
            profile.mark("physics")
            stepped = k + 1
            self.sim_ns += self.ts_ns
        else:
            if stepped:
                self._await_states(stepped - 1)
                self._book(stepped - 1)
        faulthandler.cancel_dump_traceback_later()
        loop_wall_s = time.monotonic() - timed_from
        time.sleep(0.1)
        for link in self.links.values():
            link.record_states(stepped, self.window)
        return self._finish(stepped, loop_wall_s)

    def _sense(self, k: int) -> dict[str, Sensors]:
        """Each robot's sensors, sent as soon as they are read: the follower's first (its
        tick is the longer one)."""
        readings = {}
        for role in SENSE_ORDER:
            reading = self.world.sensors(role, k, self.stamper.header(), self.sim_ns)
            held = self.links[role].port.held
            if held or self.lead:
                reading = msgspec.structs.replace(reading, held_ticks=held, command_lead=self.lead)
            readings[role] = reading
            self.profile.mark("sensing")
            self.links[role].sensors.put(readings[role])
            self.profile.mark("messaging")
        self._shoot(k)
        return readings

    def _shoot(self, k: int) -> None:
        """The cameras' frames of tick k when due, after its sensors (the robots compute
        meanwhile; nothing moves until the world steps)."""
        shots = self.world.camera_shots(k, self.stamper.header)
        if not shots:
            return
        for role, shot in shots.items():
            self.links[role].camera.put(shot.frame)
            for sink in self.frame_sinks:
                sink(role, shot)
        self.profile.mark("camera")

    def _book(self, k: int) -> None:
        """What tick k's physics left, for every observer (nothing moves until the next
        `advance`, so this runs after the next tick's sensors are out, while the robots
        compute)."""
        snapshot = self.world.snapshot(k)
        states = {role: link.by_tick for role, link in self.links.items()}
        for observer in self.observers:
            observer.on_tick(snapshot, states)

    # --- waiting ---------------------------------------------------------------------------
    def _command_wait(self, k: int) -> float:
        """Wall time tick k waits for each robot's command: the first, the robots' start."""
        return self.options.start_wait_s if k <= self.lead else self.command_timeout_s

    def _command(self, link: _RobotLink, k: int, reading: Sensors) -> None:
        """Apply the robot's command of tick k (waiting for it, re-sending the sensors it
        answers, `reading`, now and then), or hold its last one."""
        self._act(link, self._receive(link, k, reading))

    def _act(self, link: _RobotLink, command: JointCommand | None) -> None:
        """A command received is applied; none: the last one is held."""
        if command is None:
            self._hold(link.port)
        else:
            self._apply(link, command)

    def _receive(self, link: _RobotLink, k: int, reading: Sensors) -> JointCommand | None:
        """The robot's command of tick k: waited for while the robot keeps up (re-sending
        `reading` now and then), else taken if already here; None when it did not come."""
        port = link.port
        if port.gone:
            port.responsive = False
        if not port.responsive:
            command = link.take(k)
            if command is not None:
                port.responsive = True  # it came back
            return command
        timeout = self._command_wait(k)
        give_up = time.monotonic() + timeout
        while not port.gone:
            remaining = give_up - time.monotonic()
            if remaining <= 0:
                break
            try:
                command = link.commands.get(min(RESEND_S, remaining))
            except TimeoutError:
                # for a robot that joined late, or lost the sample: a new message of the same
                # tick (the same one again would be dropped as a replay)
                link.sensors.put(msgspec.structs.replace(reading, **self.stamper.header()))
                continue
            if link.usable(command, k):
                return command
        port.responsive = False
        port.missed += 1
        log.error(
            "tick %d: no joint command from the %s within %.1f s (wall); holding its last "
            "command: is it running?",
            k,
            port.role,
            timeout,
        )
        return None

    def _hold(self, port: RobotPort) -> None:
        """The robot's last command stays (the servos keep their targets); its next samples
        say how many ticks were stepped so (it stops on reading it)."""
        port.held += 1
        self.world.hold(port.role)

    def _apply(self, link: _RobotLink, command: JointCommand) -> None:
        self.world.apply(link.port.role, command.positions, command.head)
        link.port.last_command_tick = command.tick

    def _await_states(self, k: int) -> None:
        """The robots' states of tick k: each leaves just after its command, so it is here or
        on its way. A robot whose command of tick k came is waited for as for a command (a
        loaded machine cannot make the run's books, or its end, a tick different), and one
        silent that long is not waited for again, as after a missed command (its wait counts
        against the same timeout); one whose command did not come, up to STATE_WAIT_S."""
        start = time.monotonic()
        for link in self.links.values():
            link.record_states(k, self.window)
            port = link.port
            commanded = port.last_command_tick == k
            give_up = start + (self.command_timeout_s if commanded else STATE_WAIT_S)
            while k not in link.by_tick and port.responsive and not port.gone:
                remaining = give_up - time.monotonic()
                if remaining <= 0 or not link.next_state(k, self.window, remaining):
                    if commanded:
                        link.state_missed(k, self.command_timeout_s)
                    break

    def _over(self, stepped: int) -> bool:
        """Both robots finished by the last tick stepped, stopped or gone."""
        return all(
            not link.port.responsive or link.finished(stepped) for link in self.links.values()
        )

    # --- the end ---------------------------------------------------------------------------
    def _finish(self, stepped: int, loop_wall_s: float) -> dict[str, Any]:
        timed = max(stepped - 1, 0)
        loop = {
            "ticks_timed": timed,
            "wall_s": loop_wall_s,
            "real_time_factor": timed * self.ts_s / loop_wall_s if loop_wall_s > 0 else None,
        }
        metrics: dict[str, Any] = {
            "scenario": self.world.scenario.name,
            "ticks": stepped,
            "sim_s": stepped * self.ts_s,
        }
        for observer in self.observers:
            metrics.update(observer.finish(self.states()))
        self.profile.write()
        metrics.update(self._robots_report())
        metrics["loop"] = loop
        gone = {role for role, link in self.links.items() if link.port.gone}
        status, reason = world_outcome(metrics["robots"], gone)
        metrics["outcome"] = {"status": status, "reason": reason}
        if reason is not None:
            log.error("the task was not completed: %s", reason)
        if self.options.metrics_out is not None:
            import json

            self.options.metrics_out.write_text(json.dumps(metrics, indent=2))
        emit(Summary(role="simhost", status=status, tick=stepped, reason=reason, metrics=metrics))
        return metrics

    def states(self) -> dict[str, dict[int, RobotState]]:
        """Each robot's first state of each tick, so far."""
        return {role: link.by_tick for role, link in self.links.items()}

    def _robots_report(self) -> dict[str, Any]:
        """What each robot's hardware link saw: silence, bad commands, the world's own view."""
        world = self.world.report()
        robots = {}
        for role, link in self.links.items():
            port = link.port
            robots[role] = {
                "finished": link.finished(),
                "responsive": port.responsive,
                "missed_ticks": port.missed,
                "last_command_tick": port.last_command_tick,
                "malformed_commands": port.malformed,
                "late_commands": port.late,
                "refused_states": port.refused,
                **world.get(role, {}),
            }
        return {"robots": robots, "rejected_messages": self.bus.rejections.as_dict()}
