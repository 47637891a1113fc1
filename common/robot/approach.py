"""A robot's approach to its grasp pose (section 4, Figs. 8-10; docs/perception.md, The
approach): standing where it was put, it looks for its two handles with its bottom camera
(the head turned to three yaws: the nearest pair in the three frames is its own, the far one
the peer's), ranges them by its own kinematics
(common/perception/ranging.py) into its grasp pose (common/perception/grasp_goal.py), walks
there (walk_to, NAO's step limits), looks again with the head on each handle where that pose
puts it, and walks the residual when it is off by more than the tolerances (up to
`[approach] corrections` times). No pair of handles in any of a look's frames is a stop
(StopKind.NOT_SEEN), never a search without end.

The loop (common/robot/loop.py) gives the driver each tick's sample and, on the ticks it asks
for one, that tick's camera frame; the driver answers with the body to step (a Segment: one
per walk) and the head's targets.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import math
from concurrent.futures import Future, ThreadPoolExecutor, wait
from typing import cast

import numpy as np

from common.control.footstep_planner import walk_to
from common.control.formation import Pose2
from common.control.gains import ControllerKind
from common.control.lipm import Array
from common.errors import ControlError
from common.perception.colour import ColourDetector
from common.perception.detection import Detector
from common.perception.grasp_goal import grasp_goal
from common.perception.ranging import StretcherTarget, View, stretcher_target
from common.perception.viewpoint import gaze_angles, optical_in_stance, torso_in_stance
from common.protocol.messages import CameraFrame, Sensors
from common.robot.camera import bottom_camera_intrinsics
from common.robot.grasp_geometry import grasp_geometry
from common.robot.nao import HEAD_JOINTS, HEAD_LIMITS
from common.robot.safety import StopKind, StopReason
from common.robot.segment import Segment, walk_segment
from common.scenario import Scenario
from common.scenario.goal_walk import stance_limits

log = logging.getLogger("tandem.approach")

SEARCH_YAWS_RAD = (0.0, 0.55, -0.55)  # the head's yaws of a search, in turn
BUILD_S = 1.0  # a walk starts this long after it is planned, or once its body is built
BUILD_WAIT_S = 1.5  # wall: that tick's wait for a body still building ([safety] command: 2 s)
HEAD_RATE_RADPS = 0.5  # the head turns no faster
HEAD_SETTLE_S = 0.5  # after the head has come to its gaze, this long before a frame counts
STAND_SETTLE_S = 0.5  # after a walk's last step, this long before a look


class Phase(enum.StrEnum):
    SEARCHING = "searching"
    PLANNED = "planned"  # a walk's body being built (a thread), the robot standing
    WALKING = "walking"
    CHECKING = "checking"
    DONE = "done"
    FAILED = "failed"


class ApproachDriver:
    """One robot's approach (see the module docstring)."""

    def __init__(
        self,
        scenario: Scenario,
        role: str,
        first: Segment,
        kind: ControllerKind,
        physical: bool,
        detector: Detector | None = None,
    ) -> None:
        self.scenario, self.role, self.kind, self.physical = scenario, role, kind, physical
        self.settings = scenario.approach
        self.detector = detector or ColourDetector()
        self.geometry = grasp_geometry(scenario, role)
        self.ts_s = scenario.model.ts_s
        self.segment = first
        self.phase = Phase.SEARCHING
        self.gazes: list[tuple[float, float]] = self._search_gazes()
        self.views: list[View] = []
        self.aimed_tick = 0
        self._head: tuple[float, float] = (0.0, 0.0)
        self._target = self.gazes[0]
        self.walks = 0
        self.residual: Pose2 | None = None  # the last look's grasp pose in the stance frame
        self.stop_reason: StopReason | None = None
        self._builder = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"{role}-walk")
        self._next: tuple[int, Future[Segment]] | None = None  # the walk's start, its body
        gait = scenario.settings.gait
        self.limits = dataclasses.replace(
            stance_limits(gait), max_separation_m=gait.max_separation_m
        )

    @property
    def head(self) -> tuple[float, float]:
        """The head's targets this tick: on their way to the current gaze at HEAD_RATE_RADPS
        (a quick swing of the head rocks the standing robot), held while walking, back to
        rest once the approach is over."""
        return self._head

    def turn_head(self, k: int) -> None:
        """The head's targets one tick on (called every tick, the task's too)."""
        if self.phase in (Phase.SEARCHING, Phase.CHECKING) and self.gazes:
            self._target = self.gazes[0]
        elif self.phase in (Phase.DONE, Phase.FAILED):
            self._target = (0.0, 0.0)
        step = HEAD_RATE_RADPS * self.ts_s
        moved = tuple(
            now + min(max(goal - now, -step), step)
            for now, goal in zip(self._head, self._target, strict=True)
        )
        self._head = (moved[0], moved[1])
        if self._head != self._target:
            self.aimed_tick = k  # still turning: the settling counts from its arrival

    def start(self, k: int) -> None:
        """The approach begins at tick k (the plan's `approach`): the head sets off to its
        first gaze now, and frames count from its arrival."""
        self.aimed_tick = k

    @property
    def active(self) -> bool:
        return self.phase not in (Phase.DONE, Phase.FAILED)

    def wants_frame(self, k: int) -> bool:
        """Whether tick k's camera frame is to be looked at (the head still, standing)."""
        if self.phase not in (Phase.SEARCHING, Phase.CHECKING):
            return False
        return (k - self.aimed_tick) * self.ts_s >= HEAD_SETTLE_S

    def tick(self, k: int, sensors: Sensors, frame: CameraFrame | None) -> None:
        """Tick k's sample and, when it was asked for, its camera frame."""
        self.turn_head(k)
        if self.phase is Phase.PLANNED:
            self._start_walk(k)
            return
        if self.phase is Phase.WALKING:
            if self.segment.walked(k, STAND_SETTLE_S):
                self._check(k, torso_in_stance(sensors.joint_angles))
            return
        if frame is not None and self.active:
            self._look(k, sensors, frame)

    # --- looking ------------------------------------------------------------------------
    def _search_gazes(self) -> list[tuple[float, float]]:
        pitch = math.radians(self.settings.look_pitch_deg)
        return [(yaw, pitch) for yaw in SEARCH_YAWS_RAD]

    def _aim(self, k: int, gazes: list[tuple[float, float]]) -> None:
        self.gazes, self.views, self.aimed_tick = gazes, [], k

    def _look(self, k: int, sensors: Sensors, frame: CameraFrame) -> None:
        pixels = np.frombuffer(frame.pixels, np.uint8).reshape(frame.height, frame.width, 3)
        image = cast(Array, pixels)  # uint8 RGB, as detectors take it
        torso = torso_in_stance(sensors.joint_angles)
        yaw, pitch = (  # an encoder may read its servo a hair past the stop
            min(max(angle, HEAD_LIMITS[joint][0]), HEAD_LIMITS[joint][1])
            for joint, angle in zip(HEAD_JOINTS, sensors.head_angles, strict=True)
        )
        optical = optical_in_stance(torso, yaw, pitch)
        intrinsics = bottom_camera_intrinsics(frame.width, frame.height)
        self.views.append(View(self.detector.detect(image), intrinsics, optical))
        self.gazes, self.aimed_tick = self.gazes[1:], k
        if self.gazes:  # every frame of a look first: the nearest pair in them is its own
            return
        g = self.geometry
        target = stretcher_target(self.views, g.height_m, g.spacing_m)
        if target is not None:
            self._seen(k, target)
        else:
            if self.phase is Phase.CHECKING:  # not where it should be: search again
                self.phase = Phase.SEARCHING
                self._aim(k, self._search_gazes())
                return
            self._fail(k, StopKind.NOT_SEEN, "no stretcher in its camera's frames (3 yaws)")

    def _seen(self, k: int, target: StretcherTarget) -> None:
        goal = grasp_goal(target, self.geometry)
        self.residual = goal
        a = self.settings
        near = math.hypot(goal.x_m, goal.y_m) <= a.tolerance_m
        if self.walks > 0 and near and abs(goal.theta_rad) <= math.radians(a.tolerance_deg):
            self.phase = Phase.DONE
            log.info("%s at its grasp pose (%s) after %d walks", self.role, _said(goal), self.walks)
            return
        if self.walks > a.corrections:
            self.phase = Phase.DONE
            log.warning("%s: no corrections left, %s from its grasp pose", self.role, _said(goal))
            return
        self._walk(k, goal)

    def _walk(self, k: int, goal: Pose2) -> None:
        """Plan and build the walk to `goal` in a thread (the planner takes up to seconds)."""
        self.walks += 1
        self._next = (k + round(BUILD_S / self.ts_s), self._builder.submit(self._walk_body, goal))
        self.phase = Phase.PLANNED

    def _walk_body(self, goal: Pose2) -> Segment:
        """The body of the walk to `goal` (from where the robot stands), on its own clock."""
        gait = self.scenario.gait_of(self.role)
        start = np.asarray(gait.start_zmp_m, dtype=float)
        steps = walk_to(
            float(start[0] + goal.x_m),
            float(start[1] + goal.y_m),
            goal.theta_rad,
            stance_width_m=gait.stance_width_m,
            zmp_inset_m=gait.zmp_inset_m,
            start_zmp_m=start,
            limits=self.limits,
        )
        log.info("%s: walk %d to %s, %d steps", self.role, self.walks, _said(goal), len(steps))
        return walk_segment(self.scenario, self.role, 0, steps, self.kind, self.physical)

    def _start_walk(self, k: int) -> None:
        """The planned walk starts BUILD_S after it was planned, taking over from the one
        standing: that tick waits up to BUILD_WAIT_S (wall) for a body still being built, so
        that the start is the same in every run (a tick's wait stays within the peer's and
        the world's patience); on a machine slower than that, at the first tick after it is
        built."""
        assert self._next is not None
        earliest, build = self._next
        if k < earliest:
            return
        if k == earliest:
            wait([build], timeout=BUILD_WAIT_S)  # a build that failed is told below
        if not build.done():
            return
        self._next = None
        try:
            segment = build.result()
        except ControlError as exc:
            self._fail(k, StopKind.NOT_READY, f"no walk to its grasp pose: {exc}")
            return
        segment.first_tick = k
        segment.carry_on_from(self.segment)
        self.segment, self.phase = segment, Phase.WALKING

    def _check(self, k: int, torso: np.ndarray) -> None:
        """After a walk: the head on each handle where the grasp pose puts them."""
        self.phase = Phase.CHECKING
        handles = [np.asarray(xyz) for xyz in self.geometry.handles_m()]
        self._aim(k, [gaze_angles(xyz, torso) for xyz in handles])

    def close(self) -> None:
        """The builder's thread ends (a build under way is waited for)."""
        self._builder.shutdown(wait=True)

    def _fail(self, k: int, kind: StopKind, text: str) -> None:
        self.phase = Phase.FAILED
        self.stop_reason = StopReason(kind, f"{self.role} at tick {k}: {text}")


def _said(goal: Pose2) -> str:
    return f"({1e3 * goal.x_m:.1f}, {1e3 * goal.y_m:.1f}) mm, {math.degrees(goal.theta_rad):.2f}°"
