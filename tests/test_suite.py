"""`tandem suite`'s tables and verdict: the thresholds, the checks on one scenario's two runs,
the rows it reads from a run's metrics, resuming, and the folder it refuses."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from common.scenario import load_scenario
from deploy.reports.suite_report import check_table
from deploy.suite.runner import COLUMNS, SuiteError, _drop_stale, load_suite, metrics_row
from deploy.suite.thresholds import BOUNDS, PAIR, STRETCHER, ZMP_STEADY, bias_axes, no_worse
from deploy.suite.verdict import RunResult, scenario_checks, scenario_passes

SUITE = Path(__file__).resolve().parent.parent / "scenarios" / "suite"
GOOD = {  # every thresholded metric at half its bound
    **{b.name: b.limit / 2 for b in BOUNDS},
}


def _run(status: str = "ok", **values: float | None) -> RunResult:
    return RunResult(status=status, values={**GOOD, **values})


def _by_label(checks: list[Any], start: str) -> Any:
    (found,) = [c for c in checks if c.label.startswith(start)]
    return found


def test_the_bounds_are_the_papers_figures_and_the_grips_travel() -> None:
    """Figs. 29-31: 4 mm, 20 / 15 mm/s, 0.6 / 0.45 m/s²; the ZMP within 1 cm per robot and
    axis; the internal force the grips' mounts reach at the end of their travel (10 N/m ×
    6 cm = 0.6 N), the tilt 5°."""
    assert [b.limit for b in PAIR] == [0.004, 0.004, 0.02, 0.015, 0.6, 0.45]
    assert [b.limit for b in ZMP_STEADY] == [0.01] * 4
    assert [b.name for b in ZMP_STEADY] == [
        f"{r}_zmp_steady_{a}_m" for r in ("leader", "follower") for a in "xy"
    ]
    assert STRETCHER[0].limit == pytest.approx(0.6) and STRETCHER[1].limit == 5.0
    assert {b.name for b in BOUNDS} <= set(COLUMNS)


def test_every_threshold_is_checked_on_both_laws_and_a_bound_is_inclusive() -> None:
    """Both runs within every bound: every check holds, the scenario passes; the improved run
    exactly at a bound still holds it, 1 µm above it fails it and the scenario."""
    checks = scenario_checks({"improved": _run(), "baseline": _run()})
    assert len(checks) == 2 + len(BOUNDS)
    assert all(c.passed["improved"] and c.passed["baseline"] for c in checks)
    assert scenario_passes(checks)
    at = scenario_checks(
        {"improved": _run(pair_disp_x_m=0.004), "baseline": _run(pair_disp_x_m=0.004)}
    )
    assert scenario_passes(at)
    over = scenario_checks(
        {"improved": _run(pair_disp_x_m=0.004001), "baseline": _run(pair_disp_x_m=0.005)}
    )
    check = _by_label(over, "pair CoM displacement error x")
    assert check.passed == {"improved": False, "baseline": False} and check.no_worse
    assert check.shown == {"improved": "4.00", "baseline": "5.00"}
    assert not scenario_passes(over)


def test_the_improved_law_must_be_no_worse_than_the_baseline() -> None:
    """Within every bound but worse than the baseline by more than 5 % + the tolerance
    (0.2 mm): the scenario fails on that check alone."""
    pair = PAIR[0]
    assert no_worse(0.0031, 0.0030, pair) and no_worse(0.0030 * 1.05 + 2e-4, 0.0030, pair)
    assert not no_worse(0.0030 * 1.05 + 2.01e-4, 0.0030, pair)
    checks = scenario_checks(
        {"improved": _run(pair_disp_y_m=0.0035), "baseline": _run(pair_disp_y_m=0.001)}
    )
    check = _by_label(checks, "pair CoM displacement error y")
    assert check.passed["improved"] and check.no_worse is False and not check.ok
    assert not scenario_passes(checks)
    stretcher = _by_label(checks, "stretcher tilt")
    assert stretcher.no_worse is None  # the stretcher is reported, not compared


def test_a_stop_or_a_fall_fails_the_scenario_and_values_still_show() -> None:
    stopped = RunResult(status="stopped", reason="leader exited 3: ik", values=GOOD)
    checks = scenario_checks({"improved": stopped, "baseline": _run()})
    assert _by_label(checks, "completes").passed["improved"] is False
    assert _by_label(checks, "completes").shown["improved"] == "stopped: leader exited 3: ik"
    assert not scenario_passes(checks)
    fell = RunResult(status="ok", falls="leader@906", values=GOOD)
    fall = _by_label(scenario_checks({"improved": fell, "baseline": None}), "no fall")
    assert fall.passed == {"improved": False, "baseline": None}
    assert fall.shown == {"improved": "leader@906", "baseline": "not run"}
    slipped = RunResult(status="ok", slips="follower@12", values=GOOD)
    assert not _by_label(scenario_checks({"improved": slipped}), "no fall").passed["improved"]
    baseline_fell = scenario_checks({"improved": _run(), "baseline": fell})
    assert scenario_passes(baseline_fell)  # the verdict is the improved law's


def test_a_missing_value_or_law_is_shown_and_not_judged() -> None:
    """The LIPM world has no stretcher; a law not run has no column of values."""
    lipm = _run(stretcher_force_max_n=None, stretcher_tilt_max_deg=None)
    checks = scenario_checks({"improved": lipm, "baseline": None})
    force = _by_label(checks, "stretcher internal force")
    assert force.shown == {"improved": "—", "baseline": "not run"}
    assert force.passed == {"improved": None, "baseline": None}
    assert all(c.no_worse is None for c in checks)
    assert scenario_passes(checks)


def test_a_persistent_bias_is_a_slope_or_an_offset_and_needs_2x() -> None:
    """Slopes bias the axis they rise along (zc·tan 1° ≈ 4.5 mm); flat floors, a CoM off the
    model alone, none. There the baseline's steady-state ZMP error must be ≥ 2× the
    improved's, per robot."""
    assert bias_axes(load_scenario(SUITE / "slope-1deg-along.toml")) == ("x",)
    assert bias_axes(load_scenario(SUITE / "slope-1deg-across.toml")) == ("y",)
    assert bias_axes(load_scenario(SUITE / "com-heights-2cm.toml")) == ()
    assert bias_axes(load_scenario(SUITE / "flat.toml")) == ()
    paper = load_scenario(SUITE.parent / "paper.toml")  # 1.5° along, 0.5° across
    assert bias_axes(paper) == ("x", "y")
    baseline = _run(leader_zmp_steady_x_m=0.009, follower_zmp_steady_x_m=0.006)
    improved = _run(leader_zmp_steady_x_m=0.003, follower_zmp_steady_x_m=0.003)
    checks = scenario_checks({"improved": improved, "baseline": baseline}, ("x",))
    bias = [c for c in checks if c.label.startswith("persistent bias")]
    assert [c.passed["improved"] for c in bias] == [True, True]  # 3.00× and 2.00×
    assert bias[0].label.endswith("= 3.00×") and bias[1].label.endswith("= 2.00×")
    worse = scenario_checks(
        {"improved": improved, "baseline": _run(follower_zmp_steady_x_m=0.0059)}, ("x",)
    )
    assert not scenario_passes(worse)


def test_a_runs_row_takes_each_threshold_from_its_metrics() -> None:
    """metrics.json (deploy/reports/run_report.py's shape) → the columns the checks read."""
    xy = lambda x, y: {"x": x, "y": y}  # noqa: E731
    robot = {"zmp_steady_max_m": xy(0.001, 0.002), "zmp_max_m": xy(0.03, 0.04)}
    metrics = {
        "sim_s": 17.4,
        "results": {
            "baseline": {
                "leader": robot,
                "follower": {**robot, "zmp_steady_max_m": xy(0.003, 0.004)},
                "pair": {
                    "displacement_error_max_m": xy(0.005, 0.006),
                    "velocity_error_max_mps": xy(0.05, 0.02),
                    "acceleration_error_max_mps2": xy(1.6, 0.8),
                },
            }
        },
        "safety": {"falls": {"leader": 906}, "hardware": {"follower": {"slipped_at_tick": 40}}},
        "stretcher": {"held_ticks": 1130, "internal_force_max_n": 0.21, "tilt_max_deg": 2.2},
    }
    row = metrics_row(metrics, "baseline")
    assert row["leader_zmp_steady_y_m"] == 0.002 and row["follower_zmp_steady_x_m"] == 0.003
    assert row["leader_zmp_max_m"] == 0.04
    assert (row["pair_disp_y_m"], row["pair_vel_x_mps"], row["pair_acc_y_mps2"]) == (
        0.006,
        0.05,
        0.8,
    )
    assert row["falls"] == "leader@906" and row["slips"] == "follower@40"
    assert row["stretcher_force_max_n"] == 0.21 and row["stretcher_held_ticks"] == 1130
    assert set(row) <= set(COLUMNS)
    csv_row = {k: str(v) for k, v in row.items()}  # read back from results.csv
    assert RunResult.of_row(csv_row).value("pair_vel_x_mps") == 0.05


def test_the_table_has_a_line_per_check_with_both_laws() -> None:
    checks = scenario_checks({"improved": _run(pair_vel_x_mps=0.05), "baseline": _run()})
    lines = check_table(checks)
    assert len(lines) == 2 + len(checks)
    (velocity,) = [line for line in lines if "velocity error x" in line]
    assert velocity == (
        "| pair CoM velocity error x | ≤ 20 mm/s | 50.00 | **FAIL** | 10.00 | pass | **FAIL** |"
    )


def test_resuming_drops_the_rows_of_a_file_since_changed(tmp_path: Path) -> None:
    path = tmp_path / "results.csv"
    rows = [
        {"run": "a-improved", "scenario": "a", "stamp": "s1", "status": "ok"},
        {"run": "a-baseline", "scenario": "a", "stamp": "s1", "status": "ok"},
        {"run": "b-improved", "scenario": "b", "stamp": "old", "status": "ok"},
        {"run": "c-improved", "scenario": "c", "stamp": "s3", "status": "error"},
        {"run": "d-improved", "scenario": "d", "stamp": "s4", "status": "ok"},
    ]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    _drop_stale(path, {"a": "s1", "b": "new", "c": "s3"})
    with path.open() as handle:
        kept = [row["run"] for row in csv.DictReader(handle)]
    assert kept == ["a-improved", "a-baseline"]  # b changed, c errored, d is gone


def test_a_suite_refuses_robot_tables_and_bad_names_naming_each(tmp_path: Path) -> None:
    flat = SUITE / "flat.toml"
    (tmp_path / "gains.toml").write_text(
        f'[scenario]\nextends = "{flat}"\n[controller]\nqe = 2.0\n'
    )
    (tmp_path / "soft.toml").write_text(f'[scenario]\nextends = "{flat}"\n[stabiliser]\n')
    (tmp_path / "a.b.toml").write_text(flat.read_text())
    (tmp_path / "bad.toml").write_text("[gait]\nfootsteps_m = []\n")
    with pytest.raises(SuiteError) as caught:
        load_suite(tmp_path, "mujoco")
    message = str(caught.value)
    for expected in (
        "gains.toml: [controller]: a suite's scenario states only",
        "soft.toml: [stabiliser]",
        "a.b.toml: a suite file's name is its runs' id",
        "gait.footsteps_m: give at least one footstep",
    ):
        assert expected in message, expected
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(SuiteError, match="holds no scenario"):
        load_suite(empty, "lipm")
    with pytest.raises(SuiteError, match="is not a folder"):
        load_suite(tmp_path / "nowhere", "lipm")


def test_the_lipm_world_refuses_the_push_and_mujoco_nothing() -> None:
    """What the suite shows as refused, without starting a run."""
    lipm = {e.key: e.refused for e in load_suite(SUITE, "lipm")}
    assert [k for k, refused in lipm.items() if refused] == ["push-1ns-lateral"]
    assert lipm["push-1ns-lateral"][0].startswith("world.leader.pushes:")
    stamps = {e.key: e.stamp for e in load_suite(SUITE, "mujoco")}
    assert all(not e.refused for e in load_suite(SUITE, "mujoco"))
    assert stamps != {e.key: e.stamp for e in load_suite(SUITE, "lipm")}  # a stamp per world


def test_the_phases_of_a_walk_follow_its_gait() -> None:
    """flat.toml: 6 footsteps and the closing step, 0.8 s each, 0.2 s of double support first:
    7 landings and 7 lift-offs of 10 ticks (100 ms), the single supports' other 50 ticks,
    the walk's other ticks double support (its own stands included), the task's stands
    outside the walk."""
    from deploy.reports.impacts import PHASES, phases
    from simhost.world import Timeline

    scenario = load_scenario(SUITE / "flat.toml")
    timeline = Timeline.of(scenario)
    ticks = np.arange(timeline.tick(timeline.task_end_s)).astype(float)
    counts = np.bincount(phases(scenario, ticks), minlength=len(PHASES))
    walk = round(scenario.leader_gait.duration_s / timeline.ts_s)
    landing, lift_off, single, double, standing = counts.tolist()
    assert (landing, lift_off, standing) == (70, 70, len(ticks) - walk)
    assert abs(single - 7 * 50) <= 1  # a phase's edge may fall a tick either way (float time)
    assert single + double == walk - 140


def test_the_split_puts_each_error_in_its_phase_true_and_estimated(tmp_path: Path) -> None:
    """A synthetic trace: the follower's true CoM ramps 2 mm at 0.1 m/s inside the walk's
    first landing window, nothing else moves; the leader's estimate has 30 mm/s of x velocity
    through the first single support. The split puts 0.1 m/s (1e-9) in the landing and none
    elsewhere (true), 30 mm/s in single support and lift-off (estimate); every true tick over
    20 mm/s is in a landing."""
    from deploy.reports.impacts import phase_split, phases
    from simhost.world import Timeline

    scenario = load_scenario(SUITE / "flat.toml")
    timeline = Timeline.of(scenario)
    n = timeline.tick(timeline.task_end_s)
    ticks = np.arange(n)
    phase = phases(scenario, ticks.astype(float))
    landing = np.flatnonzero(phase == 0)[:10]  # the first landing's window
    single = np.flatnonzero(phase == 2)[:50]
    offset = np.array(scenario.formation.position_offset_m)
    follower = np.tile(offset, (n, 1))
    ramp = np.clip((ticks - landing[3]) * 0.001, 0.0, 0.002)  # 1 mm a tick over 2 ticks
    follower[:, 0] += ramp
    estimate = np.zeros((n, 3, 2))
    estimate[:, 0] = scenario.follower_pose.to_local(np.tile(offset, (n, 1)))
    leader_estimate = np.zeros((n, 3, 2))
    leader_estimate[single, 1, 0] = 0.03
    np.savez(
        tmp_path / "trace.npz",
        leader_com_world=np.zeros((n, 2)),
        follower_com_world=follower,
        leader_tick=ticks,
        follower_tick=ticks,
        leader_com_estimate_state=leader_estimate,
        follower_com_estimate_state=estimate,
    )
    split = phase_split(tmp_path / "trace.npz", scenario)
    true = split.max[("true", "velocity")]
    assert true[0, 0] == pytest.approx(0.1, abs=1e-9)
    assert np.nanmax(true[1:]) == pytest.approx(0.0, abs=1e-12)
    estimated = split.max[("estimate", "velocity")]
    assert estimated[2, 0] == pytest.approx(0.03, abs=1e-12)
    assert np.nanmax(np.delete(estimated[:, 0], [1, 2])) == pytest.approx(0.0, abs=1e-12)
    assert split.landing_share_over("true", "velocity")[0] == 1.0
    assert np.isnan(split.landing_share_over("true", "velocity")[1])  # none over in y


def test_the_docs_state_the_thresholds_of_thresholds_py() -> None:
    """docs/experiments.md's thresholds table says each bound as deploy/suite/thresholds.py
    has it (the numbers live there; the docs repeat them)."""
    from deploy.suite.thresholds import BIAS_RATIO, NO_WORSE_SHARE

    docs = (SUITE.parent.parent / "docs" / "experiments.md").read_text()
    table = docs.split("## Thresholds", 1)[1].split("\n## ", 1)[0]
    velocity, acceleration = PAIR[2:4], PAIR[4:6]
    for text in (
        f"| ≤ {ZMP_STEADY[0].limit * 1e3:g} mm |",
        f"| ≤ {PAIR[0].limit * 1e3:g} mm |",
        f"| ≤ {velocity[0].limit * 1e3:g} / {velocity[1].limit * 1e3:g} mm/s |",
        f"| ≤ {acceleration[0].limit:g} / {acceleration[1].limit:g} m/s² |",
        f"| ≤ {STRETCHER[0].limit:g} N |",
        f"| ≤ {STRETCHER[1].limit:g}° |",
        f"improved ≤ {1 + NO_WORSE_SHARE:g} × baseline + {PAIR[0].tolerance * 1e3:g} mm",
        f"baseline ≥ {BIAS_RATIO:g} × improved",
    ):
        assert text in table, text
