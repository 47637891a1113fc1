"""A robot's planned CoM over the task: its own walk's ZMP reference previewed open loop on
the cart-table (Eq. 13 on the model alone, a dry run). The multibody feedforward is planned
along it, and a turning pair's formation at each tick is the two plans' difference."""

from __future__ import annotations

import numpy as np

from common.clock import Timebase
from common.control.gains import ControllerKind, gains_for
from common.control.leader import LeaderController
from common.control.lipm import Array, rest_state
from common.control.preview import LoopMode, ReferenceTrack
from common.protocol.messages import PlanAction
from common.robot.motion import Motion
from common.robot.multibody import planned_com
from common.robot.task import task_end_ns, walk_of
from common.scenario import Scenario


def com_plan(
    scenario: Scenario,
    motion: Motion,
    ticks: int,
    kind: ControllerKind = ControllerKind.IMPROVED,
) -> Array:
    """(ticks, 2) the CoM a robot's own plan (`motion`, scheduled) puts it at, its frame."""
    model = scenario.model
    n_preview = scenario.controller.preview_steps(model.ts_s)
    gains = gains_for(kind, model, scenario.controller.weights, n_preview)
    track = ReferenceTrack(motion.zmp_reference(np.arange(ticks), model.ts_s), n_preview)
    dry = LeaderController(model, gains, track, LoopMode.OPEN, rest_state(motion.gait.start_zmp_m))
    return planned_com(dry, ticks)


def planned_formation(scenario: Scenario, actions: list[PlanAction]) -> Array:
    """(n, 2) the follower's planned CoM less the leader's, in the leader's frame, at every
    tick of the task: what the pair keeps between them when it turns (a constant Δ when it
    walks straight)."""
    time = Timebase(scenario.model.ts_s)
    epoch_ns = time.epoch_ns
    ticks = time.tick_at(task_end_ns(actions)) + 1
    plans = {}
    for role in ("leader", "follower"):
        motion = Motion(walk_of(actions, role, scenario.gait_of(role)), epoch_ns)
        motion.schedule(actions)
        plans[role] = com_plan(scenario, motion, int(ticks))
    follower = scenario.follower_pose.to_world(plans["follower"])
    return np.asarray(follower - plans["leader"])
