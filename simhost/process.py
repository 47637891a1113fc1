"""The simhost process: a world (MuJoCo, or the kinematic LIPM world), the tick protocol over
a bus, and the observers that keep the run — what `tandem simhost` runs."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from common.clock import SIM_EPOCH, from_datetime
from common.protocol.keys import RunKeys
from common.robot.com_plan import planned_formation
from common.scenario import Scenario
from common.transport.config import SessionConfig
from common.transport.session import Bus, ZenohSession
from common.viz.events import EventLogHandler
from common.viz.recorder import RunRecorder
from simhost.goal import GoalMetrics, planned_end
from simhost.lockstep import LockstepLoop, LockstepOptions
from simhost.observers import BodiesTrack, Observer, PaperMetrics, ProgressReport, Trace
from simhost.physics.track import PhysicsTrack
from simhost.recording import WorldRecording
from simhost.scene import log_scene
from simhost.world import ROLES, Timeline, World

log = logging.getLogger("tandem.world")

WorldKind = Literal["mujoco", "lipm"]


@dataclass(frozen=True)
class WorldOptions:
    """How the world is built (its command line)."""

    kind: WorldKind = "mujoco"
    grasp: bool = True  # the hands hold the stretcher between grasp and release
    friction: float | None = None  # None: the scenario's
    drawn: bool = True  # the LIPM world poses its bodies for the recording (else none)


def world_refusals(scenario: Scenario, kind: str) -> list[str]:
    """What a world cannot play of a scenario, each naming its field (none: it plays it all);
    build_world raises WorldRefusalError with these."""
    if kind == "lipm":
        from simhost.lipm_world import refusals

        return refusals(scenario)
    from simhost.physics.placement import stretcher_refusals

    return stretcher_refusals(scenario)


def build_world(scenario: Scenario, options: WorldOptions) -> World:
    """The world of a scenario (WorldRefusalError, naming the field, for what it cannot play)."""
    if options.kind == "lipm":
        from simhost.lipm_world import LipmWorld

        return LipmWorld(scenario, options.drawn)
    from simhost.physics.world import MujocoWorld

    return MujocoWorld(scenario, options.grasp, options.friction)


def observers_for(
    world: World, recorder: RunRecorder, metrics_out: Path | None, timeline: Timeline
) -> list[Observer]:
    """What simhost keeps of a run: the metrics, the progress, the trace (beside the metrics
    file), the recording."""
    scenario = world.scenario
    planned = None
    if scenario.turns:
        planned = planned_formation(scenario, scenario.task_actions(from_datetime(SIM_EPOCH)))
    bodies = BodiesTrack(scenario.formation, planned)
    physics = world.physics_track()
    observers: list[Observer] = [
        bodies,
        PaperMetrics(bodies, timeline),
        ProgressReport(bodies, timeline),
    ]
    ends = {role: planned_end(scenario.gait_of(role), world.pose(role)) for role in ROLES}
    observers.append(GoalMetrics(ends))
    if physics is not None:
        observers.append(physics)
    if metrics_out is not None:
        observers.append(Trace(metrics_out.with_suffix(".trace.npz"), bodies, physics))
    observers.append(WorldRecording(recorder, world, bodies, physics))
    return observers


def run_world(
    world: World,
    bus: Bus,
    options: LockstepOptions,
    recorder: RunRecorder,
) -> dict[str, Any]:
    """The world's whole run on a bus; the run's metrics."""
    loop = LockstepLoop(world, bus, options, [])
    loop.observers = observers_for(world, recorder, options.metrics_out, loop.timeline)
    if world.scenario.world.camera_hz > 0:
        from simhost.camera_log import CameraLog  # its perception imports cost a second

        loop.frame_sinks.append(CameraLog(recorder))
    log_scene(world, recorder, physical=any(isinstance(o, PhysicsTrack) for o in loop.observers))
    events = EventLogHandler(recorder, "simhost", lambda: loop.tick)
    world_log, level = logging.getLogger("tandem.world"), log.level
    world_log.addHandler(events)
    world_log.setLevel(min(world_log.getEffectiveLevel(), logging.INFO))  # its lines all go
    try:
        return loop.run()
    finally:  # an interrupted run keeps what was recorded
        world.close()
        world_log.removeHandler(events)
        world_log.setLevel(level)
        for observer in loop.observers:
            if isinstance(observer, WorldRecording):
                observer.finish(loop.states())
        recorder.close()


def run_simhost(
    scenario: Scenario,
    world_options: WorldOptions,
    options: LockstepOptions,
    config: SessionConfig,
    recorder: RunRecorder,
) -> int:
    """`tandem simhost`: the world built, then its run over Zenoh (the session closed however
    it ends). Exit status 0 when both robots finished the task, 3 when not (lockstep.py
    `world_outcome`)."""
    world = build_world(scenario, world_options)
    keys = RunKeys(options.run)
    with ZenohSession(config) as session:
        session.liveliness_token(keys.alive("simhost"))
        metrics = run_world(world, session, options, recorder)
    return int(metrics["outcome"]["status"])
