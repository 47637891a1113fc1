"""scenarios/suite/: each file loads, differs from flat.toml only in its situation's facts, and
those facts mean what the file says (the gait's own timing, the scenario's own fields)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import pytest

from common.scenario import Scenario, load_scenario, read_document
from deploy.suite.runner import load_suite, robot_tables
from simhost.world import Timeline

SUITE = Path(__file__).resolve().parent.parent / "scenarios" / "suite"
PAPER_Y = [0.03, -0.03] * 5  # the paper's footsteps alternate ±3 cm


def _load(name: str) -> Scenario:
    return load_scenario(SUITE / f"{name}.toml")


def _fields(value: Any, where: str = "") -> dict[str, Any]:
    """Every leaf field of a scenario's settings, by dotted path."""
    if isinstance(value, msgspec.Struct):
        out: dict[str, Any] = {}
        for name in value.__struct_fields__:
            out |= _fields(getattr(value, name), f"{where}{name}.")
        return out
    return {where.rstrip("."): value}


def differs(name: str) -> set[str]:
    """The fields in which a suite file's settings differ from flat.toml's."""
    mine, flat = _fields(_load(name).settings), _fields(_load("flat").settings)
    return {k for k in mine if mine[k] != flat[k] and not k.startswith("scenario.")}


EXPECTED = {
    "flat": set(),
    "slope-1deg-along": {"world.floor_slope_deg"},
    "slope-2deg-along": {"world.floor_slope_deg"},
    "slope-1deg-across": {"world.floor_slope_deg"},
    "walk-10-steps": {"gait.footsteps_m"},
    "steps-6cm-700ms": {"gait.footsteps_m", "gait.step_s"},
    "steps-9cm-900ms": {"gait.footsteps_m", "gait.step_s"},
    "formation-900mm": {"formation.follower_pose"},
    "drift-15mm": {"gait.footsteps_m"},
    "push-1ns-lateral": {"world.leader.pushes"},
    "fsr-noise-1mm": {"world.zmp_noise_std_m", "world.seed"},
    "stretcher-1kg": {"world.stretcher_mass_kg"},
    "friction-0p6": {"world.friction"},
    "com-heights-2cm": {"world.leader.com_height_m", "world.follower.com_height_m"},
    "turn-90": {"gait.footsteps_m", "gait.goal", "gait.pivot", "gait.stance_width_m", "task.carry"},
    "carry-turn-45": {"gait.footsteps_m", "gait.goal", "gait.stance_width_m", "gait.waypoints"},
    "carry-s-curve": {"gait.footsteps_m", "gait.goal", "gait.stance_width_m", "gait.waypoints"},
    "carry-sideways": {"gait.footsteps_m", "gait.goal", "gait.stance_width_m"},
}
TURNING = ("turn-90", "carry-turn-45", "carry-s-curve", "carry-sideways")  # issue 19's


def test_the_suite_is_the_issues_situations_and_each_file_one_of_them() -> None:
    """One file per situation of issue 17 and per turning walk of issue 19, each changing only
    its facts from flat.toml, none
    setting a robot-side table (the suite's own loader accepts them all)."""
    assert {p.stem for p in SUITE.glob("*.toml")} == set(EXPECTED)
    for name, fields in EXPECTED.items():
        assert differs(name) == fields, name
        assert robot_tables(read_document(SUITE / f"{name}.toml")) == [], name
    assert [e.key for e in load_suite(SUITE, "mujoco")] == sorted(EXPECTED)


@pytest.mark.parametrize("name", TURNING)
def test_the_turning_walks_are_the_scenarios_walks(name: str) -> None:
    """Each turning file plans the very walks of its scenario in scenarios/ (both robots'
    footsteps, headings and timing), on flat.toml's bodies and floor."""
    suite, alone = _load(name), load_scenario(SUITE.parent / f"{name}.toml")
    for role in ("leader", "follower"):
        mine, theirs = suite.gait_of(role), alone.gait_of(role)
        assert mine.footsteps == theirs.footsteps and len(mine.footsteps) >= 10
        assert mine.timing == theirs.timing
    assert suite.settings.task.carry == (name != "turn-90")


def test_flat_is_the_papers_walk_on_a_flat_floor_with_matched_bodies() -> None:
    flat = _load("flat")
    steps = [(s.x_m, s.y_m) for s in flat.leader_gait.footsteps]
    assert steps[:6] == [(0.08 * (i + 1), PAPER_Y[i]) for i in range(6)]
    assert flat.world.floor_slope_deg == (0.0, 0.0) and flat.world.friction == 1.0
    for role in ("leader", "follower"):
        body = flat.body_of(role)
        assert body.com_height_m is None and body.zmp_offset_m == (0.0, 0.0) and not body.pushes
    assert flat.leader_gait.timing.step_s == 0.8 and flat.follower_pose.x_m == 1.0


@pytest.mark.parametrize(
    ("name", "slope"),
    [
        ("slope-1deg-along", (1.0, 0.0)),
        ("slope-2deg-along", (2.0, 0.0)),
        ("slope-1deg-across", (0.0, 1.0)),
    ],
)
def test_the_slopes_rise_as_named(name: str, slope: tuple[float, float]) -> None:
    assert _load(name).world.floor_slope_deg == slope


@pytest.mark.parametrize(
    ("name", "count", "length_m", "step_s"),
    [
        ("walk-10-steps", 10, 0.08, 0.8),
        ("steps-6cm-700ms", 6, 0.06, 0.7),
        ("steps-9cm-900ms", 6, 0.09, 0.9),
    ],
)
def test_the_walks_have_their_steps_and_cadence(
    name: str, count: int, length_m: float, step_s: float
) -> None:
    """The named number of footsteps (then the closing step), each that far ahead of the
    last, alternating ±3 cm, each step that long."""
    gait = _load(name).leader_gait
    steps = gait.footsteps[:count]
    assert len(gait.footsteps) == count + 1  # the closing step
    np.testing.assert_allclose(np.diff([0.0] + [s.x_m for s in steps]), length_m, atol=1e-12)
    assert [s.y_m for s in steps] == PAPER_Y[:count]
    assert gait.timing.step_s == step_s


def test_the_formation_is_0_9_m_and_the_stretcher_still_1_m() -> None:
    scenario = _load("formation-900mm")
    assert scenario.follower_pose.x_m == 0.9 and scenario.formation.position_offset_m[0] == 0.9
    assert scenario.world.stretcher_length_m == 1.0


def test_the_drift_is_1_5_cm_sideways_per_step() -> None:
    """The file's footsteps drift 1.5 cm a step; the walk keeps the left (leading) foot's, and
    moves each right landing out until its sole clears the left one (clear_footsteps)."""
    scenario = _load("drift-15mm")
    given = np.array([y for _, y in scenario.settings.gait.footsteps_m]) - PAPER_Y[:6]
    np.testing.assert_allclose(given, 0.015 * np.arange(1, 7), atol=1e-12)
    walked = np.array([s.y_m for s in scenario.leader_gait.footsteps[:6]]) - PAPER_Y[:6]
    np.testing.assert_allclose(walked[::2], given[::2], atol=1e-12)
    assert np.all(walked[1::2] < given[1::2])


def test_the_push_is_1_ns_lateral_mid_single_support_on_the_left_foot() -> None:
    """1.0 N·s to the leader's left, half way through a single support of the walk (the
    gait's own phase at the push's time), the leader standing on its left foot."""
    scenario = _load("push-1ns-lateral")
    (push,) = scenario.leader_body.pushes
    assert push.impulse_ns == (0.0, 1.0) and not scenario.follower_body.pushes
    gait = scenario.leader_gait
    phase = gait.phase_at(push.time_s)
    assert gait.support_at(push.time_s) == "left"
    middle = (phase.t0_s + phase.t1_s) / 2
    assert push.time_s == pytest.approx(middle, abs=1e-9)
    assert 0 < push.time_s < gait.walk_end_s
    assert Timeline.of(scenario).walk_start_s + push.time_s < Timeline.of(scenario).task_end_s


def test_noise_stretcher_friction_and_com_heights_are_as_named() -> None:
    noise = _load("fsr-noise-1mm").world
    assert noise.zmp_noise_std_m == 0.001
    stretcher = _load("stretcher-1kg")
    assert stretcher.world.stretcher_mass_kg == 1.0 and stretcher.load_share_kg == 0.5
    assert _load("friction-0p6").world.friction == 0.6
    mismatch = _load("com-heights-2cm")
    model = mismatch.model.com_height_m
    assert math.isclose(mismatch.leader_body.com_height_m or 0, model + 0.02)
    assert math.isclose(mismatch.follower_body.com_height_m or 0, model - 0.02)
