"""What one robot's body does over the task, tick by tick, in its own frame: the ZMP
reference its controller tracks, where its feet go, what its arms do, and the stop."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from common.clock import from_datetime
from common.control.gait import Foot, GaitPlan
from common.control.lipm import Array
from common.protocol.messages import PlanAction
from common.robot.arm import REST, ArmMotion, grasp_pose, lifted, move_share
from common.robot.nao import SIDE_NAMED, Side

_NS = 1_000_000_000
SIDE_OF = {Foot.LEFT: Side.LEFT, Foot.RIGHT: Side.RIGHT}


@dataclass(frozen=True)
class LoadShare:
    """The carried mass going from `start` to `end` kg between t0 and t0 + duration (s), on
    the arms' profile (the hands lift it)."""

    start: float
    end: float
    t0_s: float
    duration_s: float

    def at(self, t_s: float) -> float:
        return self.start + move_share(t_s, self.t0_s, self.duration_s) * (self.end - self.start)


@dataclass(frozen=True, slots=True)
class MotionAt:
    """What the walk gives at one time: the support ("left", "right": the foot standing alone;
    "double"), the foot in the air (None in double support), both feet's ankles (x, y, height
    above ground; shared arrays: never change them) and yaws (rad, own frame), and how far the
    swinging foot has travelled (0 → 1; 1 when none swings). Shared: never change its dicts."""

    support: str
    swing: Side | None
    feet: dict[Side, Array]
    yaws: dict[Side, float]
    travel: float


class Motion:
    """The body's targets over time. Times are seconds since the run's epoch (sim time 0)."""

    def __init__(self, gait: GaitPlan, epoch_ns: int) -> None:
        self.gait = gait
        self.epoch_ns = epoch_ns
        self.walk_start_s: float | None = None
        self.arms = ArmMotion(REST, REST, 0.0, 0.0)
        self.loads: list[LoadShare] = []  # in the order the actions came
        self.grasp = grasp_pose(0.0)  # the arms at the handles (schedule: the plan's lift)
        self.stopped_at_s: float | None = None
        # what the walk gives at a time (MotionAt) and the arms by their move's share, kept:
        # a tick asks for the same two times again and again (until the walk changes)
        self._at_cache: dict[float, MotionAt] = {}
        self._arms_cache: dict[float, dict[Side, Array]] = {}

    def seconds(self, t_ns: int) -> float:
        return (t_ns - self.epoch_ns) / _NS

    def schedule(self, actions: list[PlanAction]) -> None:
        """Know the walk's start from the agreed plan, so the preview sees it coming, and the
        lift's height, so the grasp holds the arms for it (grasp_pose)."""
        for action in actions:
            if action.command == "walk":
                self.walk_start_s = self.seconds(from_datetime(action.execute_at))
            if action.command == "lift":
                self.grasp = grasp_pose(action.params.get("height_m", 0.0))
        self._walk_changed()

    def gait_time(self, t_s: float) -> float:
        return -1e9 if self.walk_start_s is None else t_s - self.walk_start_s

    def on_action(self, action: PlanAction, t_s: float) -> None:
        """Start what an action asks of the arms (the walk runs on the gait's own clock)."""
        duration = action.params.get("duration_s", 0.0)
        height = action.params.get("height_m", 0.0)
        now = self.arms.at(t_s)[Side.LEFT]
        current = tuple(float(v) for v in now)
        targets = {
            "grasp": self.grasp,
            "lift": lifted(self.grasp, height),
            "place": self.grasp,
            "release": REST,
        }
        if action.command in targets:
            self.arms = ArmMotion(current, targets[action.command], t_s, duration)
            self._arms_cache.clear()
        if action.command in ("lift", "place"):
            held = self.load_kg(t_s)
            load = action.params.get("load_kg", 0.0) if action.command == "lift" else 0.0
            self.loads.append(LoadShare(held, load, t_s, duration))

    def load_kg(self, t_s: float) -> float:
        """The mass this robot's hands carry at t: its share of the load, taken up over the
        lift and set down over the place (the plan's `lift` says how much); 0 before."""
        started = [share for share in self.loads if share.t0_s <= t_s]
        return started[-1].at(t_s) if started else 0.0

    def stop(self, t_s: float) -> None:
        """Bring the walk to a stand as soon as it safely can; hold the arms (the load)."""
        if self.stopped_at_s is not None:
            return
        self.stopped_at_s = t_s
        held = tuple(float(v) for v in self.arms.at(t_s)[Side.LEFT])
        self.arms = ArmMotion(held, held, t_s, 0.0)
        self._arms_cache.clear()
        self._walk_changed()
        if self.walk_start_s is None or self.gait_time(t_s) < 0:
            self.walk_start_s = None  # the walk never starts
            return
        self.gait = self.gait.stopped_at(self.gait_time(t_s))

    def standing(self, t_s: float) -> bool:
        """In the final stand (or never walking)."""
        if self.walk_start_s is None:
            return True
        gait_t = self.gait_time(t_s)
        last = self.gait.phases[-1]
        return gait_t < 0 or gait_t >= last.t0_s

    def walked(self, t_s: float) -> bool:
        """In the final stand of a walk it has made (not before its walk, nor never walking)."""
        if self.walk_start_s is None:
            return False
        return self.gait_time(t_s) >= self.gait.phases[-1].t0_s

    def zmp_reference(self, ticks: npt.NDArray[np.integer[Any]], ts_s: float) -> Array:
        """The ZMP reference (n, 2) at ticks (sim time k·Ts)."""
        return self.gait.zmp_reference(np.array([self.gait_time(k * ts_s) for k in ticks]))

    def headings(self, ticks: npt.NDArray[np.integer[Any]], ts_s: float) -> Array:
        """The body's planned heading (rad) at ticks (the feet's mean yaw)."""
        gait = self.gait
        return np.array([gait.heading_at(max(self.gait_time(k * ts_s), 0.0)) for k in ticks])

    def _walk_changed(self) -> None:
        """The walk's cache emptied (its start or its gait changed)."""
        self._at_cache.clear()

    def at(self, t_s: float) -> MotionAt:
        """What the walk gives at t, from one look per time (kept until the walk changes)."""
        found = self._at_cache.get(t_s)
        if found is None:
            gait, gait_t = self.gait, self.gait_time(t_s)
            poses = gait.feet_poses_at(max(gait_t, 0.0))
            support = str(gait.support_at(gait_t))
            found = self._at_cache[t_s] = MotionAt(
                support,
                None if support == "double" else SIDE_NAMED[support].other,
                {SIDE_OF[f]: xyz for f, (xyz, _) in poses.items()},
                {SIDE_OF[f]: yaw for f, (_, yaw) in poses.items()},
                1.0 if gait_t < 0 else float(gait.swing_travel(gait_t)),
            )
        return found

    def feet_yaw(self, t_s: float) -> dict[Side, float]:
        """Both feet's yaw (rad, own frame) at t (a new dict)."""
        return dict(self.at(t_s).yaws)

    def feet(self, t_s: float) -> dict[Side, Array]:
        """Ankle (x, y, height above ground) of both feet (a new dict; the arrays are shared:
        never change them in place)."""
        return dict(self.at(t_s).feet)

    def swing_travel(self, t_s: float) -> float:
        """How far the swinging foot has travelled at t (0 → 1; 1 when none swings)."""
        return self.at(t_s).travel

    def support(self, t_s: float) -> str:
        return self.at(t_s).support

    def swing_side(self, t_s: float) -> Side | None:
        """The foot in the air at t (None in double support)."""
        return self.at(t_s).swing

    def arm_angles(self, t_s: float) -> dict[Side, Array]:
        """Both arms' five angles at t (a new dict; the arrays are shared)."""
        share = self.arms.share(t_s)  # the same all through a stand: kept by the share
        arms = self._arms_cache.get(share)
        if arms is None:
            arms = self._arms_cache[share] = self.arms.at_share(share)
        return dict(arms)
