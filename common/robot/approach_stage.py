"""The approach inside a robot's run (`[approach]`): which body steps until the task's, the
head's targets, the camera frames the approach looks at, the follower's ready message and the
hand-over to the task's body control.

The consensus plan starts with the approach's actions (common/robot/task.py
approach_actions): at `approach` the robot starts to look and walk; the task's actions start
at `ready`, `[approach] budget_s` after the run's start (the world knows when the hands close
as the robots do). At `ready`'s tick the leader
(the follower a tick later, so that the first leader state its law takes is of the leader's
task body) hands over to a task body built from where it then stands (common/robot/segment.py); the
leader goes on only if it stands at its grasp pose and the follower has said it does
(ApproachReady on `<run>/follower/ready`), else both stop (StopKind.NOT_READY).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor

from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import ApproachReady, Sensors
from common.robot.approach import ApproachDriver, Phase
from common.robot.hardware import Hardware
from common.robot.safety import StopKind, StopReason
from common.robot.segment import Segment
from common.scenario import Scenario
from common.transport.session import Bus

log = logging.getLogger("tandem.approach")

FRAME_WAIT_S = 2.0  # wall: a frame the world renders just after the tick's sensors


class ApproachStage:
    """See the module docstring."""

    def __init__(
        self,
        scenario: Scenario,
        role: str,
        bus: Bus,
        keys: RunKeys,
        stamper: Stamper,
        hardware: Hardware,
        driver: ApproachDriver,
        build_task: Callable[[int], Segment],
        ready_tick: int,
    ) -> None:
        self.role, self.stamper, self.hardware, self.driver = role, stamper, hardware, driver
        self.build_task = build_task
        ts = scenario.model.ts_s
        # the plan's `ready`; the follower a tick later: its law's first leader state is the
        # leader's task body's
        self.handover_tick = ready_tick + (role == "follower")
        self.started = False  # the plan's `approach` has come: the robot looks and walks
        self.every = max(1, round(1.0 / (scenario.world.camera_hz * ts)))
        self.task: Future[Segment] | None = None  # built (a thread) once the approach is done
        self._builder = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"{role}-task")
        self.handed_over = False
        self._ready_out = bus.publisher(keys.ready("follower")) if role == "follower" else None
        self._ready_in = (
            bus.inbox(keys.ready("follower"), ApproachReady) if role == "leader" else None
        )
        self.peer_ready: ApproachReady | None = None

    @property
    def head(self) -> tuple[float, float]:
        return self.driver.head

    def start(self, k: int) -> None:
        """The plan's `approach`, due at tick k: the robot starts to look and walk."""
        self.started = True
        self.driver.start(k)

    def body(self) -> Segment:
        """The body control that steps this tick."""
        if self.handed_over and self.task is not None:
            return self.task.result()
        return self.driver.segment

    def tick(self, k: int, sensors: Sensors) -> StopReason | None:
        """Tick k's sample: look, walk, say ready, hand over; a reason to stop, or None."""
        if self.handed_over:
            self.driver.turn_head(k)
            return None
        if self._ready_in is not None:
            for message in self._ready_in.take_all():
                self.peer_ready = message
        driver = self.driver
        if k >= self.handover_tick:
            return self._hand_over(k)
        if not self.started:  # it stands until the plan's `approach`
            return None
        frame = None
        shot = sensors.tick  # the frame is taken with the sample (a pipelined one: k − 1)
        if driver.wants_frame(k) and shot % self.every == 0:
            frame = self.hardware.frame(shot, FRAME_WAIT_S)
            if frame is None:
                log.warning("%s: no camera frame of tick %d", self.role, shot)
        driver.tick(k, sensors, frame)
        if driver.stop_reason is not None:
            return driver.stop_reason
        if driver.phase is Phase.DONE and self.task is None:
            self.task = self._builder.submit(self.build_task, self.handover_tick)
            self._say_ready(k)
        return None

    def _say_ready(self, k: int) -> None:
        if self._ready_out is None:
            return
        residual = self.driver.residual
        assert residual is not None
        self._ready_out.put(
            ApproachReady(
                **self.stamper.header(),
                tick=k,
                residual_m=math.hypot(residual.x_m, residual.y_m),
                residual_rad=residual.theta_rad,
                walks=self.driver.walks,
            )
        )

    def _hand_over(self, k: int) -> StopReason | None:
        if self.task is None:
            return StopReason(
                StopKind.NOT_READY,
                f"the {self.role} is not at its grasp pose by the task's start "
                f"(tick {k}, the approach {self.driver.phase})",
            )
        if self._ready_in is not None and self.peer_ready is None:
            return StopReason(
                StopKind.NOT_READY,
                f"the follower has not said it stands at its grasp pose by tick {k}",
            )
        task = self.task.result()  # built by now, else waited for: the hand-over is the plan's
        task.carry_on_from(self.driver.segment)
        self.handed_over = True
        log.info("%s hands over to the task at tick %d", self.role, k)
        return None

    def close(self) -> None:
        """The builders' threads end."""
        self._builder.shutdown(wait=True)
        self.driver.close()
