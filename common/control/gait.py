"""Gait generator: footsteps and timing → ZMP reference and swing-foot trajectories.

A step is a double-support phase, in which the ZMP moves linearly from the old support point
to the new one, followed by a single-support phase on that foot while the other swings. The
walk starts and ends standing with the ZMP between the feet. The
paper's ZMP list is not a footstep plan by itself: the first swing needs a support phase on the
other foot first, and the walk needs a closing step back beside the last foot; both are added
here.

Positions are in the robot's own frame, x forward, y left; headings are yaws about z in that
frame, continuous (not wrapped: a step from 3.1 to −3.1 rad turns the foot 6.2 rad). A footstep's
point is the ZMP target on that foot; the ankle sits `zmp_inset_m` further out along the foot's
own lateral axis (NAO's sole extends inward of the ankle). With every heading 0 the walk is the
straight walk, bit for bit.
"""

from __future__ import annotations

import bisect
import copy
import enum
import math
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from common.control.formation import Pose2, rotation_z
from common.control.lipm import Array
from common.errors import ControlError

T = TypeVar("T", float, Array)


class Foot(enum.StrEnum):
    LEFT = "left"
    RIGHT = "right"

    @property
    def other(self) -> Foot:
        return Foot.RIGHT if self is Foot.LEFT else Foot.LEFT

    @property
    def outward(self) -> float:
        """+1 for the left foot (+y), −1 for the right."""
        return 1.0 if self is Foot.LEFT else -1.0


class PhaseKind(enum.StrEnum):
    STAND = "stand"
    DOUBLE = "double_support"
    SINGLE = "single_support"


SWING_TRAVEL_FRACTION = 0.85
"""A swing foot travels over the first 85 % of single support and comes straight down over
the rest: a stance leg that sags under the body lands it early, but where it was planned
(in MuJoCo, travelling to the end made the leader's steps land 3–4 mm short each)."""


def lateral_offset_m(heading_rad: float, distance_m: float) -> Array:
    """(x, y) m of the point `distance_m` along the lateral (+y) axis of a foot turned
    `heading_rad`: R(θ)·(0, d), written so that it is exactly (0.0, d) at θ = 0."""
    return np.array([0.0 - math.sin(heading_rad) * distance_m, math.cos(heading_rad) * distance_m])


def ankle_xy_m(foot: Foot, zmp_point_m: Array, heading_rad: float, zmp_inset_m: float) -> Array:
    """The ankle (x, y) m of a foot whose ZMP target is `zmp_point_m`: `zmp_inset_m` further
    out along the foot's lateral axis."""
    return zmp_point_m + lateral_offset_m(heading_rad, foot.outward * zmp_inset_m)


@dataclass(frozen=True)
class Footstep:
    """A foot landing with its ZMP target at (x, y) m, turned `heading_rad` (yaw in the robot
    frame, continuous)."""

    foot: Foot
    x_m: float
    y_m: float
    heading_rad: float = 0.0

    @property
    def point(self) -> Array:
        return np.array([self.x_m, self.y_m])


@dataclass(frozen=True)
class GaitTiming:
    """Timing of a walk (s) and the swing apex (m); its defaults are `[gait]`'s
    (common/scenario/load.py `gait_timing`)."""

    step_s: float
    double_support_ratio: float
    initial_stand_s: float
    final_stand_s: float
    swing_height_m: float

    def __post_init__(self) -> None:
        if not (self.step_s > 0 and 0 < self.double_support_ratio < 1):
            raise ControlError(
                "a step needs a positive period and a double-support ratio in (0, 1)"
            )
        if self.initial_stand_s < 0 or self.final_stand_s < 0 or self.swing_height_m < 0:
            raise ControlError("stand times and swing height must not be negative")

    @property
    def double_s(self) -> float:
        return self.step_s * self.double_support_ratio

    @property
    def single_s(self) -> float:
        return self.step_s - self.double_s


@dataclass(frozen=True)
class Phase:
    """One interval of the walk. ZMP goes zmp_from → zmp_to; in single support one foot swings."""

    kind: PhaseKind
    t0_s: float
    t1_s: float
    zmp_from: Array
    zmp_to: Array
    support: Foot | None = None
    swing: Foot | None = None
    swing_from: Array | None = None  # ankle (x, y) at lift-off
    swing_to: Array | None = None  # ankle (x, y) at landing
    swing_yaw_from_rad: float = 0.0  # the swing foot's yaw at lift-off
    swing_yaw_to_rad: float = 0.0  # and at landing


SWING_APEX_FRACTION = 0.4
"""The swing foot is highest 40 % of the way through single support: it rises as τ², so it is
clear of the floor early, and it comes down as (1 − τ)³, so it lands softly. (Rising as τ³, it
was still within 0.2 mm of the floor 30 ms after lift-off; the body, rolling over onto the
stance foot, put it down again for 20–50 ms and the stance sole rang at ≈ 7 Hz. Coming down as
(1 − τ)², it landed at 16 mm/s, and the stance feet crept further at each landing.)"""


def swing_height_profile(tau: float) -> float:
    """h(τ)/h_apex = τ²(1 − τ)³ / (a²(1 − a)³), a = SWING_APEX_FRACTION: 0 with zero slope at
    lift-off and landing, 1 at τ = a (where d/dτ[τ²(1 − τ)³] = τ(1 − τ)²(2 − 5τ) vanishes)."""
    a = SWING_APEX_FRACTION
    t = min(1.0, max(0.0, tau))
    return t**2 * (1 - t) ** 3 / (a**2 * (1 - a) ** 3)


def minimum_jerk(tau: Array | float) -> Array:
    """s(τ) = 10τ³ − 15τ⁴ + 6τ⁵: 0 → 1 with zero velocity and acceleration at both ends."""
    return np.asarray(_minimum_jerk_of(np.clip(tau, 0.0, 1.0)))


def _minimum_jerk_of(t: T) -> T:
    """minimum_jerk of τ already in [0, 1], for floats as for arrays."""
    return t**3 * (10 - 15 * t + 6 * t**2)


class GaitPlan:
    """The timed phases of a walk and what they imply for the ZMP and the feet."""

    def __init__(
        self,
        start_zmp_m: Array,
        footsteps: list[Footstep],
        timing: GaitTiming,
        stance_width_m: float,
        zmp_inset_m: float = 0.0,
        close: bool = True,
    ) -> None:
        if stance_width_m <= 0:
            raise ControlError(f"stance width must be > 0 m, got {stance_width_m}")
        self.timing = timing
        self.stance_width_m = stance_width_m
        self.zmp_inset_m = zmp_inset_m
        start = np.asarray(start_zmp_m, dtype=float)
        self.start_zmp_m = start
        feet = {f: start + np.array([0.0, f.outward * stance_width_m / 2]) for f in Foot}
        self.initial_feet_zmp = {f: p.copy() for f, p in feet.items()}
        self.given_footsteps = list(footsteps)
        self.close = close
        steps = list(footsteps)
        if close and steps:
            steps.append(self._closing_step(steps[-1]))
        self.footsteps = steps
        self.phases = self._build_phases(feet)

    def _closing_step(self, last: Footstep) -> Footstep:
        """The other foot beside the last one, in that foot's frame: the stance width along its
        lateral axis, the same heading."""
        other = last.foot.other
        width_m = other.outward * self.stance_width_m
        beside = last.point + lateral_offset_m(last.heading_rad, width_m)
        return Footstep(other, float(beside[0]), float(beside[1]), last.heading_rad)

    def _ankle(self, foot: Foot, zmp_point: Array, heading_rad: float = 0.0) -> Array:
        return ankle_xy_m(foot, zmp_point, heading_rad, self.zmp_inset_m)

    def _build_phases(self, feet: dict[Foot, Array]) -> list[Phase]:
        timing = self.timing
        t = 0.0
        zmp = self.start_zmp_m
        yaw = dict.fromkeys(Foot, 0.0)
        phases = [Phase(PhaseKind.STAND, t, timing.initial_stand_s, zmp, zmp)]
        t = timing.initial_stand_s
        for step in self.footsteps:
            support = step.foot.other
            phases.append(Phase(PhaseKind.DOUBLE, t, t + timing.double_s, zmp, feet[support]))
            t += timing.double_s
            zmp = feet[support]
            phases.append(
                Phase(
                    PhaseKind.SINGLE,
                    t,
                    t + timing.single_s,
                    zmp,
                    zmp,
                    support,
                    step.foot,
                    self._ankle(step.foot, feet[step.foot], yaw[step.foot]),
                    self._ankle(step.foot, step.point, step.heading_rad),
                    yaw[step.foot],
                    step.heading_rad,
                )
            )
            t += timing.single_s
            feet[step.foot] = step.point
            yaw[step.foot] = step.heading_rad
        if self.footsteps:
            middle = (feet[Foot.LEFT] + feet[Foot.RIGHT]) / 2
            phases.append(Phase(PhaseKind.DOUBLE, t, t + timing.double_s, zmp, middle))
            t += timing.double_s
            zmp = middle
        phases.append(Phase(PhaseKind.STAND, t, t + timing.final_stand_s, zmp, zmp))
        self.final_feet_zmp = feet
        self.final_feet_yaw = yaw
        return phases

    @property
    def duration_s(self) -> float:
        return self.phases[-1].t1_s

    @property
    def walk_end_s(self) -> float:
        """When the last reference change ends (the final stand begins)."""
        return self.phases[-1].t0_s

    def phase_at(self, t_s: float) -> Phase:
        """The phase holding time t (the last one past the end)."""
        phases = self.phases
        ends = self._phase_ends()
        return phases[min(bisect.bisect_right(ends, t_s), len(phases) - 1)]

    def _phase_ends(self) -> list[float]:
        """The phases' end times, in order (kept while `phases` is the same list)."""
        cached = self.__dict__.get("_ends")
        if cached is None or cached[0] is not self.phases:
            cached = (self.phases, [phase.t1_s for phase in self.phases])
            self.__dict__["_ends"] = cached
        return cached[1]

    def support_at(self, t_s: float) -> str:
        """ "left" or "right" (the foot standing alone) in single support, else "double"."""
        phase = self.phase_at(t_s)
        if phase.kind is PhaseKind.SINGLE and phase.support is not None:
            return str(phase.support.value)
        return "double"

    def zmp_reference(self, times_s: Array) -> Array:
        """p_ref(t) (n, 2): constant in stand and single support, linear in double support."""
        times_s = np.asarray(times_s, dtype=float)
        out = np.empty((times_s.shape[0], 2))
        for phase in self.phases:
            mask = (times_s >= phase.t0_s) & (times_s < phase.t1_s)
            span = phase.t1_s - phase.t0_s
            tau = (times_s[mask] - phase.t0_s) / span if span > 0 else np.zeros(mask.sum())
            out[mask] = phase.zmp_from + np.outer(tau, phase.zmp_to - phase.zmp_from)
        out[times_s >= self.duration_s] = self.phases[-1].zmp_to
        out[times_s < 0] = self.start_zmp_m
        return out

    def sample_times(self, ts_s: float) -> Array:
        """Tick times 0, Ts, … covering the whole plan."""
        return np.arange(math.ceil(self.duration_s / ts_s) + 1) * ts_s

    def feet_at(self, t_s: float) -> dict[Foot, Array]:
        """Ankle positions (x, y, z) m of both feet at time t; z is height above the ground."""
        return {f: position for f, (position, _) in self.feet_poses_at(t_s).items()}

    def feet_yaw_at(self, t_s: float) -> dict[Foot, float]:
        """Both feet's yaw (rad, robot frame) at time t; a swing foot turns on the same travel
        profile as it moves (swing_travel)."""
        return {f: yaw for f, (_, yaw) in self.feet_poses_at(t_s).items()}

    def heading_at(self, t_s: float) -> float:
        """The body's heading (rad) at t: the mean of both feet's yaws."""
        yaws = self.feet_yaw_at(t_s)
        return 0.5 * (yaws[Foot.LEFT] + yaws[Foot.RIGHT])

    @property
    def turns(self) -> bool:
        """Whether any footstep is turned."""
        return any(step.heading_rad != 0.0 for step in self.footsteps)

    def feet_poses_at(self, t_s: float) -> dict[Foot, tuple[Array, float]]:
        """Each foot's ankle (x, y, z) m and yaw (rad) at time t."""
        phases = self.phases
        i = min(bisect.bisect_right(self._phase_ends(), t_s), len(phases) - 1)
        landed = dict(self._landed_before()[i])  # x, y, z, yaw of each foot
        phase = phases[i]
        if phase.kind is PhaseKind.SINGLE and phase.t0_s <= t_s < phase.t1_s:
            assert phase.swing is not None and phase.swing_from is not None
            assert phase.swing_to is not None
            tau = (t_s - phase.t0_s) / (phase.t1_s - phase.t0_s)
            travel = self._travel(tau)
            (x0, y0), (x1, y1) = phase.swing_from.tolist(), phase.swing_to.tolist()
            z = self.timing.swing_height_m * swing_height_profile(tau)
            turn = phase.swing_yaw_to_rad - phase.swing_yaw_from_rad
            yaw = phase.swing_yaw_from_rad + travel * turn
            landed[phase.swing] = (x0 + travel * (x1 - x0), y0 + travel * (y1 - y0), z, yaw)
        return {f: (np.array((x, y, z)), yaw) for f, (x, y, z, yaw) in landed.items()}

    def _landed_before(self) -> list[dict[Foot, tuple[float, float, float, float]]]:
        """Where each foot stands (x, y, 0, yaw) as each phase begins (kept while `phases` is
        the same list; never change it)."""
        cached = self.__dict__.get("_landed")
        if cached is not None and cached[0] is self.phases:
            return cached[1]
        feet: dict[Foot, tuple[float, float, float, float]] = {}
        for f, p in self.initial_feet_zmp.items():
            x, y = self._ankle(f, p).tolist()
            feet[f] = (x, y, 0.0, 0.0)
        out = []
        for phase in self.phases:
            out.append(dict(feet))
            if phase.kind is PhaseKind.SINGLE:
                assert phase.swing is not None and phase.swing_to is not None
                x, y = phase.swing_to.tolist()
                feet[phase.swing] = (x, y, 0.0, phase.swing_yaw_to_rad)
        self.__dict__["_landed"] = (self.phases, out)
        return out

    @staticmethod
    def _travel(tau: float) -> float:
        """How far (0 → 1) a swing foot has gone from lift-off to landing, τ through single
        support (SWING_TRAVEL_FRACTION)."""
        return float(_minimum_jerk_of(min(max(tau / SWING_TRAVEL_FRACTION, 0.0), 1.0)))

    def swing_travel(self, t_s: float) -> float:
        """How far the swinging foot has travelled at t (feet_at's share, 0 at lift-off, 1
        landed); 1 when no foot swings."""
        phase = self.phase_at(t_s)
        if phase.kind is not PhaseKind.SINGLE or not phase.t0_s <= t_s < phase.t1_s:
            return 1.0
        return self._travel((t_s - phase.t0_s) / (phase.t1_s - phase.t0_s))

    def stopped_at(self, t_s: float) -> GaitPlan:
        """The same walk brought to a stand as soon as it safely can from time t.

        In single support the swing finishes (the foot lands where planned), then the ZMP
        moves to the middle of the feet in one double-support time and the robot stands; in
        double support the ZMP heads for the middle of the feet from where it is. This is the
        controlled stop (docs/robots.md, Safety): finish the step into double support, stand.
        """
        phase = self.phase_at(t_s)
        if phase.kind is PhaseKind.STAND and phase is self.phases[-1]:
            return self
        kept = [p for p in self.phases if p.t1_s <= t_s]
        if phase.kind is PhaseKind.SINGLE:
            kept.append(phase)
            t_end, zmp = phase.t1_s, phase.zmp_to
        else:
            t_end = t_s
            zmp = self.zmp_reference(np.array([t_s]))[0]
            if phase.kind is PhaseKind.DOUBLE:
                kept.append(Phase(phase.kind, phase.t0_s, t_s, phase.zmp_from, zmp))
            elif phase.t1_s > t_s:
                kept.append(Phase(phase.kind, phase.t0_s, t_s, zmp, zmp))
        middle = self._middle_of_feet_zmp(t_end)
        timing = self.timing
        kept.append(Phase(PhaseKind.DOUBLE, t_end, t_end + timing.double_s, zmp, middle))
        kept.append(
            Phase(
                PhaseKind.STAND,
                t_end + timing.double_s,
                t_end + timing.double_s + timing.final_stand_s,
                middle,
                middle,
            )
        )
        stopped = copy.copy(self)
        stopped.phases = kept
        return stopped

    def _middle_of_feet_zmp(self, t_s: float) -> Array:
        """The middle of both feet's ZMP points at t (both feet down): the ankles' middle less
        the middle of their insets, which cancel exactly when the feet share a heading."""
        (left, left_yaw), (right, right_yaw) = (self.feet_poses_at(t_s)[f] for f in Foot)
        left_inset = lateral_offset_m(left_yaw, self.zmp_inset_m)
        right_inset = lateral_offset_m(right_yaw, -self.zmp_inset_m)
        return (left[:2] + right[:2]) / 2 - (left_inset + right_inset) / 2

    def transformed(
        self, pose: Pose2, leader_offset_m: Array, offset_turns: bool = False
    ) -> GaitPlan:
        """The mirror walk of a robot whose frame is `pose`, holding `leader_offset_m` to us.

        Each point p becomes pose.to_local(p + offset) (Eq. 17 with the formation offset); with
        `offset_turns` the offset turns with the landing's heading θ, pose.to_local(p +
        R(θ)·offset): the pair turns as one body (a carry). The foot that lands there is the
        one on that side of the current support point, along the support foot's lateral axis.
        Headings are kept: the partner's feet face its own way, so a foot's yaw in the world is
        ours plus pose.theta and pose.to_local takes pose.theta off again; both robots turn the
        same way by the same amount.
        """

        def local(p: Array, heading_rad: float = 0.0) -> Array:
            offset = leader_offset_m
            if offset_turns and heading_rad != 0.0:
                offset = rotation_z(heading_rad) @ np.asarray(leader_offset_m)
            return np.asarray(pose.to_local(p + offset))

        start = local(self.start_zmp_m)
        support_point, support_heading = start, 0.0
        mirrored: list[Footstep] = []
        for step in self.given_footsteps:
            p = local(step.point, step.heading_rad)
            lateral = float(np.dot(p - support_point, lateral_offset_m(support_heading, 1.0)))
            foot = Foot.LEFT if lateral > 0 else Foot.RIGHT
            mirrored.append(Footstep(foot, float(p[0]), float(p[1]), step.heading_rad))
            support_point, support_heading = p, step.heading_rad
        return GaitPlan(
            start, mirrored, self.timing, self.stance_width_m, self.zmp_inset_m, self.close
        )
