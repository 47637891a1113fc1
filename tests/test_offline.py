"""`tandem offline` on the paper's scenario: JSON shape, the paper's figures met, plots written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from common.control.gains import ControllerKind
from common.scenario import Scenario
from deploy.offline import run_offline

from .conftest import PAPER_SCENARIO

AXIS_KEYS = {"x", "y"}
ROBOT_KEYS = {
    "zmp_max_m",
    "zmp_rms_m",
    "zmp_steady_max_m",
    "zmp_mid_single_support_max_m",
    "zmp_mid_single_support_rms_m",
}
PAIR_KEYS = {"displacement_error_max_m", "velocity_error_max_mps", "acceleration_error_max_mps2"}


@pytest.fixture(scope="module")
def report() -> dict[str, Any]:
    out = subprocess.run(
        [sys.executable, "-m", "deploy.cli", "offline", str(PAPER_SCENARIO), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)


def test_json_has_exactly_the_documented_shape(report: dict[str, Any]) -> None:
    assert set(report) == {"scenario", "results"}
    assert report["scenario"] == "paper-4.3"
    assert set(report["results"]) == {"baseline", "improved"}
    for metrics in report["results"].values():
        assert set(metrics) == {"leader", "follower", "pair"}
        for robot in ("leader", "follower"):
            assert set(metrics[robot]) == ROBOT_KEYS
            for values in metrics[robot].values():
                assert set(values) == AXIS_KEYS
                assert all(isinstance(v, float) for v in values.values())
        assert set(metrics["pair"]) == PAIR_KEYS
        for values in metrics["pair"].values():
            assert set(values) == AXIS_KEYS


def test_improved_controller_is_at_least_as_good_as_the_paper(report: dict[str, Any]) -> None:
    """Sec. 4.3 / Figs. 15, 29-31: steady ZMP ≤ 0.01 m; pair ≤ 4 mm (X), 0.02 / 0.015 m/s,
    0.6 / 0.45 m/s², under the mismatch documented in docs/control.md."""
    improved = report["results"]["improved"]
    for robot in ("leader", "follower"):
        for axis in AXIS_KEYS:
            assert improved[robot]["zmp_steady_max_m"][axis] <= 0.01
    pair = improved["pair"]
    assert pair["displacement_error_max_m"]["x"] <= 0.004
    assert pair["velocity_error_max_mps"]["x"] <= 0.02
    assert pair["velocity_error_max_mps"]["y"] <= 0.015
    assert pair["acceleration_error_max_mps2"]["x"] <= 0.6
    assert pair["acceleration_error_max_mps2"]["y"] <= 0.45


def test_baseline_is_measurably_worse(report: dict[str, Any]) -> None:
    """The baseline keeps the slope's ZMP offset (mm, not µm) and the pair drifts apart."""
    base, improved = report["results"]["baseline"], report["results"]["improved"]
    for robot in ("leader", "follower"):
        assert base[robot]["zmp_steady_max_m"]["x"] > 10 * improved[robot]["zmp_steady_max_m"]["x"]
        assert base[robot]["zmp_steady_max_m"]["x"] > 0.005
        assert base[robot]["zmp_rms_m"]["x"] > 2 * improved[robot]["zmp_rms_m"]["x"]
    assert (
        base["pair"]["displacement_error_max_m"]["x"]
        > 2 * improved["pair"]["displacement_error_max_m"]["x"]
    )
    assert base["pair"]["displacement_error_max_m"]["x"] > 0.004


def test_same_scenario_gives_identical_traces(paper: Scenario) -> None:
    a = run_offline(paper, ControllerKind.IMPROVED)
    b = run_offline(paper, ControllerKind.IMPROVED)
    np.testing.assert_array_equal(a.leader.com_state, b.leader.com_state)
    np.testing.assert_array_equal(a.follower.measured_zmp_m, b.follower.measured_zmp_m)


@pytest.mark.slow  # over 5 s: outside the fast set
def test_plots_reproduce_the_paper_figure_set(tmp_path: Path) -> None:
    """--plots writes one PNG per paper figure 11-31 (21 files), each a real image."""
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "deploy.cli",
            "offline",
            str(PAPER_SCENARIO),
            "--plots",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "baseline X" in out.stdout
    files = sorted(tmp_path.glob("fig*.png"))
    numbers = sorted({int(f.name[3:5]) for f in files})
    assert numbers == list(range(11, 32))
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 10_000
