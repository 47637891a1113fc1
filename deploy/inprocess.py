"""A whole run in one process: the world and both robots as threads on the in-process bus
(common/transport/local.py), each running the very loop it runs as its own process.

The tick protocol is lockstep and every impairment is decided in sim time, so the run is the
three-process run, tick for tick (tests compare them); it costs no Zenoh and no process start,
which makes it the cheap way to run many scenarios and to profile.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from common.errors import TandemError
from common.protocol.auth import RunAuth, new_run_key
from common.protocol.keys import RunKeys
from common.robot.hardware import LockstepHardware
from common.robot.loop import RobotLoop, RobotOptions
from common.robot.role import Role
from common.scenario import Scenario
from common.transport.local import LocalBus
from common.viz.recorder import RunRecorder
from follower.role import FollowerRole
from leader.role import LeaderRole
from simhost.lockstep import LockstepOptions
from simhost.process import WorldOptions, build_world, run_world

JOIN_TIMEOUT_S = 600.0


class InProcessError(TandemError):
    """A thread of an in-process run failed or did not end; says which."""


@dataclass
class InProcessResult:
    """The world's metrics and each robot's exit status."""

    metrics: dict[str, Any]
    status: dict[str, int]


def _thread(name: str, target: Callable[[], Any], out: dict[str, Any]) -> threading.Thread:
    def body() -> None:
        try:
            out[name] = target()
        except BaseException as exc:  # reported by the caller, with the thread's name
            out[name] = exc

    return threading.Thread(target=body, name=name, daemon=True)


def run_in_process(
    scenario: Scenario,
    run: str = "inprocess",
    world: WorldOptions | None = None,
    robot: RobotOptions | None = None,
    naive: bool = False,
    metrics_out: Path | None = None,
    max_sim_s: float | None = None,
    recording_dir: Path | None = None,
    pipelined: bool = False,
) -> InProcessResult:
    """The run of a scenario with the world and both robots as threads of this process;
    `recording_dir`: each saves its recording there (`<role>.rrd`), else none records;
    `pipelined`: the lockstep's (simhost/lockstep.py)."""
    world = world or WorldOptions()
    bus = LocalBus()
    keys = RunKeys(run)
    rerun = "off" if recording_dir is None else "save"
    directory = Path(".") if recording_dir is None else recording_dir
    options = robot or RobotOptions(
        run=run, stabiliser=world.kind == "mujoco", rerun=rerun, rerun_dir=str(directory)
    )
    built = build_world(scenario, dataclasses.replace(world, drawn=recording_dir is not None))
    run_key = new_run_key()  # tagged and verified as over Zenoh
    world_session = bus.session(RunAuth(run_key, run, "simhost"))
    world_session.liveliness_token(keys.alive("simhost"))
    recorder = RunRecorder(run, "simhost", rerun, directory, scenario.model.ts_s)
    results: dict[str, Any] = {}
    threads = [
        _thread(
            "simhost",
            lambda: run_world(
                built,
                world_session,
                LockstepOptions(
                    run, max_sim_s=max_sim_s, metrics_out=metrics_out, pipelined=pipelined
                ),
                recorder,
            ),
            results,
        )
    ]
    roles: list[Role] = [FollowerRole(naive=naive), LeaderRole()]
    for role in roles:
        session = bus.session(RunAuth(run_key, run, role.name))
        session.liveliness_token(keys.alive(role.name))
        loop = RobotLoop(
            role, scenario, options, session, LockstepHardware(session, keys, role.name)
        )
        threads.append(_thread(role.name, partial(_closing, loop.run, session), results))
    _start_and_join(threads)
    world_session.close()
    for name, value in results.items():
        if isinstance(value, BaseException):
            raise InProcessError(f"the {name} thread failed: {value!r}") from value
    return InProcessResult(results["simhost"], {r.name: results[r.name] for r in roles})


def _start_and_join(threads: list[threading.Thread]) -> None:
    """Every thread started, then each waited for (InProcessError naming one that hangs)."""
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(JOIN_TIMEOUT_S)
        if thread.is_alive():
            raise InProcessError(f"the {thread.name} thread did not end within {JOIN_TIMEOUT_S} s")


def _closing(run: Callable[[], int], session: Any) -> int:
    """A robot's run, its session closed at its end (its liveliness token goes, as a process's
    does when it exits)."""
    try:
        return run()
    finally:
        session.close()
