"""A distributed run's metrics document and the live progress line."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

from deploy.progress import ProgressView
from deploy.reports.run_report import exit_status, run_metrics, write_report

ZMP = {"zmp_max_m": {"x": 0.01, "y": 0.0}, "zmp_rms_m": {"x": 0.0, "y": 0.0}}
WORLD: dict[str, Any] = {
    "scenario": "paper-4.3",
    "sim_s": 17.4,
    "pair": {"displacement_error_max_m": {"x": 0.002, "y": 0.001}},
    "leader": ZMP,
    "follower": ZMP,
    "robots": {"leader": {"fell_at_tick": 812}, "follower": {"fell_at_tick": None}},
    "rejected_messages": {"tandem/r/leader/cmd": {"bad tag": 2}},
}


def test_metrics_have_the_offline_shape_plus_network_and_safety() -> None:
    follower = {"status": 3, "reason": "peer silent", "stop_tick": 900, "link": {"sent": 5}}
    metrics = run_metrics("r", "mujoco", "improved", WORLD, {"leader": None, "follower": follower})
    assert set(metrics["results"]["improved"]) == {"leader", "follower", "pair"}
    assert metrics["network"]["leader_to_follower"] == {"sent": 5}
    assert metrics["network"]["follower_to_leader"] is None
    assert metrics["network"]["rejected_messages"]["simhost"] == {
        "tandem/r/leader/cmd": {"bad tag": 2}
    }
    assert metrics["safety"]["leader"]["status"] is None  # it said nothing: not made up
    assert metrics["safety"]["follower"]["stop_reason"] == "peer silent"
    assert metrics["safety"]["falls"] == {"leader": 812}


def test_a_live_run_says_what_each_stream_to_the_viewer_passed_on_and_dropped(
    tmp_path: Path,
) -> None:
    """Each process's live stream (the world's in its metrics, a robot's in its summary) is
    in metrics.json and report.md; a saved run has no such section."""
    url = "rerun+http://127.0.0.1:9876/proxy"
    world = {**WORLD, "recording": {"simhost_live": {"url": url, "batches": 9, "dropped": 3}}}
    leader = {"status": 0, "viewer": {"url": url, "batches": 7, "dropped": 0}}
    metrics = run_metrics("r", "lipm", "improved", world, {"leader": leader, "follower": None})
    assert metrics["viewer"] == {
        "simhost": {"url": url, "batches": 9, "dropped": 3},
        "leader": {"url": url, "batches": 7, "dropped": 0},
    }
    text = write_report(metrics, [], "tandem demo", tmp_path / "report.md").read_text()
    assert f"- simhost → {url}: 9 batches streamed, 3 dropped" in text
    assert "viewer" not in run_metrics("r", "lipm", "improved", WORLD, {})


def test_a_world_that_ended_before_the_run_gives_no_results_but_says_why() -> None:
    world = {"scenario": "s", "ticks": 1, "sim_s": 0.01, "error": "the run ended before it began"}
    metrics = run_metrics("r", "lipm", "improved", world, {})
    assert metrics["results"] == {} and metrics["error"] == world["error"]


def test_the_progress_line_follows_the_plan_and_the_errors() -> None:
    out = io.StringIO()
    view = ProgressView(out, interactive=False)
    view.on_event("leader", {"event": "plan", "actions": ["stand", "grasp", "lift", "walk"]})
    view.on_event("leader", {"event": "action", "command": "stand"})
    progress = {
        "event": "progress",
        "sim_s": 8.0,
        "task_end_s": 16.0,
        "pair_error_m": [0.001, 0.0005],
        "pair_error_max_m": [0.002, 0.001],
        "zmp_error_m": {"leader": [0.0004, 0.0], "follower": [0.0, 0.0006]},
    }
    view.on_event("simhost", progress)
    view.on_event("leader", {"event": "action", "command": "grasp"})
    line = out.getvalue().splitlines()[-1]
    assert "2/4 grasp" in line and "t   8.0/16.0 s" in line
    assert "ZMP err L  0.40 mm" in line and "pair  1.00 mm (max 2.00)" in line
    assert "############" in line  # half of the bar
    view.on_event("follower", {"event": "stopping", "tick": 5, "reason": "leader silent"})
    assert "follower STOPPING at tick 5: leader silent" in out.getvalue()


def test_a_carried_stretcher_goes_into_the_metrics_and_the_report(tmp_path: Any) -> None:
    """A world that carries the stretcher: its `stretcher` and `support` reach metrics.json
    as they are, and report.md has a stretcher section with the tilt, forces and where it
    ended; a world without one (LIPM) has neither."""
    from deploy.reports.run_report import stretcher_lines

    stretcher = {
        "held_ticks": 1130,
        "final_miss_m": {"x": 0.003, "y": -0.004},
        "final_height_m": 0.0,
        "final_tilt_deg": 0.01,
        "tilt_max_deg": 1.16,
        "internal_force_max_n": 0.45,
        "hand_force_max_n": 1.41,
        "lift_max_m": 0.033,
    }
    support = {"leader": {"zmp_outside_ticks": 0, "zmp_min_margin_m": 0.0166}}
    world = {**WORLD, "stretcher": stretcher, "support": support}
    metrics = run_metrics("r", "mujoco", "improved", world, {})
    assert metrics["stretcher"] == stretcher and metrics["support"] == support
    text = "\n".join(stretcher_lines(metrics))
    assert "tilt max 1.16°" in text and "ends 5.0 mm from its place" in text
    assert "outside the soles' support 0 ticks, smallest margin 16.6 mm" in text
    assert "stretcher" not in run_metrics("r", "lipm", "improved", WORLD, {})


def test_the_table_skips_what_no_run_measured_and_dashes_what_one_did_not() -> None:
    """A run that stopped before any single support has no mid-single-support figure: the
    table shows "—" for it beside a run that has one, and drops the row when none has."""
    from deploy.reports.report import format_table

    xy = {"x": 0.001, "y": 0.002}
    walked = {"zmp_max_m": xy, "zmp_mid_single_support_max_m": xy}
    stopped = {"zmp_max_m": xy}
    both = {"a": {"leader": walked}, "b": {"leader": stopped}}
    table = format_table({"scenario": "s", "results": both})
    mid = next(line for line in table.splitlines() if "mid-SS" in line)
    assert mid.split()[-2:] == ["—", "—"] and "1.000" in mid
    alone = format_table({"scenario": "s", "results": {"b": {"leader": stopped}}})
    assert "mid-SS" not in alone and "ZMP error max" in alone


def test_a_process_killed_by_a_signal_is_reported_as_that_signal() -> None:
    """No summary and exit code −9: the status reads SIGKILL; a reported status stands."""
    metrics = run_metrics("r", "lipm", "improved", WORLD, {"leader": None}, {"leader": -9})
    assert metrics["safety"]["leader"]["status"] == "SIGKILL"
    assert exit_status(3, 3) == 3 and exit_status(None, 0) == 0 and exit_status(None, None) is None
