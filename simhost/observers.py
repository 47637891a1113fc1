"""What simhost keeps of a run, each fed one snapshot a tick (simhost/world.py) and the robots'
states: the paper's metrics, the per-tick trace, live progress (and the Rerun recording:
simhost/recording.py).

Per tick an observer only appends to preallocated arrays (the books are kept while the robots
compute); everything derived — errors, margins, hulls — is computed once at the end.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from common.control.formation import FormationMatrix
from common.control.lipm import Array
from common.control.metrics import (
    PairErrors,
    middle_of_single_supports,
    pair_errors,
    states_from_positions,
    zmp_tracking_errors,
)
from common.events import Progress, emit
from common.protocol.messages import RobotState
from common.robot.nao import JOINT_ORDER
from simhost.world import ROLES, TickSnapshot, Timeline

if TYPE_CHECKING:
    from simhost.physics.track import PhysicsTrack

States = dict[str, dict[int, RobotState]]  # role → tick → its first state of that tick
PROGRESS_S = 0.5  # sim: how often a `progress` event reports the run so far


class Observer(Protocol):
    def on_tick(self, snapshot: TickSnapshot, states: States) -> None:
        """Tick `snapshot.tick` has been stepped (states: what the robots said so far)."""
        ...

    def finish(self, states: States) -> dict[str, Any]:
        """The run is over: what this observer adds to the run's metrics."""
        ...


class Series:
    """Per-tick rows of a fixed shape, grown in blocks."""

    def __init__(self, shape: tuple[int, ...], block: int = 2048) -> None:
        self._data = np.full((block, *shape), np.nan)
        self.count = 0

    def append(self, row: Any) -> None:
        if self.count == len(self._data):
            self._data = np.concatenate([self._data, np.full_like(self._data, np.nan)])
        self._data[self.count] = row
        self.count += 1

    @property
    def values(self) -> Array:
        return self._data[: self.count]


class BodiesTrack:
    """The robots' true CoM in the world and the joint targets their bodies took, tick by tick
    (the pair's metrics and the progress read the CoM; the targets let a run be compared
    command for command, and a MuJoCo run be replayed: simhost/physics/replay.py)."""

    def __init__(self, formation: FormationMatrix, planned: Array | None = None) -> None:
        self.formation = formation
        self.planned = planned  # (n, 2) a turning pair's formation tick by tick (com_plan.py)
        self.com = {role: Series((2,)) for role in ROLES}
        self.targets = {role: Series((len(JOINT_ORDER),)) for role in ROLES}

    def formation_at(self, n: int) -> Array:
        """(n, 2) or (2,): what should lie between the bodies' CoMs over the first n ticks."""
        if self.planned is None:
            return self.formation.position_offset_m
        index = np.minimum(np.arange(n), len(self.planned) - 1)
        return self.planned[index]

    def planned_states(self, n: int, ts_s: float) -> Array | None:
        """(n, 3, 2) the planned formation's states (None: the constant Δ of Eq. 19)."""
        if self.planned is None:
            return None
        return states_from_positions(np.asarray(self.formation_at(n)), ts_s)

    def on_tick(self, snapshot: TickSnapshot, states: States) -> None:
        for role, robot in snapshot.robots.items():
            self.com[role].append(robot.com_m)
            if robot.joint_targets is not None:
                self.targets[role].append(robot.joint_targets)

    def displacement_error(self) -> Array:
        """(n, 2): follower − leader − Δ of the bodies' true CoM, tick by tick."""
        leader, follower = self.com["leader"].values, self.com["follower"].values
        n = min(len(leader), len(follower))
        return np.asarray(follower[:n] - leader[:n] - self.formation_at(n))

    def finish(self, states: States) -> dict[str, Any]:
        return {}


class PaperMetrics:
    """The paper's metrics: the pair's CoM errors from the bodies' truth (Figs. 29–31), each
    robot's ZMP tracking from what it reported (Figs. 15, 23–25)."""

    def __init__(self, bodies: BodiesTrack, timeline: Timeline) -> None:
        self.bodies = bodies
        self.timeline = timeline

    def on_tick(self, snapshot: TickSnapshot, states: States) -> None:
        """Everything is in `bodies` and the states."""

    def finish(self, states: States) -> dict[str, Any]:
        ts = self.timeline.ts_s
        positions = {role: series.values for role, series in self.bodies.com.items()}
        n = min(len(v) for v in positions.values())
        if n < 3:
            return {"error": "the run ended before it began"}
        pair = pair_errors(
            states_from_positions(positions["leader"][:n], ts),
            states_from_positions(positions["follower"][:n], ts),
            self.bodies.formation,
            self.bodies.planned_states(n, ts),
        )
        start = min(self.timeline.tick(self.timeline.task_start_s), n - 1)  # before: standing
        out: dict[str, Any] = {
            "pair": PairErrors(
                pair.displacement_m[start:],
                pair.velocity_mps[start:],
                pair.acceleration_mps2[start:],
            ).as_dict()
        }
        for role, by_tick in states.items():
            if by_tick:
                out[role] = self._zmp(by_tick)
        return out

    def _zmp(self, by_tick: dict[int, RobotState]) -> dict[str, Any]:
        ts = self.timeline.ts_s
        ticks = sorted(by_tick)
        times = np.array([by_tick[t].zmp_tick * ts for t in ticks])
        measured = np.array([by_tick[t].zmp_measured for t in ticks])
        # the reference, and the support, at the tick the measurement belongs to
        of_measurement = [by_tick.get(by_tick[t].zmp_tick, by_tick[t]) for t in ticks]
        reference = np.array([state.zmp_reference for state in of_measurement])
        support = [state.support for state in of_measurement]
        steady_from = min(self.timeline.steady_from_s, float(times[-1]))
        return zmp_tracking_errors(
            times, reference, measured, steady_from, middle_of_single_supports(support)
        ).as_dict()


class ProgressReport:
    """A `progress` event twice a second of sim time: the pair's error now and worst since
    the task began, each robot's latest |ZMP error| (what a supervisor shows live)."""

    def __init__(self, bodies: BodiesTrack, timeline: Timeline) -> None:
        self.bodies = bodies
        self.timeline = timeline
        self.every = round(PROGRESS_S / timeline.ts_s)

    def on_tick(self, snapshot: TickSnapshot, states: States) -> None:
        k = snapshot.tick
        if k % self.every:
            return
        error = self.bodies.displacement_error()[self.timeline.tick(self.timeline.task_start_s) :]
        zmp: dict[str, list[float]] = {}
        for role, by_tick in states.items():
            if by_tick:
                last = by_tick[max(by_tick)]
                zmp[role] = np.abs(np.subtract(last.zmp_measured, last.zmp_reference)).tolist()
        emit(
            Progress(
                role="simhost",
                tick=k,
                sim_s=k * self.timeline.ts_s,
                task_end_s=self.timeline.task_end_s,
                pair_error_m=np.abs(error[-1]).tolist() if len(error) else None,
                pair_error_max_m=np.abs(error).max(axis=0).tolist() if len(error) else None,
                zmp_error_m=zmp,
            )
        )

    def finish(self, states: States) -> dict[str, Any]:
        return {}


class Trace:
    """The run's per-tick series as a numpy .npz beside the metrics (the report's figures)."""

    def __init__(self, path: Path, bodies: BodiesTrack, physics: PhysicsTrack | None) -> None:
        self.path = path
        self.bodies = bodies
        self.physics = physics

    def on_tick(self, snapshot: TickSnapshot, states: States) -> None:
        """Everything is in the tracks and the states."""

    def finish(self, states: States) -> dict[str, Any]:
        series: dict[str, Array] = {}
        for role in ROLES:
            series[f"{role}_com_world"] = self.bodies.com[role].values
            series[f"{role}_joint_targets"] = self.bodies.targets[role].values
            by_tick = states[role]
            ticks = sorted(by_tick)
            series[f"{role}_tick"] = np.array(ticks)
            series[f"{role}_zmp_measured"] = np.array([by_tick[t].zmp_measured for t in ticks])
            series[f"{role}_zmp_reference"] = np.array([by_tick[t].zmp_reference for t in ticks])
            series[f"{role}_support"] = np.array([by_tick[t].support for t in ticks])
            series[f"{role}_zmp_tick"] = np.array([by_tick[t].zmp_tick for t in ticks])
            series[f"{role}_com_estimate"] = np.array(
                [(by_tick[t].com_x[0], by_tick[t].com_y[0]) for t in ticks]
            )
            estimate = [(by_tick[t].com_x, by_tick[t].com_y) for t in ticks]  # (m, axis, 3)
            series[f"{role}_com_estimate_state"] = (  # (m, 3, 2): x, ẋ, ẍ per axis, own frame
                np.transpose(np.array(estimate, dtype=float), (0, 2, 1))
                if estimate
                else np.zeros((0, 3, 2))
            )
        if self.physics is not None:
            p = self.physics
            rows = p.stretcher.values
            for i, name in enumerate(("held", "tilt_rad", "internal_force_n")):
                series[f"stretcher_{name}"] = rows[:, i]
            series["stretcher_hand_force_n"] = rows[:, 3:7]
            series["stretcher_height_m"] = rows[:, 7]
            for role in ROLES:
                series[f"{role}_feet_world"] = p.feet[role].values
                series[f"{role}_true_cop"] = p.true_cops_own(role)
                series[f"{role}_torso_z_axis"] = p.torso[role].values
        np.savez(self.path, **series)  # type: ignore[arg-type]
        return {}
