"""Scenario files: the paper's values load; bad files are refused naming the file and field."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from common.control.gait import Foot
from common.errors import ScenarioError
from common.scenario import Scenario, load_scenario

from .conftest import PAPER_FOOTSTEPS, PAPER_SCENARIO


def test_paper_scenario_holds_section_4_3(paper: Scenario) -> None:
    """Leader at (0, 0), follower at (1 m, 0) facing it, the paper's ZMP list, zc 0.26, Ts 10 ms."""
    assert paper.model.ts_s == 0.01
    assert paper.model.com_height_m == pytest.approx(0.26)
    assert (paper.follower_pose.x_m, paper.follower_pose.y_m) == (1.0, 0.0)
    assert paper.follower_pose.theta_rad == pytest.approx(math.pi)
    given = [(s.x_m, s.y_m) for s in paper.leader_gait.given_footsteps]
    assert given == PAPER_FOOTSTEPS
    assert [s.foot for s in paper.leader_gait.given_footsteps][:2] == [Foot.LEFT, Foot.RIGHT]
    assert paper.leader_gait.start_zmp_m.tolist() == [0.0, 0.0]
    assert not paper.stabiliser_on and paper.stabiliser.observer_pole == pytest.approx(0.98)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def _edited(old: str, new: str) -> str:
    text = PAPER_SCENARIO.read_text()
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("ts_s = 0.01", "ts_s = -0.01", "model.ts_s: must be > 0"),
        ("ts_s = 0.01", 'ts_s = "fast"', "model.ts_s: expected a number"),
        ("ts_s = 0.01", "", "model.ts_s: missing"),
        ("qe = 1.0", "qe = 1.0\nqf = 2.0", "controller.qf: unknown field"),
        ('loop = "closed"', 'loop = "half"', "controller.loop: must be one of open, closed"),
        ("[0.08, 0.03], [0.16, -0.03]", "[0.08, -0.03], [0.16, -0.03]", "gait.footsteps_m[0]"),
        ("[0.08, 0.03],", "[0.08],", "gait.footsteps_m: point 0"),
        (
            "follower_pose = [1.0, 0.0, 180.0]",
            "follower_pose = [1.0, 0.0]",
            "formation.follower_pose",
        ),
        ("com_height_m = 0.28", "com_height_m = nan", "plant.leader.com_height_m"),
        ("seed = 1", "seed = 1.5", "plant.seed: expected an integer"),
        ("[metrics]", "[metric]", "metric: unknown field"),
        ("enabled = false", "enabled = 0", "stabiliser.enabled: expected true or false"),
        ("com_leak_s = 1.0", "com_leak_s = 0.0", "stabiliser.com_leak_s: must be > 0"),
        ("gyro_damping_s = 0.03", "gyro_damping_s = -1.0", "stabiliser.gyro_damping_s: must be"),
        ("swing_level = 0.5", "swing_level = 2.0", "stabiliser.swing_level: must lie in"),
        ("observer_pole = 0.98", "observer_pole = 1.0", "stabiliser.observer_pole: must lie"),
        (
            "cumulative_error_y_share = 0.1",
            "cumulative_error_y_share = 1.5",
            "stabiliser.cumulative_error_y_share: must lie",
        ),
        ("swing_level = 0.5", "swing_level = 0.5\nswing = 1.0", "stabiliser.swing: unknown field"),
        (
            "[metrics]",
            "[safety]\npeer_wait_s = 2.5\n[metrics]",
            "safety: peer_wait_s < command_timeout_s < sensor_timeout_s",
        ),
    ],
)
def test_bad_field_is_named_with_the_file(tmp_path: Path, old: str, new: str, field: str) -> None:
    path = _write(tmp_path, _edited(old, new))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert str(path) in message
    assert field in message


def test_every_problem_is_listed_at_once(tmp_path: Path) -> None:
    text = _edited("ts_s = 0.01", "ts_s = 0").replace("qe = 1.0", "qe = -1")
    with pytest.raises(ScenarioError) as caught:
        load_scenario(_write(tmp_path, text))
    assert len(caught.value.problems) == 2


def test_unreadable_and_malformed_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read the file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "[model\nts_s = "))


def test_offline_command_reports_a_bad_scenario_and_exits_2(tmp_path: Path) -> None:
    """One clear line on stderr naming file and field; exit status 2; nothing on stdout."""
    path = _write(tmp_path, _edited("ts_s = 0.01", "ts_s = 0"))
    out = subprocess.run(
        [sys.executable, "-m", "deploy.cli", "offline", str(path), "--json"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert out.stdout == ""
    assert str(path) in out.stderr and "model.ts_s" in out.stderr
