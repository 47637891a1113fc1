"""A robot's body control built complete for an agreed plan: the gains, the references the
plan implies, the role's controller with its options, the stabiliser and estimator settings.

The role (leader/ or follower/) says which controller it runs (`ControllerFactory`); what
both share is here. Nothing is patched after it is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from common.clock import Timebase
from common.control.controller import LawOptions, TickController
from common.control.gains import ControllerKind, PreviewGains, gains_for
from common.control.leader import LeaderController
from common.control.lipm import Array, rest_state
from common.control.preview import ReferenceTrack
from common.protocol.messages import PlanAction
from common.robot.body_control import BodyControl
from common.robot.com_plan import com_plan
from common.robot.motion import Motion
from common.robot.multibody import multibody_zmp_offset
from common.robot.stabiliser import StabiliserConfig
from common.robot.task import task_end_ns, walk_of
from common.scenario import Scenario


@dataclass(frozen=True)
class ControllerInputs:
    """What a role's controller is built from."""

    scenario: Scenario
    gains: PreviewGains
    leader_plan: ReferenceTrack  # the shared plan's ZMP reference (the leader's frame)
    initial_state: Array  # (3, 2) the robot standing at its start
    options: LawOptions
    physical: bool  # the stabiliser on: the body is a physical one (docs/scenarios.md)
    own_plan: ReferenceTrack | None = None  # a turning walk: the robot's own ZMP plan …
    leader_heading_rad: Array | None = None  # … and the leader's planned heading per tick
    leader_links_zmp: Array | None = None  # the follower: the links' ZMP of the leader's plan
    leader_standing: Array | None = None  # … and the ticks (bool) the leader's plan stands on
    first_tick: int = 0  # the run's tick that is the body's tick 0 (its rows' origin)


class ControllerFactory(Protocol):
    def __call__(self, inputs: ControllerInputs) -> TickController: ...


def own_walk_controller(inputs: ControllerInputs) -> TickController:
    """Eq. 13 on the robot's own ZMP reference: the leader's law, for any robot walking alone."""
    return LeaderController(
        inputs.scenario.model,
        inputs.gains,
        inputs.leader_plan,
        inputs.scenario.controller.loop,
        inputs.initial_state,
        inputs.options,
    )


def links_zmp(
    scenario: Scenario, motion: Motion, ticks: int, kind: ControllerKind, config: StabiliserConfig
) -> Array | None:
    """The links' own ZMP (ticks, 2) along a robot's planned walk, as its preview takes it off
    (the multibody feedforward's share and delay; None when it is off)."""
    if config.multibody_feedforward <= 0:
        return None
    plan = com_plan(scenario, motion, ticks, kind)
    return config.multibody_feedforward * multibody_zmp_offset(
        scenario.model, motion, plan, delay_s=config.multibody_feedforward_delay_s
    )


def build_body(
    scenario: Scenario,
    role: str,
    actions: list[PlanAction],
    kind: ControllerKind,
    physical: bool,
    make_controller: ControllerFactory,
    first_tick: int = 0,
) -> BodyControl:
    """The body control of one robot (`role`) for the agreed plan's actions, on a clock whose
    tick 0 is the run's `first_tick` (common/robot/segment.py: a body built mid-run)."""
    model = scenario.model
    time = Timebase(model.ts_s)
    epoch_ns = time.ns(first_tick)
    n_preview = scenario.controller.preview_steps(model.ts_s)
    gains = gains_for(kind, model, scenario.controller.weights, n_preview)
    ticks = np.arange(time.tick_at(task_end_ns(actions)) - first_tick + 1)
    leader_motion = Motion(walk_of(actions, "leader", scenario.leader_gait), epoch_ns)
    leader_motion.schedule(actions)
    leader_plan = ReferenceTrack(leader_motion.zmp_reference(ticks, model.ts_s), n_preview)
    own = Motion(walk_of(actions, role, scenario.gait_of(role)), epoch_ns)
    own.schedule(actions)
    start = own.gait.start_zmp_m
    config = StabiliserConfig.from_settings(scenario.settings) if physical else None
    options = LawOptions()
    leader_links = leader_standing = None
    if config is not None:
        share = (1.0, config.cumulative_error_y_share)
        standing_share = (1.0, config.standing_error_y_share)
        offset = links_zmp(scenario, own, len(ticks), kind, config)
        options = LawOptions(share, offset, standing_share)
        if role == "follower":
            leader_links = links_zmp(scenario, leader_motion, len(ticks), kind, config)
            leader_standing = np.array([leader_motion.walked(k * model.ts_s) for k in ticks])
    own_plan = heading = None
    if scenario.turns:
        own_plan = ReferenceTrack(own.zmp_reference(ticks, model.ts_s), n_preview)
        heading = leader_motion.headings(ticks, model.ts_s)
    controller = make_controller(
        ControllerInputs(
            scenario,
            gains,
            leader_plan,
            rest_state(start),
            options,
            physical,
            own_plan,
            heading,
            leader_links,
            leader_standing,
            first_tick,
        )
    )
    if config is None:
        return BodyControl(model, own, controller, start)
    return BodyControl(model, own, controller, start, config, config.observer_pole)
