"""The robot's hardware as its loop sees it: the world's samples in, joint targets out, and
whether the hardware is still there. A NAO's DCM offers this; so does a world playing it.

Two implementations: `LockstepHardware`, a world reached over a bus (Zenoh across hosts, or
the in-process bus of common/transport/local.py), and `DirectHardware`, a world object in the
same thread (tests of the loop, single-robot tools).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Protocol

import msgspec

from common.protocol.keys import RunKeys
from common.protocol.messages import CameraFrame, JointCommand, Sensors
from common.transport.session import Bus

WORLD_ROLE = "simhost"
DRAIN_GRACE_S = 0.2  # wall: after a deadline, what the network still holds is read first

log = logging.getLogger("tandem.robot")


class Hardware(Protocol):
    """Sensors in, joint targets out (lockstep: one sample per tick, one command per sample)."""

    refused: int  # samples refused as implausible

    @property
    def alive(self) -> bool:
        """False once the hardware is known to be gone (not merely slow)."""
        ...

    def read(self, after_tick: int, timeout_s: float, last_tick: int) -> Sensors | None:
        """The newest sample of a tick in (after_tick, last_tick], waiting up to timeout_s
        (wall); None when none came. A sample beyond `last_tick` (the run cannot reach it) is
        refused and counted."""
        ...

    def write(self, command: JointCommand) -> None: ...

    def frame(self, tick: int, timeout_s: float) -> CameraFrame | None:
        """The bottom camera's frame of `tick`, waiting up to timeout_s (wall); None when it
        did not come."""
        ...


class LockstepHardware:
    """A world's sensors, camera frames and commands on `<robot>/sensors`, `<robot>/camera`
    and `<robot>/cmd`; the world's liveliness token says whether it is there. Each sample
    read is the one to answer with the command the world waits for: the next after the last
    command written, or a later one when newer samples show the world moved on (it held this
    robot's command: a robot paused, starved of CPU). A pipelined world's (`command_lead` 1)
    is the sample before that command's tick, or, when that one was lost, the command's own
    tick's (its `command_lead` then 0)."""

    def __init__(
        self,
        bus: Bus,
        keys: RunKeys,
        robot: str,
    ) -> None:
        self.keys = keys
        self._sensors = bus.inbox(keys.sensors(robot), Sensors, maxsize=64)
        self._commands = bus.publisher(keys.cmd(robot))
        self._frames = bus.inbox(keys.camera(robot), CameraFrame, maxsize=4)
        self._alive = True
        self._waiting: list[Sensors] = []  # plausible samples not yet answered
        self._answered: int | None = None  # the tick of the last command written
        self.skipped = 0  # samples passed over for a newer one
        self.refused = 0  # samples of a tick the run cannot reach
        bus.on_liveliness(keys.alive(WORLD_ROLE), self._on_token)

    def _on_token(self, key: str, alive: bool) -> None:
        self._alive = alive

    @property
    def alive(self) -> bool:
        return self._alive

    def read(self, after_tick: int, timeout_s: float, last_tick: int) -> Sensors | None:
        self._keep(self._sensors.take_all(), last_tick)
        give_up = time.monotonic() + timeout_s
        try:
            while (sample := self._next(after_tick)) is None:
                self._keep([self._sensors.get(max(give_up - time.monotonic(), 0.0))], last_tick)
        except TimeoutError:
            return None
        return sample

    def _keep(self, samples: list[Sensors], last_tick: int) -> None:
        for sample in samples:
            if sample.tick > last_tick or sample.fsr_tick > sample.tick:
                self.refused += 1
            else:
                self._waiting.append(sample)

    def _next(self, after_tick: int) -> Sensors | None:
        """The sample to answer among those waiting, its `command_lead` the ticks to the
        command the world waits for (the newer samples stay); None: none yet."""
        waiting = sorted((s for s in self._waiting if s.tick > after_tick), key=lambda s: s.tick)
        self._waiting = waiting
        if not waiting:
            return None
        newest = waiting[-1]
        lead = newest.command_lead
        answered = lead - 1 if self._answered is None else self._answered
        wanted = max(answered + 1, newest.tick)  # the command tick the world waits for
        index = next((i for i, s in enumerate(waiting) if s.tick >= wanted - lead), None)
        if index is None or waiting[index].tick > wanted:
            return None
        sample = waiting[index]
        self.skipped += len({s.tick for s in waiting[:index]})
        self._waiting = waiting[index + 1 :]
        if wanted - sample.tick != sample.command_lead:
            if sample.command_lead:
                log.warning(
                    "the world's sample of tick %d was lost: tick %d answers its own",
                    wanted - lead,
                    wanted,
                )
            sample = msgspec.structs.replace(sample, command_lead=wanted - sample.tick)
        return sample

    def write(self, command: JointCommand) -> None:
        self._answered = command.tick
        self._commands.put(command)

    def frame(self, tick: int, timeout_s: float) -> CameraFrame | None:
        give_up = time.monotonic() + timeout_s
        while True:
            for frame in self._frames.take_all():
                if frame.tick == tick:
                    return frame
            remaining = give_up - time.monotonic()
            if remaining <= 0:
                return None
            try:
                frame = self._frames.get(remaining)
            except TimeoutError:
                return None
            if frame.tick == tick:
                return frame


class DirectHardware:
    """A world in the same thread: `read` asks it for a tick's sample, `write` hands it the
    command (both synchronous)."""

    def __init__(
        self, sample: Callable[[int], Sensors | None], command: Callable[[JointCommand], None]
    ) -> None:
        self._sample = sample
        self._command = command
        self.alive = True
        self.refused = 0

    def read(self, after_tick: int, timeout_s: float, last_tick: int) -> Sensors | None:
        sample = self._sample(after_tick + 1) if after_tick < last_tick else None
        if sample is None:
            self.alive = False
        return sample

    def write(self, command: JointCommand) -> None:
        self._command(command)

    def frame(self, tick: int, timeout_s: float) -> CameraFrame | None:
        """A world in the same thread sends no frames."""
        return None


def next_sample(
    hardware: Hardware, last_tick: int, timeout_s: float, final_tick: int, robot: str
) -> Sensors | None:
    """The world's next sample after `last_tick`; None when the world is gone (its token
    went, or nothing came within timeout_s wall: without a world there is nothing to stand
    on). Past the deadline what the network still holds is read before deciding (a robot
    paused past its deadline finds the world's samples waiting)."""
    give_up = time.monotonic() + timeout_s
    while True:
        if not hardware.alive:
            log.error("%s: the world (simhost) is gone", robot)
            return None
        remaining = give_up - time.monotonic()
        wait = min(0.1, remaining) if remaining > 0 else DRAIN_GRACE_S
        reading = hardware.read(last_tick, wait, final_tick)
        if reading is not None:
            return reading
        if remaining <= 0:
            log.error(
                "%s: no sensors from the world within %.1f s: is simhost running?",
                robot,
                timeout_s,
            )
            return None
