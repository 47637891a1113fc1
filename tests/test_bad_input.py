"""Bad input is refused with a clear error naming the file and the field (no traceback): nan
and infinity, files that are not text, an `extends` of a directory, bounds NAO and its world
set (docs/nao.md), and the command line's bad paths and key files."""

from __future__ import annotations

from pathlib import Path

import pytest

from common.errors import ScenarioError
from common.scenario import load_scenario
from deploy.cli import main

from .conftest import ROOT

MINIMAL = "[gait]\nfootsteps_m = [[0.08, 0.03], [0.16, -0.03]]\n"


def _refused(tmp_path: Path, text: str, name: str = "bad.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert str(path) in message
    return message


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("[gait]\nfootsteps_m = [[nan, 0.03]]\n", "gait.footsteps_m: must be a finite number"),
        ("[gait]\nfootsteps_m = [[inf, 0.03]]\n", "gait.footsteps_m: must be a finite number"),
        ("[gait]\ngoal = [nan, 0.0, 0.0]\n", "gait.goal: must be a finite number (at [0])"),
        (MINIMAL + "[formation]\nfollower_pose = [nan, 0.0, 180.0]\n", "formation.follower_pose"),
        (MINIMAL + "[formation]\nvelocity_offset_mps = nan\n", "formation.velocity_offset_mps"),
        (MINIMAL + "[world]\nfloor_slope_deg = [inf, 0.0]\n", "world.floor_slope_deg: must be"),
        (MINIMAL + "[task]\nlead_s = inf\n", "task.lead_s: must be a finite number"),
        (
            MINIMAL + "[world.leader]\npushes = [{time_s = nan, impulse_ns = [1.0, 0.0]}]\n",
            "world.leader.pushes: must be a finite number (at [0].time_s)",
        ),
        (
            "[gait]\nfootsteps_m = [[0.08, 0.03]]\nstart_zmp_m = [-inf, 0.0]\n",
            "gait.start_zmp_m: must be a finite number",
        ),
    ],
)
def test_nan_and_infinity_are_refused_naming_the_field(
    tmp_path: Path, text: str, field: str
) -> None:
    """A nan or an infinity anywhere is named where it is, not a traceback nor a run."""
    assert field in _refused(tmp_path, text)


def test_a_file_that_is_not_text_is_refused(tmp_path: Path) -> None:
    """Binary garbage, read itself or as the file a scenario extends, is named as not UTF-8."""
    garbage = tmp_path / "garbage.toml"
    garbage.write_bytes(bytes(range(128, 256)))
    child = tmp_path / "child.toml"
    child.write_text('[scenario]\nextends = "garbage.toml"\n' + MINIMAL)
    for path in (garbage, child):
        with pytest.raises(ScenarioError, match="not UTF-8") as caught:
            load_scenario(path)
        assert str(garbage) in str(caught.value)


def test_extends_of_a_directory_names_the_field(tmp_path: Path) -> None:
    """`extends = "."` names scenario.extends and the directory, in the file that says it."""
    message = _refused(tmp_path, '[scenario]\nextends = "."\n' + MINIMAL)
    assert "scenario.extends:" in message and "is a directory" in message


PUSH = "[world.leader]\npushes = [{{time_s = {t}, impulse_ns = [1.0, 0.0]}}]\n"


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("[gait]\ngoal = [0.3, 0.0, 720.0]\n", "gait.goal: a heading must lie in -180 … 180°"),
        (
            "[gait]\nfootsteps_m = [[0.08, 0.03, 720.0]]\n",
            "gait.footsteps_m[0]: a heading must lie in -180 … 180°",
        ),
        (MINIMAL + "[formation]\nfollower_pose = [1.0, 0.0, 540.0]\n", "formation.follower_pose"),
        ("[gait]\ngoal = [10.0, 0.0, 0.0]\n", "gait.goal: no lockstep walk"),
        (MINIMAL.replace("]]\n", "]]\nstance_width_m = 5.0\n"), "gait.stance_width_m: the ankles"),
        (MINIMAL.replace("]]\n", "]]\nmax_separation_m = 1.0\n"), "gait.max_separation_m: NAO's"),
        (MINIMAL.replace("]]\n", "]]\nswing_height_m = 0.5\n"), "gait.swing_height_m: NAO's"),
        (MINIMAL + "[world]\nfloor_slope_deg = [45.0, 0.0]\n", "at most 22.8° (AnkleRoll's"),
        (MINIMAL + "[world]\nfloor_slope_deg = [0.0, 135.0]\n", "the floor tilts 90.0°"),
        (MINIMAL + "[world]\nfloor_slope_deg = [17.0, 17.0]\n", "the floor tilts 23.4°"),
        (MINIMAL + "[world]\nzmp_noise_std_m = 1.0\n", "world.zmp_noise_std_m: an FSR centre"),
        (MINIMAL + "[formation]\nfollower_pose = [0.0, 0.0, 180.0]\n", "their soles overlap"),
        (MINIMAL + "[formation]\noffset_m = [-0.1, 0.0]\n", "formation.offset_m: the robots"),
        (
            "[gait]\nfootsteps_m = [[5.0, 0.03], [5.08, -0.03]]\n",
            "gait.footsteps_m: the leader's step 0 (left) puts the ankles 5.001 m apart",
        ),
        ("[gait]\nfootsteps_m = [[0.08, 3.0]]\n", "the leader's step 0 (left) puts the ankles"),
        (
            "[gait]\nfootsteps_m = [[0.08, 0.2], [0.16, -0.03]]\n",
            "the leader's step 0 (left) puts the ankles 0.250 m apart sideways; NAO's feet",
        ),
        (MINIMAL + "[model]\nts_s = 1e-9\n", "model.ts_s: NAO's DCM cycle is 0.01 s"),
        (MINIMAL + "[model]\ncom_height_m = 10.0\n", "model.com_height_m: NAO's CoM is at most"),
        (MINIMAL + "[model]\nts_s = 10.0\n", "controller.preview_s: preview 1.6 s is shorter"),
        (MINIMAL + "[controller]\npreview_s = 1e6\n", "controller.preview_s: 1000000.0 s looks"),
        (MINIMAL + "[task]\nlead_s = 1e9\n", "task: the plan lasts 1000000011 s"),
        (MINIMAL.replace("]]\n", "]]\nstep_s = 1e9\n"), "NAO's battery lasts 5400 s"),
        (MINIMAL + "[safety]\ndeadline_ticks = 1000000000\n", "safety.deadline_ticks: 10000"),
        (
            MINIMAL + "[safety]\nmax_age_ticks = 161\n",
            "longer than a stride (2 gait.step_s = 1.6 s)",
        ),
        (MINIMAL + PUSH.format(t=-100.0), "world.leader.pushes[0].time_s: the run spans -5.10"),
        (MINIMAL + PUSH.format(t=1000.0), "world.leader.pushes[0].time_s: the run spans"),
    ],
)
def test_what_nao_and_its_world_cannot_do_is_refused(tmp_path: Path, text: str, field: str) -> None:
    """A bound from docs/nao.md (or the run's own span) broken is named with what is allowed."""
    assert field in _refused(tmp_path, text)


def test_the_bounds_hold_every_shipped_scenario() -> None:
    """The shipped scenarios stay within the bounds (the suite's slopes, noise, formation)."""
    for path in sorted((ROOT / "scenarios").rglob("*.toml")):
        load_scenario(path)


@pytest.mark.parametrize(
    "argv",
    [
        ["demo", "--delay", "nan"],
        ["demo", "--delay", "-1"],
        ["demo", "--loss", "2"],
        ["demo", "--burst", "0.5"],
        ["demo", "--timeout-s", "-1"],
        ["follower", "s.toml", "--jitter", "inf"],
        ["simhost", "s.toml", "--max-sim-s", "-5"],
        ["simhost", "s.toml", "--friction", "0"],
        ["suite", "--timeout-s", "0"],
        ["echo", "leader/state", "--count", "-1"],
        ["topics", "--duration", "nan"],
        ["gains", "--preview", "nan"],
        ["gains", "--zc", "-0.26"],
    ],
)
def test_bad_numbers_on_the_command_line_stop_it_before_anything_starts(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    """A negative, out-of-range or non-finite number is argparse's error (exit 2, the option
    named): no process is started to fail later (a demo's leader waited 39 s for its ack)."""
    with pytest.raises(SystemExit) as caught:
        main(argv)
    assert caught.value.code == 2
    assert f"argument {argv[-2]}" in capsys.readouterr().err


def test_a_key_file_that_is_not_text_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Binary garbage as --key is not a run key (exit 2), not a UnicodeDecodeError."""
    key = tmp_path / "garbage.key"
    key.write_bytes(bytes(range(128, 256)))
    assert main(["topics", "--key", str(key), "--duration", "1"]) == 2
    assert f"{key} is not a run key: it is not text" in capsys.readouterr().err


def test_a_path_that_cannot_be_a_folder_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A file given where a folder goes (offline's --plots) is named with the reason, exit 2."""
    scenario, taken = tmp_path / "s.toml", tmp_path / "taken"
    scenario.write_text(MINIMAL)
    taken.write_text("")
    assert main(["offline", str(scenario), "--plots", str(taken)]) == 2
    assert f"{taken}: File exists" in capsys.readouterr().err


def test_figures_of_a_half_written_run_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A run cut short mid-write (metrics.json not whole) is named, exit 2."""
    (tmp_path / "metrics.json").write_text('{"scenario_file":')
    assert main(["figures", str(tmp_path)]) == 2
    assert "metrics.json is not whole JSON" in capsys.readouterr().err


def test_figures_of_metrics_without_a_runs_fields_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """metrics.json that is JSON but not a finished run's is named, exit 2 (not a KeyError)."""
    scenario = tmp_path / "s.toml"
    scenario.write_text(MINIMAL)
    (tmp_path / "metrics.json").write_text(f'{{"scenario_file": "{scenario}"}}')
    assert main(["figures", str(tmp_path)]) == 2
    assert "has no 'network': not a finished run's metrics" in capsys.readouterr().err


def test_a_run_id_its_processes_refuse_makes_no_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--run ../x` is refused before the demo makes a folder outside --runs-dir."""
    runs = tmp_path / "runs"
    argv = ["demo", "--world", "lipm", "--run", "../x", "--runs-dir", str(runs)]
    assert main(argv) == 2
    assert "run id '../x' must be" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not runs.exists()
