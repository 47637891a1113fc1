"""Where a run's pair velocity and acceleration errors arise: split by the walk's phase, from
the bodies' true CoMs (what the paper's metrics are computed from, unfiltered) and from the
robots' own estimates (each robot's CoM observer, what its controller acts on).

A tick of the walk is in a *landing* when either robot's foot came down (its plan's single
support ended) less than `window_s` before; else in a *lift-off* when either robot's foot left
the floor (its single support began) less than `window_s` before; else in *single support*
when either robot stands on one foot; else in *double support*. Ticks before and after the
walk are *standing* (the grasp, lift, place and release included). The errors are the
metrics' own (follower − leader − Δ of Eq. 19, leader frame, from the task's start), only
split, never filtered.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from common.control.lipm import Array
from common.control.metrics import PairErrors, pair_errors, states_from_positions
from common.scenario import Scenario
from deploy.offline import states_to_world
from deploy.suite.thresholds import PAIR
from simhost.world import ROLES, Timeline

PHASES = ("landing", "lift-off", "single support", "double support", "standing")
LANDING_WINDOW_S = 0.1
SOURCES = ("true", "estimate")
QUANTITIES = ("velocity", "acceleration")
LIMITS = {  # the paper's bounds (x, y): deploy/suite/thresholds.py
    "velocity": np.array([PAIR[2].limit, PAIR[3].limit]),
    "acceleration": np.array([PAIR[4].limit, PAIR[5].limit]),
}


def phases(scenario: Scenario, ticks: Array, window_s: float = LANDING_WINDOW_S) -> Array:
    """(n,) each tick's phase (an index into PHASES), counted in whole ticks."""
    timeline = Timeline.of(scenario)
    k = np.rint(np.asarray(ticks)).astype(int) - timeline.tick(timeline.walk_start_s)
    ts = timeline.ts_s
    walking = (k >= 0) & (k < round(scenario.leader_gait.duration_s / ts))
    window = round(window_s / ts)
    single = np.zeros(len(k), dtype=bool)
    landing = np.zeros(len(k), dtype=bool)
    lift_off = np.zeros(len(k), dtype=bool)
    for role in ROLES:
        gait = scenario.gait_of(role)
        alone = np.array(
            [
                walk and gait.support_at(i * ts) != "double"
                for i, walk in zip(k, walking, strict=True)
            ]
        )
        single |= alone
        for changes, into in (
            (alone[:-1] & ~alone[1:], landing),
            (~alone[:-1] & alone[1:], lift_off),
        ):
            for first in k[np.flatnonzero(changes) + 1]:  # the first tick after the change
                into |= (k >= first) & (k < first + window)
    phase = np.select([~walking, landing, lift_off, single], [4, 0, 1, 2], default=3)
    return np.asarray(phase)


@dataclass(frozen=True)
class PhaseSplit:
    """Per source ("true", "estimate") and quantity ("velocity" m/s, "acceleration" m/s²): the
    max |pair error| per phase and axis (phases × 2, NaN: no tick), and how many ticks of each
    phase exceed the paper's bound on each axis; `ticks` per phase."""

    max: dict[tuple[str, str], Array]
    over: dict[tuple[str, str], Array]
    ticks: Array

    def landing_share_over(self, source: str, quantity: str) -> Array:
        """(2,) the share of the ticks over the bound that lie in landings (NaN: none over)."""
        over = self.over[(source, quantity)]
        total = over.sum(axis=0)
        return np.where(total > 0, over[0] / np.maximum(total, 1), np.nan)

    @property
    def landing_share(self) -> float:
        """The landings' share of the task's ticks."""
        return float(self.ticks[0] / max(self.ticks.sum(), 1))


def estimated_pair(trace: dict[str, Array], scenario: Scenario, ticks: Array) -> PairErrors:
    """The pair's errors from the robots' CoM estimates at `ticks` (each in its own frame,
    carried into the leader's)."""
    states = {}
    for role in ROLES:
        own = trace[f"{role}_com_estimate_state"]
        index = {int(t): i for i, t in enumerate(trace[f"{role}_tick"])}
        chosen = own[[index[int(t)] for t in ticks]]
        states[role] = (
            chosen if role == "leader" else states_to_world(chosen, scenario.follower_pose)
        )
    return pair_errors(states["leader"], states["follower"], scenario.formation)


def _split(errors: Array, phase: Array, limit: Array) -> tuple[Array, Array]:
    largest = np.full((len(PHASES), 2), np.nan)
    over = np.zeros((len(PHASES), 2), dtype=int)
    for i in range(len(PHASES)):
        chosen = np.abs(errors[phase == i])
        if len(chosen):
            largest[i] = chosen.max(axis=0)
            over[i] = (chosen > limit).sum(axis=0)
    return largest, over


def phase_split(trace_path: Path, scenario: Scenario) -> PhaseSplit:
    """The split of one run's world trace (simhost/observers.py Trace)."""
    loaded = np.load(trace_path)
    trace = {name: loaded[name] for name in loaded.files}
    timeline = Timeline.of(scenario)
    ts = timeline.ts_s
    leader, follower = trace["leader_com_world"], trace["follower_com_world"]
    n = min(len(leader), len(follower))
    true = pair_errors(
        states_from_positions(leader[:n], ts),
        states_from_positions(follower[:n], ts),
        scenario.formation,
    )
    start = min(timeline.tick(timeline.task_start_s), n - 1)
    ticks = np.arange(start, n).astype(float)
    common = np.intersect1d(ticks, np.intersect1d(trace["leader_tick"], trace["follower_tick"]))
    estimate = estimated_pair(trace, scenario, common)
    errors = {
        ("true", "velocity"): (true.velocity_mps[start:n], phases(scenario, ticks)),
        ("true", "acceleration"): (true.acceleration_mps2[start:n], phases(scenario, ticks)),
        ("estimate", "velocity"): (estimate.velocity_mps, phases(scenario, common)),
        ("estimate", "acceleration"): (estimate.acceleration_mps2, phases(scenario, common)),
    }
    largest, over = {}, {}
    for key, (values, phase) in errors.items():
        largest[key], over[key] = _split(values, phase, LIMITS[key[1]])
    phase = errors[("true", "velocity")][1]
    return PhaseSplit(
        largest, over, np.array([int((phase == i).sum()) for i in range(len(PHASES))])
    )
