"""The lockstep tick protocol a world (LIPM or MuJoCo) uses to play both robots' hardware.

Lockstep: tick k publishes SimClockTick and each robot's Sensors, waits for both robots'
JointCommand of tick k, then steps. A robot that does not answer within the wall timeout is
reported, loudly, and its last command is held (as NAO's DCM holds the last command); the world
keeps going so that the other robot can stop safely.
"""

from __future__ import annotations

import asyncio
import json
import logging
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Generic, TypeVar

import numpy as np

from common.clock import SIM_EPOCH, SimClock, from_datetime
from common.control.formation import Pose2
from common.control.lipm import Array
from common.control.metrics import (
    PairErrors,
    middle_of_single_supports,
    pair_errors,
    states_from_positions,
    zmp_tracking_errors,
)
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import JointCommand, RobotState, Sensors, SimClockTick
from common.robot.nao import JOINT_ORDER
from common.robot.task import task_end_ns
from common.scenario import Scenario
from common.scenario.schema import BodySettings
from common.transport.config import SessionConfig
from common.transport.node import Subscription, ZenohNode
from common.viz.blueprint import run_blueprint
from common.viz.recorder import RunRecorder

log = logging.getLogger("tandem.world")

CONTACT_M = 1e-4  # a sole this close to the ground is on it
RESEND_S = 0.2  # wall: re-send a tick's sensors while waiting for a robot's command
STATE_WAIT_S = 0.05  # wall: how long a tick waits for a robot's state after its command
PROGRESS_S = 0.5  # sim: how often a `progress` event reports the run so far


@dataclass
class RobotBookkeeping:
    """What the lockstep loop tracks of each robot, whatever the world."""

    role: str
    pose: Pose2
    responsive: bool = True
    gone: bool = False  # its liveliness token disappeared: do not wait for it
    missed: int = 0
    malformed: int = 0  # commands of the right tick with the wrong number of joints
    last_command_tick: int = -1


class WorldRobot(RobotBookkeeping, ABC):
    """A robot's body in some world: takes joint targets, says where its CoM is."""

    @abstractmethod
    def apply(self, positions: list[float]) -> None:
        """Take this tick's joint targets."""

    @abstractmethod
    def hold(self) -> None:
        """No command this tick: hold the last one (as NAO's DCM does)."""

    @abstractmethod
    def com(self) -> Array:
        """The body's CoM (x, y) in the robot's own frame, now."""


R = TypeVar("R", bound=WorldRobot)


class LockstepWorld(ABC, Generic[R]):
    """Both robots' hardware in lockstep sim time; records the run's metrics.

    A world says how a robot is made (`_robot`), what its hardware reports (`sensors`), and
    what happens between two ticks (`advance`); the tick protocol, the waiting and the
    metrics are here.
    """

    def __init__(
        self,
        scenario: Scenario,
        run: str,
        session: SessionConfig,
        command_timeout_s: float | None = None,
        max_sim_s: float | None = None,
        metrics_out: Path | None = None,
        recorder: RunRecorder | None = None,
        real_time: bool = False,
    ) -> None:
        self.scenario = scenario
        self.real_time = real_time  # pace the ticks to the wall clock (else: as fast as lockstep)
        self.keys = RunKeys(run)
        self.session = session
        # wall: a robot silent this long is reported and its last command held
        self.command_timeout_s = command_timeout_s or scenario.safety.command_timeout_s
        self.metrics_out = metrics_out
        self.clock = SimClock()
        self.epoch_ns = from_datetime(SIM_EPOCH)
        model = scenario.model
        self.ts_s = model.ts_s
        actions = scenario.task_actions(self.epoch_ns)
        end_s = (task_end_ns(actions) - self.epoch_ns) / 1e9
        self.task_end_s = end_s
        self.max_ticks = round((max_sim_s or end_s + 15.0) / self.ts_s)
        self.task_start_tick = round(
            (from_datetime(actions[0].execute_at) - self.epoch_ns) / 1e9 / self.ts_s
        )
        walk = next(a for a in actions if a.command == "walk")
        walk_s = (from_datetime(walk.execute_at) - self.epoch_ns) / 1e9
        self.walk_start_s = walk_s  # a push's time counts from here (docs/scenarios.md)
        self.steady_from_s = walk_s + scenario.leader_gait.walk_end_s + scenario.metrics.settle_s
        self.robots = {
            "leader": self._robot("leader", Pose2(0.0, 0.0, 0.0), scenario.leader_body),
            "follower": self._robot("follower", scenario.follower_pose, scenario.follower_body),
        }
        self.stamper = Stamper("simhost", self.clock.now_ns)
        self.com_world: dict[str, list[Array]] = {r: [] for r in self.robots}
        self.states: dict[str, dict[int, RobotState]] = {r: {} for r in self.robots}
        self.recorder = recorder or RunRecorder(run, "simhost", "off", Path("."), self.ts_s)
        self.rejections: dict[str, int] = {}

    @abstractmethod
    def _robot(self, role: str, pose: Pose2, mismatch: BodySettings) -> R:
        """One robot's body, standing at the start of the task."""

    @abstractmethod
    def sensors(self, robot: R, k: int) -> Sensors:
        """What the robot's hardware reports at tick k."""

    @abstractmethod
    def advance(self) -> None:
        """Physics from this tick to the next (the commands are applied)."""

    async def _command(
        self,
        commands: Subscription[JointCommand],
        robot: R,
        k: int,
        resend: Callable[[], None],
    ) -> None:
        if robot.gone:
            robot.responsive = False
        if not robot.responsive:
            for command in commands.take_all():
                robot.responsive = True  # it came back
                if command.tick == k:
                    robot.apply(command.positions)
                    robot.last_command_tick = k
                    return
            robot.hold()
            return
        timeout = self.command_timeout_s if k > 0 else 30.0  # the first tick waits for the plan
        try:
            async with asyncio.timeout(timeout):
                while True:
                    if robot.gone:
                        raise TimeoutError
                    try:
                        command = await commands.next(RESEND_S)
                    except TimeoutError:
                        resend()  # a robot that joined late, or a lost sample
                        continue
                    if command.tick != k:
                        continue
                    if len(command.positions) != len(JOINT_ORDER):
                        robot.malformed += 1
                        log.error(
                            "tick %d: the %s sent %d joint targets, not %d: ignored",
                            k,
                            robot.role,
                            len(command.positions),
                            len(JOINT_ORDER),
                        )
                        continue
                    robot.apply(command.positions)
                    robot.last_command_tick = k
                    return
        except TimeoutError:
            robot.responsive = False
            robot.missed += 1
            log.error(
                "tick %d: no joint command from the %s within %.1f s (wall); holding "
                "its last command: is it running?",
                k,
                robot.role,
                timeout,
            )
            robot.hold()

    async def _await_states(self, states: dict[str, Subscription[RobotState]], k: int) -> None:
        """Record the robots' states of tick k: they leave just after the commands, so they
        are here or about to be (waiting up to STATE_WAIT_S wall for stragglers)."""
        self._record(states)
        loop = asyncio.get_running_loop()
        give_up = loop.time() + STATE_WAIT_S
        for role, subscription in states.items():
            while k not in self.states[role] and self.robots[role].responsive:
                remaining = give_up - loop.time()
                if remaining <= 0:
                    return
                try:
                    state = await subscription.next(remaining)
                except TimeoutError:
                    return
                self.states[role][state.tick] = state

    def _record(self, states: dict[str, Subscription[RobotState]]) -> None:
        for role, subscription in states.items():
            for state in subscription.take_all():
                self.states[role][state.tick] = state

    async def run(self) -> int:
        async with ZenohNode(self.session, self.clock) as node:
            node.liveliness_token(self.keys.alive("simhost"))
            clock_out = node.publisher(self.keys.sim_clock)
            sensors_out = {r: node.publisher(self.keys.sensors(r)) for r in self.robots}
            commands = {r: node.subscribe(self.keys.cmd(r), JointCommand, 64) for r in self.robots}
            states = {
                r: node.subscribe(self.keys.state(r), RobotState, 100_000) for r in self.robots
            }
            watcher = asyncio.create_task(self._watch(node))
            self.log_scene()
            print(json.dumps({"event": "ready", "role": "simhost"}), flush=True)
            loop = asyncio.get_running_loop()
            wall_start = loop.time()
            done = 0  # ticks stepped
            timed_from = wall_start  # tick 1 on: tick 0 waits for the robots to agree a plan
            for k in range(self.max_ticks):
                if k > 0:
                    await self._await_states(states, k - 1)  # sent just after the commands
                    if self._over():
                        self._book(k - 1)
                        break
                if k == 1:
                    timed_from = loop.time()
                if self.real_time:
                    await asyncio.sleep(max(0.0, wall_start + k * self.ts_s - loop.time()))
                clock_out.put(
                    SimClockTick(**self.stamper.header(), tick=k, sim_ns=self.clock.now_ns())
                )
                readings = {role: self.sensors(robot, k) for role, robot in self.robots.items()}
                for role, reading in readings.items():
                    sensors_out[role].put(reading)
                if k > 0:
                    self._book(k - 1)  # the last tick's books while the robots compute this one
                for role, robot in self.robots.items():
                    await self._command(
                        commands[role], robot, k, partial(sensors_out[role].put, readings[role])
                    )
                self.advance()
                done = k + 1
                self.clock.advance_to(self.clock.now_ns() + round(self.ts_s * 1e9))
            else:
                if done:
                    await self._await_states(states, done - 1)
                    self._book(done - 1)
            loop_wall_s = loop.time() - timed_from
            await asyncio.sleep(0.1)
            self._record(states)
            watcher.cancel()
            self.rejections = dict(node.rejections.counts)
        metrics = self.metrics(done)
        timed = max(done - 1, 0)
        metrics["loop"] = {
            "ticks_timed": timed,
            "wall_s": loop_wall_s,
            "real_time_factor": timed * self.ts_s / loop_wall_s if loop_wall_s > 0 else None,
        }
        self.log_metrics()
        self.recorder.close()
        if self.metrics_out is not None:
            self.metrics_out.write_text(json.dumps(metrics, indent=2))
            self.write_trace(self.metrics_out.with_suffix(".trace.npz"))
        print(json.dumps({"event": "summary", "role": "simhost", **metrics}), flush=True)
        return 0

    def _book(self, k: int) -> None:
        """What tick k's physics left, recorded (the world's series, the bodies' CoM, Rerun,
        progress). Nothing in the world moves until the next `advance`, so this runs after the
        next tick's sensors are out, while the robots compute."""
        self.record_tick()
        for role, robot in self.robots.items():
            self.com_world[role].append(robot.pose.to_world(robot.com()))
            com = self.com_world[role][-1]
            self.recorder.pose(k, f"world/{role}/com", [com[0], com[1], 0.0])
        self.log_bodies(k)
        if k % round(PROGRESS_S / self.ts_s) == 0:
            self.report_progress(k)

    def record_tick(self) -> None:
        """Record the world's own series for the tick just stepped (a world with some says
        how)."""

    def log_bodies(self, k: int) -> None:
        """Log the bodies' poses of tick k (a world with bodies says how)."""

    def log_scene(self) -> None:
        """Log what does not move: the frame convention, the footsteps."""
        import rerun as rr

        if not self.recorder.enabled:
            return
        self.recorder.blueprint(run_blueprint())
        self.recorder.static("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
        for role, robot in self.robots.items():
            gait = self.scenario.gait_of(role)
            points = np.array([robot.pose.to_world(step.point) for step in gait.footsteps])
            self.recorder.static(
                f"world/{role}/footsteps",
                rr.Points3D(np.column_stack([points, np.zeros(len(points))]), radii=0.01),
            )

    def displacement_error(self) -> Array:
        """(n, 2): follower − leader − Δ of the bodies' true CoM in the world, tick by tick."""
        n = min(len(v) for v in self.com_world.values())
        leader = np.array(self.com_world["leader"][:n]).reshape(n, 2)
        follower = np.array(self.com_world["follower"][:n]).reshape(n, 2)
        return np.asarray(follower - leader - self.scenario.formation.position_offset_m)

    def report_progress(self, k: int) -> None:
        """A `progress` event: sim time, the pair's error now and worst since the task began,
        each robot's latest |ZMP error| (what a supervisor shows live)."""
        error = self.displacement_error()[self.task_start_tick :]
        zmp: dict[str, list[float]] = {}
        for role, by_tick in self.states.items():
            if by_tick:
                last = by_tick[max(by_tick)]
                zmp[role] = np.abs(np.subtract(last.zmp_measured, last.zmp_reference)).tolist()
        event = {
            "event": "progress",
            "role": "simhost",
            "tick": k,
            "sim_s": k * self.ts_s,
            "task_end_s": self.task_end_s,
            "pair_error_m": np.abs(error[-1]).tolist() if len(error) else None,
            "pair_error_max_m": np.abs(error).max(axis=0).tolist() if len(error) else None,
            "zmp_error_m": zmp,
        }
        print(json.dumps(event), flush=True)

    def log_metrics(self) -> None:
        """The pair's errors over the run, as series."""
        if not self.recorder.enabled or min(len(v) for v in self.com_world.values()) < 3:
            return
        error = self.displacement_error()
        for k in range(len(error)):
            self.recorder.scalar(k, "pair/displacement_error/x", error[k, 0])
            self.recorder.scalar(k, "pair/displacement_error/y", error[k, 1])

    async def _watch(self, node: ZenohNode) -> None:
        """A robot whose liveliness token goes is not waited for any more."""
        seen: set[str] = set()
        async for key, alive in node.watch_liveliness(self.keys.alive_all):
            role = key.rsplit("/", 1)[-1]
            if role in self.robots:
                if alive:
                    seen.add(role)
                    self.robots[role].gone = False
                elif role in seen:
                    if self._finished(role):
                        log.info("the %s has finished and left", role)
                    else:
                        log.error("the %s's liveliness token is gone", role)
                    self.robots[role].gone = True

    def _robots_report(self) -> dict[str, Any]:
        """What each robot's hardware interface saw: silence, bad commands."""
        return {
            "robots": {
                r: {
                    "responsive": rb.responsive,
                    "missed_ticks": rb.missed,
                    "last_command_tick": rb.last_command_tick,
                    "malformed_commands": rb.malformed,
                    "clamped_commands": getattr(rb, "clamped", 0),
                    "fell_at_tick": getattr(rb, "fell_at_tick", None),
                }
                for r, rb in self.robots.items()
            },
            "rejected_messages": dict(self.rejections),
        }

    def write_trace(self, path: Path) -> None:
        """Per-tick series of the run (numpy .npz): true CoM in the world, what robots said."""
        series: dict[str, Array] = {}
        for role in self.robots:
            series[f"{role}_com_world"] = np.array(self.com_world[role])
            by_tick = self.states[role]
            ticks = sorted(by_tick)
            series[f"{role}_tick"] = np.array(ticks)
            series[f"{role}_zmp_measured"] = np.array([by_tick[t].zmp_measured for t in ticks])
            series[f"{role}_zmp_reference"] = np.array([by_tick[t].zmp_reference for t in ticks])
            series[f"{role}_support"] = np.array([by_tick[t].support for t in ticks])
            series[f"{role}_zmp_tick"] = np.array([by_tick[t].zmp_tick for t in ticks])
            series[f"{role}_com_estimate"] = np.array(
                [(by_tick[t].com_x[0], by_tick[t].com_y[0]) for t in ticks]
            )
        series.update(self.world_trace())
        np.savez(path, **series)  # type: ignore[arg-type]

    def _over(self) -> bool:
        """Both robots finished, stopped or gone."""

        return all(not self.robots[r].responsive or self._finished(r) for r in self.robots)

    def _finished(self, role: str) -> bool:
        """The robot's last state says it finished the task."""
        last = self.states[role].get(max(self.states[role], default=-1))
        return last is not None and last.finished

    def metrics(self, ticks: int) -> dict[str, Any]:
        """Pair errors from the bodies' true CoM; ZMP errors from what the robots reported."""
        ts = self.ts_s
        positions = {r: np.array(v) for r, v in self.com_world.items()}
        n = min(len(v) for v in positions.values())
        if n < 3:
            return {
                "scenario": self.scenario.name,
                "ticks": ticks,
                "sim_s": ticks * ts,
                "error": "the run ended before it began",
                **self._robots_report(),
            }

        pair = pair_errors(
            states_from_positions(positions["leader"][:n], ts),
            states_from_positions(positions["follower"][:n], ts),
            self.scenario.formation,
        )
        # the task starts at its first action: before it the robots stand and settle
        start = min(self.task_start_tick, n - 1)
        pair = PairErrors(
            pair.displacement_m[start:], pair.velocity_mps[start:], pair.acceleration_mps2[start:]
        )
        out: dict[str, Any] = {
            "scenario": self.scenario.name,
            "ticks": ticks,
            "sim_s": ticks * ts,
            "pair": pair.as_dict(),
        }
        for role, by_tick in self.states.items():
            if not by_tick:
                continue
            ticks_sorted = sorted(by_tick)
            times = np.array([by_tick[t].zmp_tick * ts for t in ticks_sorted])
            measured = np.array([by_tick[t].zmp_measured for t in ticks_sorted])
            # the reference at the tick the measurement belongs to
            ref_at = {t: by_tick[t].zmp_reference for t in ticks_sorted}
            reference = np.array(
                [ref_at.get(by_tick[t].zmp_tick, by_tick[t].zmp_reference) for t in ticks_sorted]
            )
            steady_from = min(self.steady_from_s, float(times[-1]))
            # the support each measurement was taken in
            support = [by_tick.get(by_tick[t].zmp_tick, by_tick[t]).support for t in ticks_sorted]
            out[role] = zmp_tracking_errors(
                times, reference, measured, steady_from, middle_of_single_supports(support)
            ).as_dict()
        out.update(self._robots_report())
        out.update(self.world_metrics())
        return out

    def world_metrics(self) -> dict[str, Any]:
        """What a world measures beyond the robots (a world with a stretcher says what)."""
        return {}

    def world_trace(self) -> dict[str, Array]:
        """Per-tick series a world keeps beyond the robots' (for the trace file)."""
        return {}
