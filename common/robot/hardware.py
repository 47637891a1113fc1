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
    and `<robot>/cmd`; the world's
    liveliness token says whether it is there. A robot late behind the world (paused, starved
    of CPU) takes the newest sample waiting and answers that tick: the world waits for no other."""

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
        self.skipped = 0  # samples passed over for a newer one
        self.refused = 0  # samples of a tick the run cannot reach
        bus.on_liveliness(keys.alive(WORLD_ROLE), self._on_token)

    def _on_token(self, key: str, alive: bool) -> None:
        self._alive = alive

    @property
    def alive(self) -> bool:
        return self._alive

    def read(self, after_tick: int, timeout_s: float, last_tick: int) -> Sensors | None:
        newest: Sensors | None = None
        for sample in self._sensors.take_all():
            if self._plausible(sample, last_tick) and sample.tick > after_tick:
                if newest is not None:
                    self.skipped += 1
                newest = sample
        if newest is not None:
            return newest
        give_up = time.monotonic() + timeout_s
        try:
            while True:
                sample = self._sensors.get(max(give_up - time.monotonic(), 0.0))
                if self._plausible(sample, last_tick) and sample.tick > after_tick:
                    return sample
        except TimeoutError:
            return None

    def _plausible(self, sample: Sensors, last_tick: int) -> bool:
        if sample.tick > last_tick or sample.fsr_tick > sample.tick:
            self.refused += 1
            return False
        return True

    def write(self, command: JointCommand) -> None:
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
