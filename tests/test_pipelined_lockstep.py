"""The pipelined lockstep (simhost/lockstep.py): each tick's command answers the previous
tick's sensors, and the robot's hardware link (common/robot/hardware.py) picks the sample whose
answer the world waits for."""

from __future__ import annotations

import threading
import time
from typing import Any

import pytest

from common.protocol.keys import RunKeys
from common.protocol.messages import JointCommand, RobotState, Sensors
from common.robot.hardware import LockstepHardware
from common.robot.nao import JOINT_ORDER, Side
from common.robot.stabiliser import Stabiliser, StabiliserConfig
from common.scenario import Scenario
from common.transport.local import LocalBus
from common.transport.session import Publisher
from simhost.lipm_world import LipmWorld
from simhost.lockstep import LockstepLoop, LockstepOptions

RUN = "pipe"
LAST_TICK = 10_000
Link = tuple[LockstepHardware, Publisher]


def _sample(tick: int, lead: int) -> Sensors:
    return Sensors(
        sender="simhost", seq=tick, sent_ns=0, tick=tick, joint_angles=[0.0] * len(JOINT_ORDER),
        fsr_left=(0.0,) * 4, fsr_right=(0.0,) * 4, gyro=(0.0, 0.0, 0.0),
        accelerometer=(0.0, 0.0, 9.81), torso_angle=(0.0, 0.0), fsr_tick=tick, command_lead=lead,
    )  # fmt: skip


def _command(tick: int) -> JointCommand:
    return JointCommand(sender="leader", seq=tick, sent_ns=0, tick=tick, positions=[0.0] * 22)


@pytest.fixture
def link() -> Link:
    """The leader's hardware link and a world-side publisher of its sensors."""
    bus = LocalBus()
    keys = RunKeys(RUN)
    hardware = LockstepHardware(bus.session(), keys, "leader")
    return hardware, bus.session().publisher(keys.sensors("leader"))


def _answer(hardware: LockstepHardware, after: int) -> Sensors:
    sample = hardware.read(after, 0.5, LAST_TICK)
    assert sample is not None
    hardware.write(_command(sample.tick + sample.command_lead))
    return sample


def test_a_strict_world_is_answered_with_its_newest_sample(
    link: tuple[LockstepHardware, Publisher],
) -> None:
    hardware, sensors = link
    for tick in (0, 1, 2):
        sensors.put(_sample(tick, 0))
    sample = _answer(hardware, -1)
    assert (sample.tick, sample.command_lead, hardware.skipped) == (2, 0, 2)


def test_a_pipelined_sample_answers_the_next_tick_and_newer_ones_wait(
    link: tuple[LockstepHardware, Publisher],
) -> None:
    """Ticks 0 and 1 here before the first read: 0 answers tick 1 (the world waits for it),
    then 1 answers tick 2; nothing is skipped."""
    hardware, sensors = link
    sensors.put(_sample(0, 1))
    sensors.put(_sample(1, 1))
    first = _answer(hardware, -1)
    second = _answer(hardware, first.tick)
    assert [(s.tick, s.command_lead) for s in (first, second)] == [(0, 1), (1, 1)]
    assert hardware.skipped == 0
    assert hardware.read(second.tick, 0.05, LAST_TICK) is None  # tick 2 not sent yet


def test_a_lost_pipelined_sample_is_answered_by_the_commands_own(
    link: tuple[LockstepHardware, Publisher],
) -> None:
    """Tick 0 answered (command 1); tick 1 lost; tick 2 came: the world waits for command 2,
    which tick 2's own sample answers (command_lead 0)."""
    hardware, sensors = link
    sensors.put(_sample(0, 1))
    _answer(hardware, -1)
    sensors.put(_sample(2, 1))
    sample = _answer(hardware, 0)
    assert (sample.tick, sample.command_lead) == (2, 0)


def test_a_world_that_moved_on_is_answered_at_its_tick(
    link: tuple[LockstepHardware, Publisher],
) -> None:
    """Command 1 written, then ticks 1–5 came (the world held this robot's command): it waits
    for command 5, which tick 4 answers; ticks 1–3 are skipped."""
    hardware, sensors = link
    sensors.put(_sample(0, 1))
    _answer(hardware, -1)
    for tick in range(1, 6):
        sensors.put(_sample(tick, 1))
    sample = _answer(hardware, 0)
    assert (sample.tick, sample.command_lead, hardware.skipped) == (4, 1, 3)


def _robot(
    bus: LocalBus,
    role: str,
    joints: list[float],
    done: threading.Event,
    finish_at: int | None = None,
    state_delay_s: float = 0.0,
    mute_at: int | None = None,
) -> None:
    """A robot that answers each sample at once, its head's yaw saying which tick it answers
    (1 mrad a tick), its state after its command (`state_delay_s` later); at `finish_at` its
    state says it finished, and it leaves; at `mute_at` it leaves before its state."""
    session = bus.session()
    hardware = LockstepHardware(session, RunKeys(RUN), role)
    states = session.publisher(RunKeys(RUN).state(role))
    after = -1
    while not done.is_set():
        sample = hardware.read(after, 0.1, LAST_TICK)
        if sample is None:
            continue
        after = sample.tick
        tick = sample.tick + sample.command_lead
        hardware.write(
            JointCommand(
                sender=role, seq=tick, sent_ns=0, tick=tick, positions=joints,
                head=(sample.tick * 1e-3, 0.0),
            )
        )  # fmt: skip
        if tick == mute_at:  # a robot stuck between its command and its state
            return
        time.sleep(state_delay_s)
        states.put(_state(role, tick, finished=tick == finish_at))
        if tick == finish_at:
            return


def _run_with_robots(
    world: LipmWorld, bus: LocalBus, options: LockstepOptions, **kwargs: dict[str, Any]
) -> dict[str, Any]:
    """The world's lockstep run with a fake robot (_robot) per role, each given its own
    keyword arguments (`kwargs[role]`); the world's metrics."""
    loop = LockstepLoop(world, bus.session(), options, [])
    done = threading.Event()
    robots = [
        threading.Thread(
            target=_robot,
            args=(bus, role, list(world.bodies[role].joints), done),
            kwargs=kwargs.get(role, {}),
        )
        for role in ("leader", "follower")
    ]
    for robot in robots:
        robot.start()
    try:
        return loop.run()
    finally:
        done.set()
        for robot in robots:
            robot.join(5)


def test_each_pipelined_tick_steps_on_the_previous_ticks_answer(paper: Scenario) -> None:
    """The LIPM world in a pipelined lockstep, two robots answering at once: tick 0 steps on
    the initial targets, each tick k ≥ 1 on the command answering the sensors of k − 1; no
    tick is held or missed."""
    world = LipmWorld(paper, drawn=False)
    applied: list[tuple[str, int, int]] = []  # (robot, world tick, tick answered)
    apply = world.apply
    ticks = {"tick": 0}  # the ticks stepped so far: the tick a command is applied at

    def recording(role: str, positions: list[float], head: tuple[float, float]) -> None:
        applied.append((role, ticks["tick"], round(head[0] * 1e3)))
        apply(role, positions, head)

    world.apply = recording  # type: ignore[method-assign]
    tick_of = world.advance

    def advancing() -> None:
        ticks["tick"] += 1
        tick_of()

    world.advance = advancing  # type: ignore[method-assign]
    metrics = _run_with_robots(
        world, LocalBus(), LockstepOptions(RUN, max_sim_s=0.2, pipelined=True)
    )
    for role in ("leader", "follower"):
        mine = [(k, answered) for r, k, answered in applied if r == role]
        assert mine == [(k, k - 1) for k in range(1, 20)]
        assert metrics["robots"][role]["missed_ticks"] == 0
        assert metrics["robots"][role]["late_commands"] == 0


def test_the_force_loops_gain_halves_for_a_sample_a_tick_old() -> None:
    """Foot force difference control in double support: one tick's Δz from a sample a tick
    old is half that from a fresh one (the same forces, the same desired split; 1e-15)."""
    config = StabiliserConfig(force_gain_m_per_ns=1e-3, force_leak_s=1e9)
    forces = {Side.LEFT: (30.0,) * 4, Side.RIGHT: (10.0,) * 4}
    feet = {Side.LEFT: (0.0, 0.05), Side.RIGHT: (0.0, -0.05)}
    rise = []
    for lag in (0, 1):
        stabiliser = Stabiliser(config, 0.01)
        corrections = stabiliser.step(
            (0.0, 0.0), (0.0, 0.0), "double", feet, feet, forces, lag_ticks=lag
        )
        rise.append(corrections.sole_z_m[Side.LEFT])
    assert rise[0] != 0.0
    assert rise[1] == pytest.approx(rise[0] / 2, abs=1e-15)


@pytest.mark.parametrize("command", ["demo", "simhost"])
def test_the_lipm_world_refuses_the_pipelined_lockstep(
    command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--pipelined --world lipm`: status 2 and one line saying why, before anything starts."""
    from deploy.cli import main

    argv = [command, "--world", "lipm", "--pipelined"]
    if command == "simhost":
        argv[1:1] = ["scenarios/paper.toml", "--run", "r", "--listen", "tcp/127.0.0.1:0"]
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    assert "--pipelined needs --world mujoco" in capsys.readouterr().err


def _state(role: str, tick: int, finished: bool = False) -> RobotState:
    return RobotState(
        sender=role, seq=tick + 1, sent_ns=0, tick=tick, com_x=(0.0, 0.0, 0.0),
        com_y=(0.0, 0.0, 0.0), zmp_measured=(0.0, 0.0), zmp_reference=(0.0, 0.0),
        support="double", zmp_tick=tick, finished=finished,
    )  # fmt: skip


def test_a_robots_finish_counts_from_the_tick_its_state_is_of() -> None:
    """A pipelined robot's finished state of tick 10 may come while the world is about to step
    tick 10: the world steps it (the robot finished by tick 10, not by 9)."""
    from simhost.lockstep import _RobotLink

    link = _RobotLink(LocalBus().session(), RunKeys(RUN), "leader")
    link.record(_state("leader", 10, finished=True), now_tick=10, window=5)
    assert not link.finished(9)
    assert link.finished(10) and link.finished()


@pytest.mark.parametrize("pipelined", [False, True])
def test_a_late_state_does_not_move_the_runs_end(paper: Scenario, pipelined: bool) -> None:
    """Both robots finish at tick 12; their states come 0.2 s after their commands (a loaded
    machine): the world still ends after stepping tick 12, as it does when they come at once."""
    ticks = []
    for delay_s in (0.0, 0.2):
        options = LockstepOptions(RUN, max_sim_s=1.0, pipelined=pipelined)
        robot = {"finish_at": 12, "state_delay_s": delay_s}
        metrics = _run_with_robots(
            LipmWorld(paper, drawn=False), LocalBus(), options, leader=robot, follower=robot
        )
        ticks.append(metrics["ticks"])
    assert ticks[0] == ticks[1] == 13


def test_a_robot_silent_after_its_command_is_held_like_one_that_missed_it(
    paper: Scenario,
) -> None:
    """The leader sends its command of tick 8 but never its state: the world waits for that
    state as for a command (0.3 s here), then holds the leader's commands without waiting for
    them again, and steps on with the follower to the run's end."""
    options = LockstepOptions(RUN, max_sim_s=0.3, command_timeout_s=0.3)
    world = LipmWorld(paper, drawn=False)
    metrics = _run_with_robots(world, LocalBus(), options, leader={"mute_at": 8})
    assert metrics["ticks"] == 30
    leader, follower = metrics["robots"]["leader"], metrics["robots"]["follower"]
    assert not leader["responsive"] and leader["last_command_tick"] == 8
    assert leader["missed_ticks"] == 0  # the state's wait ended it, no command's wait after
    assert follower["responsive"] and follower["last_command_tick"] == 29
