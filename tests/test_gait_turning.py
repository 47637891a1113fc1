"""Gait generator with turned feet: ankles, yaws, closing step, stop, partner walks, and the
straight walk unchanged bit for bit."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from common.control.formation import Pose2
from common.control.gait import (
    SWING_TRAVEL_FRACTION,
    Foot,
    Footstep,
    GaitPlan,
    GaitTiming,
    Phase,
    PhaseKind,
    lateral_offset_m,
)
from tests.conftest import DEFAULT_TIMING

STRAIGHT_DIGESTS = {
    "paper": "f8e5cb25ef3720b3",
    "paper_open": "2c68655c88838edd",
    "random0": "489bb5092c70812d",
    "random1": "b23180803b3f6898",
    "random2": "2072657672e55728",
    "follower": "dd6de30be85d7bc4",
    "partner": "ebca71084034f460",
    "stand": "bf550906c81c8d3c",
}
"""sha256 (first 16 hex) of every output of these straight walks, taken from the gait generator
before footsteps had headings (straight_walks, straight_digest)."""


def straight_walks() -> dict[str, GaitPlan]:
    """Straight walks over the whole interface: the paper's, random ones (seed 7), a partner's."""
    rng = np.random.default_rng(7)
    paper = [(0.08, 0.03), (0.16, -0.03), (0.24, 0.03), (0.32, -0.03), (0.40, 0.03), (0.48, -0.03)]
    steps = [
        Footstep(Foot.LEFT if i % 2 == 0 else Foot.RIGHT, x, y) for i, (x, y) in enumerate(paper)
    ]
    walks = {
        "paper": GaitPlan(np.zeros(2), steps, DEFAULT_TIMING, 0.06, 0.01),
        "paper_open": GaitPlan(np.zeros(2), steps, DEFAULT_TIMING, 0.06, 0.01, close=False),
        "stand": GaitPlan(np.zeros(2), [], DEFAULT_TIMING, 0.06),
    }
    for k in range(3):
        start = rng.uniform(-0.1, 0.1, 2)
        foot, x, support_y, random_steps = (Foot.LEFT, Foot.RIGHT)[k % 2], start[0], start[1], []
        for _ in range(int(rng.integers(1, 7))):
            x += rng.uniform(-0.04, 0.08)
            support_y += foot.outward * rng.uniform(0.03, 0.1)
            random_steps.append(Footstep(foot, float(x), float(support_y)))
            foot = foot.other
        timing = GaitTiming(
            float(rng.uniform(0.5, 1.0)), float(rng.uniform(0.1, 0.4)), 0.7, 0.9, 0.025
        )
        stance, inset = float(rng.uniform(0.04, 0.08)), float(rng.uniform(0.0, 0.02))
        walks[f"random{k}"] = GaitPlan(start, random_steps, timing, stance, inset)
    walks["follower"] = walks["paper"].transformed(Pose2(1.0, 0.0, np.pi), np.array([1.0, 0.0]))
    walks["partner"] = walks["random0"].transformed(Pose2(0.3, 1.0, 0.4), np.array([0.0, 1.0]))
    return walks


def straight_digest(gait: GaitPlan) -> str:
    """One hash of the ZMP reference, feet, swing travel, support, footsteps, phases and end of a
    walk and of its stops at seven times, sampled every 10 ms."""
    digest = hashlib.sha256()

    def add(*values: object) -> None:
        for value in values:
            digest.update(np.ascontiguousarray(np.asarray(value, dtype=float)).tobytes())

    for plan in [gait] + [gait.stopped_at(t) for t in (0.2, 1.6, 2.0, 2.3, 3.1, 4.05, 100.0)]:
        times = plan.sample_times(0.01)
        add(plan.zmp_reference(times), plan.zmp_reference(np.array([-1.0, 1e6])))
        for t in times:
            add(*plan.feet_at(float(t)).values(), plan.swing_travel(float(t)))
            digest.update(plan.support_at(float(t)).encode())
        add(*[[s.x_m, s.y_m, list(Foot).index(s.foot)] for s in plan.footsteps])
        for phase in plan.phases:
            add(list(PhaseKind).index(phase.kind), phase.t0_s, phase.t1_s)
            add(phase.zmp_from, phase.zmp_to)
            add(*[a for a in (phase.swing_from, phase.swing_to) if a is not None])
        add(*plan.final_feet_zmp.values(), plan.duration_s, plan.walk_end_s)
    return digest.hexdigest()[:16]


def test_straight_walks_are_bit_identical_to_the_straight_gait() -> None:
    """Every heading 0: every output of eight walks and their stops hashes as before headings
    existed (exact, not approximate)."""
    digests = {name: straight_digest(gait) for name, gait in straight_walks().items()}
    assert digests == STRAIGHT_DIGESTS


def turning_walk(inset_m: float = 0.01) -> GaitPlan:
    """Three steps turning left 0.3, 0.3 and 0.7 rad on a 0.06 m stance."""
    steps = [
        Footstep(Foot.LEFT, 0.02, 0.04, 0.3),
        Footstep(Foot.RIGHT, 0.05, -0.02, 0.3),
        Footstep(Foot.LEFT, 0.04, 0.07, 0.7),
    ]
    return GaitPlan(np.zeros(2), steps, DEFAULT_TIMING, 0.06, inset_m)


def singles(gait: GaitPlan) -> list[Phase]:
    return [p for p in gait.phases if p.kind is PhaseKind.SINGLE]


def test_lateral_offset_is_the_turned_y_axis() -> None:
    """R(θ)·(0, d) to 1e-15, and exactly (0.0, d) at θ = 0."""
    np.testing.assert_allclose(lateral_offset_m(0.5, 2.0), [-2 * math.sin(0.5), 2 * math.cos(0.5)])
    assert lateral_offset_m(0.0, -0.03).tolist() == [0.0, -0.03]


def test_turned_ankles_sit_inset_along_the_foot_lateral_axis() -> None:
    """Each landing ankle is the ZMP point + inset·(−sin θ, cos θ) outward, and feet_at puts
    the landed foot there (1e-12)."""
    gait = turning_walk()
    for phase, step in zip(singles(gait), gait.footsteps, strict=True):
        expected = step.point + step.foot.outward * 0.01 * np.array(
            [-math.sin(step.heading_rad), math.cos(step.heading_rad)]
        )
        np.testing.assert_allclose(phase.swing_to, expected, atol=1e-12)
        np.testing.assert_allclose(gait.feet_at(phase.t1_s)[step.foot][:2], expected, atol=1e-12)


def test_swing_yaw_turns_on_the_travel_profile() -> None:
    """0 before the walk; at lift-off the old yaw, then old + travel·(new − old), the new yaw
    from SWING_TRAVEL_FRACTION of single support on; the stance foot keeps its yaw (1e-12)."""
    gait = turning_walk()
    assert gait.feet_yaw_at(0.0) == {Foot.LEFT: 0.0, Foot.RIGHT: 0.0}
    third = singles(gait)[2]
    span = third.t1_s - third.t0_s
    assert gait.feet_yaw_at(third.t0_s) == {Foot.LEFT: 0.3, Foot.RIGHT: 0.3}
    t = third.t0_s + 0.3 * span
    travel = gait.swing_travel(t)
    yaws = gait.feet_yaw_at(t)
    assert yaws[Foot.LEFT] == pytest.approx(0.3 + travel * 0.4, abs=1e-12)
    assert yaws[Foot.RIGHT] == 0.3
    assert gait.feet_yaw_at(third.t0_s + SWING_TRAVEL_FRACTION * span)[Foot.LEFT] == 0.7
    assert (
        gait.feet_yaw_at(gait.duration_s)
        == gait.final_feet_yaw
        == {
            Foot.LEFT: 0.7,
            Foot.RIGHT: 0.7,
        }
    )


def test_closing_step_is_beside_the_last_foot_in_its_frame() -> None:
    """The closing right foot lands the stance width along the last left foot's lateral axis
    (−y of a foot turned 0.7 rad), turned the same; the walk ends with the ZMP midway (1e-12)."""
    gait = turning_walk()
    last, closing = gait.footsteps[-2], gait.footsteps[-1]
    assert closing.foot is Foot.RIGHT and closing.heading_rad == 0.7
    expected = last.point + 0.06 * np.array([math.sin(0.7), -math.cos(0.7)])
    np.testing.assert_allclose(closing.point, expected, atol=1e-12)
    end = gait.zmp_reference(np.array([gait.duration_s]))[0]
    np.testing.assert_allclose(end, (last.point + closing.point) / 2, atol=1e-12)


def test_stop_of_a_turned_walk_stands_midway_between_the_zmp_points() -> None:
    """Stopped mid-swing of the second step, the swing lands and the ZMP goes to the middle of
    the feet's ZMP points (1e-12); stopped in the double support after the third step, with
    the feet at 0.7 and 0.3 rad, too (the middle of the ankles is then 1 mm or more off)."""
    gait = turning_walk(inset_m=0.02)
    second = singles(gait)[1]
    stopped = gait.stopped_at((second.t0_s + second.t1_s) / 2)
    middle = (gait.footsteps[0].point + gait.footsteps[1].point) / 2
    np.testing.assert_allclose(stopped.phases[-1].zmp_to, middle, atol=1e-12)
    third = singles(gait)[2]
    stopped = gait.stopped_at(third.t1_s + 0.05)
    middle = (gait.footsteps[1].point + gait.footsteps[2].point) / 2
    np.testing.assert_allclose(stopped.phases[-1].zmp_to, middle, atol=1e-12)
    feet = gait.feet_at(third.t1_s)
    ankle_middle = (feet[Foot.LEFT][:2] + feet[Foot.RIGHT][:2]) / 2
    assert np.linalg.norm(ankle_middle - middle) > 1e-3  # the feet's yaws differ: insets count


def test_facing_partner_mirrors_a_turned_walk() -> None:
    """A follower 1 m ahead facing us: feet swapped, headings kept (both robots turn left),
    its ankles are ours seen from its frame, its yaws ours, at every 10 ms (1e-12)."""
    leader = turning_walk()
    pose, offset = Pose2(1.0, 0.0, math.pi), np.array([1.0, 0.0])
    follower = leader.transformed(pose, offset)
    for mine, theirs in zip(follower.footsteps, leader.footsteps, strict=True):
        assert mine.foot is theirs.foot.other and mine.heading_rad == theirs.heading_rad
    for t in leader.sample_times(0.01):
        ours, its = leader.feet_at(float(t)), follower.feet_at(float(t))
        for foot in Foot:
            seen = pose.to_local(ours[foot][:2] + offset)
            np.testing.assert_allclose(its[foot.other][:2], seen, atol=1e-12)
            assert its[foot.other][2] == ours[foot][2]
        yaws = follower.feet_yaw_at(float(t))
        assert yaws == {f.other: yaw for f, yaw in leader.feet_yaw_at(float(t)).items()}


def test_side_by_side_partner_walks_the_same_turned_steps() -> None:
    """A partner 1 m to the left facing our way: the same feet, points and headings (1e-12)."""
    leader = turning_walk()
    partner = leader.transformed(Pose2(0.0, 1.0, 0.0), np.array([0.0, 1.0]))
    for mine, theirs in zip(partner.footsteps, leader.footsteps, strict=True):
        assert (mine.foot, mine.heading_rad) == (theirs.foot, theirs.heading_rad)
        np.testing.assert_allclose(mine.point, theirs.point, atol=1e-12)
