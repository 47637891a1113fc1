"""A robot's body control for one part of its run, on that part's own clock and in its own
frame. The approach (common/robot/approach.py) walks one walk at a time, each planned from
where the robot then stands, so each walk gets a body control of its own, built from the
stance it starts in and stepped from the run's tick `first_tick` on as its own tick 0; the
task's body control, built for the agreed plan, is one too (first_tick 0, or the tick the
approach hands over at)."""

from __future__ import annotations

import math

import msgspec
import numpy as np

from common.clock import Timebase
from common.control.controller import LeaderSample
from common.control.formation import rotation_z
from common.control.gains import ControllerKind
from common.control.gait import Footstep, GaitPlan
from common.errors import ControlError
from common.protocol.codec import Header
from common.protocol.messages import RobotState, Sensors
from common.robot.assembly import build_body, own_walk_controller
from common.robot.body_control import BodyControl, TickResult
from common.robot.state_message import robot_state
from common.robot.task import task_actions
from common.scenario import Scenario
from common.scenario.schema import TaskSettings

LAW_ROLE = "leader"  # a robot walking alone runs the leader's law on its own walk (Eq. 13)
WALK_LEAD_S = 0.1  # a walk starts this long after its part does
WALK_FINAL_STAND_S = 1.0  # its plan's stand at the end (the body stands on after it)


class Segment:
    """A body control on its own clock: the run's tick k is its tick k − first_tick."""

    def __init__(self, body: BodyControl, first_tick: int) -> None:
        self.body = body
        self.first_tick = first_tick

    @property
    def ik_failure(self) -> str | None:
        return self.body.ik_failure

    @property
    def airborne_ticks(self) -> int:
        return self.body.airborne_ticks

    def own_seconds(self, k: int) -> float:
        return (k - self.first_tick) * self.body.model.ts_s

    def _own(self, sensors: Sensors) -> Sensors:
        if self.first_tick == 0:
            return sensors
        return msgspec.structs.replace(
            sensors,
            tick=sensors.tick - self.first_tick,
            fsr_tick=max(sensors.fsr_tick - self.first_tick, 0),
        )

    def step(self, k: int, sensors: Sensors, leader: LeaderSample | None) -> TickResult:
        """The body's tick for the run's tick k (the leader's sample of a run's tick, too)."""
        if leader is not None and self.first_tick:
            leader = LeaderSample(max(leader.tick - self.first_tick, 0), leader.zmp_m)
        result = self.body.step(k - self.first_tick, self._own(sensors), leader)
        result.zmp_tick += self.first_tick
        return result

    def stop(self, k: int) -> None:
        self.body.stop(k - self.first_tick)

    def standing(self, k: int) -> bool:
        """In its final stand (or never walking) at the run's tick k."""
        return self.body.motion.standing(self.own_seconds(k))

    @property
    def end_heading_rad(self) -> float:
        """The heading of the stance its walk ends in, in its own frame."""
        yaws = list(self.body.motion.gait.final_feet_yaw.values())
        return math.atan2(sum(math.sin(y) for y in yaws), sum(math.cos(y) for y in yaws))

    def carry_on_from(self, before: Segment) -> None:
        """Take over what the part before learnt (it ends where this one starts): its body's
        frame-free state (BodyControl.take_over) and the cumulative error of Eq. 13 (what the
        law has learnt of a persistent offset: the head's turn, a slope), turned into this
        part's frame."""
        self.body.take_over(before.body)
        turn = rotation_z(-before.end_heading_rad)
        self.body.controller.law.error_sum[:] = turn @ before.body.controller.law.error_sum
        gait = before.body.motion.gait
        end = np.mean(list(gait.final_feet_zmp.values()), axis=0)
        start = np.asarray(self.body.motion.gait.start_zmp_m, dtype=float)
        state = before.body.observer.state @ turn.T  # (3, 2): each derivative turned
        state[0] = (before.body.observer.state[0] - end) @ turn.T + start
        self.body.observer.state = state
        old, new = before.body.zmp_estimate, self.body.zmp_estimate
        if old is not None and new is not None and old.deviation is not None:
            new.deviation = turn @ old.deviation  # the soles' slow deviation (Eq. 13's p̂)

    def walked(self, k: int, settle_s: float) -> bool:
        """Its walk (if any) over, and `settle_s` of its final stand gone, by the run's tick k."""
        motion = self.body.motion
        if motion.walk_start_s is None:
            return True
        return motion.gait_time(self.own_seconds(k)) >= motion.gait.walk_end_s + settle_s

    def state_message(
        self, k: int, header: Header, result: TickResult, stopping: bool, done: bool
    ) -> RobotState:
        """This tick's RobotState (common/robot/state_message.py), of the run's tick k."""
        body = self.body
        own = k - self.first_tick
        support = body.motion.support(own * body.model.ts_s)
        state = robot_state(own, header, result, body.observer.state, support, stopping, done)
        if self.first_tick == 0:
            return state
        return msgspec.structs.replace(state, tick=k, zmp_tick=result.zmp_tick)


def walk_segment(
    scenario: Scenario,
    role: str,
    first_tick: int,
    steps: list[Footstep],
    kind: ControllerKind,
    physical: bool,
) -> Segment:
    """A part that stands at its start (its frame: the robot's gait's start ZMP between the
    feet, facing +x), walks `steps` by Eq. 13 on its own ZMP reference, then stands."""
    own = scenario.gait_of(role)
    if not np.allclose(own.start_zmp_m, scenario.leader_gait.start_zmp_m, rtol=0.0, atol=1e-12):
        raise ControlError(
            f"the {role}'s walk starts at {own.start_zmp_m}, the leader's at "
            f"{scenario.leader_gait.start_zmp_m}: an approach walk needs both at one place"
        )
    gait = GaitPlan(own.start_zmp_m, steps, own.timing, own.stance_width_m, own.zmp_inset_m)
    timing = TaskSettings(
        lead_s=0.0, settle_s=WALK_LEAD_S, carry=False, final_stand_s=WALK_FINAL_STAND_S
    )
    start_ns = Timebase(scenario.model.ts_s).ns(first_tick)
    actions = task_actions(start_ns, timing, gait, 0.0, {LAW_ROLE: gait})
    body = build_body(scenario, LAW_ROLE, actions, kind, physical, own_walk_controller, first_tick)
    return Segment(body, first_tick)
