"""`tandem offline`: leader and follower controllers in one process against cart-table plants.

Each tick k: both plants are measured; the leader runs Eq. 13 on its measurement; the follower
runs Eq. 22 on its own measurement and the leader's actual (measured) ZMP of the same tick;
both plants then move by the commanded jerks. No network: this is the control core alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.control.controller import LeaderSample
from common.control.formation import Pose2
from common.control.gains import ControllerKind, gains_for
from common.control.leader import LeaderController
from common.control.lipm import Array, rest_state
from common.control.metrics import (
    PairErrors,
    ZmpTrackingErrors,
    middle_of_single_supports,
    pair_errors,
    zmp_tracking_errors,
)
from common.control.preview import LoopMode, ReferenceTrack
from common.plant import LipmPlant
from common.scenario import Scenario
from follower.controller import FollowerController
from simhost.world import Timeline

IDENTITY_POSE = Pose2(0.0, 0.0, 0.0)


@dataclass(frozen=True)
class RobotTrace:
    """One robot's run, in its own frame: (n, 2) ZMP series, (n, 3, 2) CoM states."""

    reference_zmp_m: Array
    measured_zmp_m: Array
    com_state: Array
    jerk: Array


@dataclass(frozen=True)
class OfflineRun:
    """Both robots' traces plus the follower's CoM carried into the leader's frame."""

    kind: ControllerKind
    loop: LoopMode
    times_s: Array
    leader: RobotTrace
    follower: RobotTrace
    follower_com_world: Array
    steady_from_s: float
    supports: dict[str, list[str]]  # per robot, per sample: "double", "left" or "right"

    def _errors(self, role: str, trace: RobotTrace) -> ZmpTrackingErrors:
        return zmp_tracking_errors(
            self.times_s,
            trace.reference_zmp_m,
            trace.measured_zmp_m,
            self.steady_from_s,
            middle_of_single_supports(self.supports[role]),
        )

    def leader_errors(self) -> ZmpTrackingErrors:
        return self._errors("leader", self.leader)

    def follower_errors(self) -> ZmpTrackingErrors:
        return self._errors("follower", self.follower)

    def pair(self, scenario: Scenario) -> PairErrors:
        return pair_errors(self.leader.com_state, self.follower_com_world, scenario.formation)

    def metrics(self, scenario: Scenario) -> dict[str, object]:
        """M of the JSON output: {"leader": R, "follower": R, "pair": P}."""
        return {
            "leader": self.leader_errors().as_dict(),
            "follower": self.follower_errors().as_dict(),
            "pair": self.pair(scenario).as_dict(),
        }


def states_to_world(states: Array, pose: Pose2) -> Array:
    """(n, 3, 2) CoM states in a robot frame → the leader's frame."""
    world = np.empty_like(states)
    world[:, 0] = pose.to_world(states[:, 0])
    world[:, 1] = pose.vectors_to_world(states[:, 1])
    world[:, 2] = pose.vectors_to_world(states[:, 2])
    return world


@dataclass
class _Pair:
    """Both controllers and both cart-table bodies of one offline run."""

    leader: LeaderController
    follower: FollowerController
    leader_body: LipmPlant
    follower_body: LipmPlant


def _pair(scenario: Scenario, kind: ControllerKind, loop: LoopMode, plan: ReferenceTrack) -> _Pair:
    model = scenario.model
    n_preview = scenario.controller.preview_steps(model.ts_s)
    gains = gains_for(kind, model, scenario.controller.weights, n_preview)
    leader_start = rest_state(scenario.leader_gait.start_zmp_m)
    follower_start = rest_state(scenario.follower_gait.start_zmp_m)
    follower = FollowerController(
        model,
        gains,
        plan,
        scenario.follower_pose,
        scenario.formation,
        loop,
        follower_start,
        scenario.controller.deviation_filter_s,
    )
    return _Pair(
        LeaderController(model, gains, plan, loop, leader_start),
        follower,
        LipmPlant(model, IDENTITY_POSE, scenario.leader_body, scenario.world, leader_start, 0),
        LipmPlant(
            model,
            scenario.follower_pose,
            scenario.follower_body,
            scenario.world,
            follower_start,
            1,
        ),
    )


def _empty_trace(n: int) -> RobotTrace:
    return RobotTrace(np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 3, 2)), np.empty((n, 2)))


def run_offline(
    scenario: Scenario, kind: ControllerKind, loop: LoopMode | None = None
) -> OfflineRun:
    """Run the scenario with one controller kind; the loop mode defaults to the scenario's.

    The robots stand under their controllers from the task's start until the walk, as in the
    worlds (a robot is never switched on mid-task), so each run starts from its own
    controller's equilibrium. The reference holds the start ZMP; the stand is not recorded."""
    loop = loop or scenario.controller.loop
    ts = scenario.model.ts_s
    leader_gait, follower_gait = scenario.leader_gait, scenario.follower_gait
    n_pre = round(Timeline.of(scenario).walk_start_s / ts)
    times = np.arange(-n_pre, round(leader_gait.duration_s / ts) + 1) * ts
    plan = ReferenceTrack(leader_gait.zmp_reference(times), scenario.controller.preview_steps(ts))
    pair = _pair(scenario, kind, loop, plan)
    n = times.shape[0] - n_pre
    traces = {"leader": _empty_trace(n), "follower": _empty_trace(n)}
    for k in range(times.shape[0]):
        leader_measured = pair.leader_body.measure()
        follower_measured = pair.follower_body.measure()
        lead = pair.leader.step(k, leader_measured)
        sample = LeaderSample(k, leader_measured.zmp_m)
        follow = pair.follower.step(k, sample, follower_measured)
        pair.leader_body.apply(lead.jerk, times[k], times[k] + ts)
        pair.follower_body.apply(follow.jerk, times[k], times[k] + ts)
        if k < n_pre:
            continue
        for role, out, measured in (
            ("leader", lead, leader_measured),
            ("follower", follow, follower_measured),
        ):
            trace, i = traces[role], k - n_pre
            trace.reference_zmp_m[i] = out.reference_m
            trace.measured_zmp_m[i] = measured.zmp_m
            trace.com_state[i] = measured.com_state
            trace.jerk[i] = out.jerk
    follower_trace = traces["follower"]
    return OfflineRun(
        kind=kind,
        loop=loop,
        times_s=times[n_pre:],
        leader=traces["leader"],
        follower=follower_trace,
        follower_com_world=states_to_world(follower_trace.com_state, scenario.follower_pose),
        steady_from_s=leader_gait.walk_end_s + scenario.metrics.settle_s,
        supports={
            role: [gait.support_at(float(t)) for t in times[n_pre:]]
            for role, gait in (("leader", leader_gait), ("follower", follower_gait))
        },
    )


UNPLAYED = (  # what the cart-table run has no part for: (table, fields or None for all)
    ("world", ("friction", "stretcher_mass_kg", "stretcher_length_m", "camera_hz")),
    ("task", ("lift_height_m", "place_s", "release_s", "final_stand_s")),
    ("network", None),
    ("safety", None),
    ("stabiliser", None),
    ("estimator", None),
    ("feedforward", None),
    ("follower", None),
)


def unplayed(scenario: Scenario) -> list[str]:
    """The scenario's fields set away from their defaults that the offline run does not play:
    it is the control core alone (the paper's law, as with the stabiliser off) on cart-table
    plants, standing until the walk and walking; no floor contact, no stretcher, no network,
    nothing after the walk's own final stand."""
    return [field for table, fields in UNPLAYED for field in scenario.changed(table, fields)]


def offline_report(scenario: Scenario, loop: LoopMode | None = None) -> dict[str, object]:
    """The JSON document of `tandem offline --json` (`not_played`: what `unplayed` lists)."""
    report: dict[str, object] = {
        "scenario": scenario.name,
        "results": {
            kind.value: run_offline(scenario, kind, loop).metrics(scenario)
            for kind in (ControllerKind.BASELINE, ControllerKind.IMPROVED)
        },
    }
    missing = unplayed(scenario)
    if missing:
        report["not_played"] = missing
    return report
