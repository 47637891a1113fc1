"""Scenario files: the paper's values load; defaults live in the schema and in the docs alike;
`extends` amends a file; bad files are refused naming the file and every field at fault."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import typing
from pathlib import Path

import msgspec
import pytest

from common.control.gait import Foot
from common.errors import ScenarioError
from common.scenario import Scenario, load_scenario, schema
from common.scenario.validate import table_type

from .conftest import PAPER_FOOTSTEPS, PAPER_SCENARIO, ROOT

MINIMAL = "[gait]\nfootsteps_m = [[0.08, 0.03], [0.16, -0.03]]\n"


def test_paper_scenario_holds_section_4_3(paper: Scenario) -> None:
    """Leader at (0, 0), follower at (1 m, 0) facing it, the paper's ZMP list, zc 0.26, Ts 10 ms;
    the stabiliser on (the schema's default: the robots are physical)."""
    assert paper.model.ts_s == 0.01
    assert paper.model.com_height_m == pytest.approx(0.26)
    assert (paper.follower_pose.x_m, paper.follower_pose.y_m) == (1.0, 0.0)
    assert paper.follower_pose.theta_rad == pytest.approx(math.pi)
    given = [(s.x_m, s.y_m) for s in paper.leader_gait.given_footsteps]
    assert given == PAPER_FOOTSTEPS
    assert [s.foot for s in paper.leader_gait.given_footsteps][:2] == [Foot.LEFT, Foot.RIGHT]
    assert paper.leader_gait.start_zmp_m.tolist() == [0.0, 0.0]
    assert paper.stabiliser_on
    assert paper.world.floor_slope_deg == (1.5, 0.5)
    assert paper.leader_body.com_height_m == 0.28
    assert paper.load_share_kg == pytest.approx(0.25)


def _write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("[model]\nts_s = -0.01\n", "model.ts_s: expected float > 0.0"),
        ('[model]\nts_s = "fast"\n', "model.ts_s: expected float, got str"),
        ("[controller]\nqf = 2.0\n", "controller.qf: unknown field"),
        ('[controller]\nloop = "half"\n', "controller.loop: must be one of open, closed"),
        ("[formation]\nfollower_pose = [1.0, 0.0]\n", "formation.follower_pose"),
        ("[world.leader]\ncom_height_m = nan\n", "world.leader.com_height_m"),
        ("[world]\nseed = 1.5\n", "world.seed: expected int, got float"),
        ("[world]\ncamera_hz = 31.0\n", "world.camera_hz: expected float <= 30.0"),
        ("[metric]\n", "metric: unknown field"),
        ("[stabiliser]\nenabled = 0\n", "stabiliser.enabled: expected bool, got int"),
        ("[stabiliser]\ncom_leak_s = 0.0\n", "stabiliser.com_leak_s: expected float > 0.0"),
        ("[feedforward]\nswing_level = 2.0\n", "feedforward.swing_level: expected float <= 1.0"),
        ("[estimator]\nobserver_pole = 1.0\n", "estimator.observer_pole: expected float <= 0.99"),
        ("[network.leader_to_follower]\nloss = 2\n", "network.leader_to_follower.loss"),
        ("[world.follower]\npushes = [{time_s = 1.0}]\n", "world.follower.pushes"),
        ("[safety]\npeer_wait_s = 2.5\n", "safety: peer_wait_s < command_timeout_s"),
    ],
)
def test_bad_field_is_named_with_the_file(tmp_path: Path, text: str, field: str) -> None:
    """Each bad value is refused with the file's path and the field's table.name."""
    path = _write(tmp_path, MINIMAL + text)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert str(path) in message
    assert field in message


def test_a_footstep_on_the_wrong_side_is_named(tmp_path: Path) -> None:
    """The left foot cannot land right of the support point."""
    path = _write(tmp_path, "[gait]\nfootsteps_m = [[0.08, -0.03]]\n")
    with pytest.raises(ScenarioError, match=r"gait.footsteps_m\[0\]: the left foot"):
        load_scenario(path)


def test_every_problem_is_listed_at_once(tmp_path: Path) -> None:
    """Three bad fields in three tables: three problems in one error."""
    text = MINIMAL + "[model]\nts_s = 0\n[controller]\nqe = -1\n[world]\nfriction = 0\n"
    with pytest.raises(ScenarioError) as caught:
        load_scenario(_write(tmp_path, text))
    assert len(caught.value.problems) == 3


def test_unreadable_and_malformed_files(tmp_path: Path) -> None:
    """A missing file and broken TOML each get their own clear message."""
    with pytest.raises(ScenarioError, match="cannot read the file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "[model\nts_s = "))


def test_extends_amends_a_file_table_by_table(tmp_path: Path) -> None:
    """A file extending paper.toml keeps what it does not say, replaces what it does (a list
    whole, a table field by field), and has its own name."""
    (tmp_path / "paper.toml").write_text(PAPER_SCENARIO.read_text())
    child = _write(
        tmp_path,
        '[scenario]\nextends = "paper.toml"\n[world]\nfriction = 0.6\n'
        "[gait]\nfootsteps_m = [[0.06, 0.03]]\n",
        "child.toml",
    )
    scenario = load_scenario(child)
    assert scenario.name == "child"
    assert scenario.world.friction == 0.6
    assert scenario.world.floor_slope_deg == (1.5, 0.5)  # the base's, kept
    assert [(s.x_m, s.y_m) for s in scenario.leader_gait.given_footsteps] == [(0.06, 0.03)]
    assert scenario.settings.scenario.extends is None


def test_extends_refuses_a_cycle_and_a_missing_base(tmp_path: Path) -> None:
    """a → b → a is named as a cycle; a base that does not exist is named."""
    _write(tmp_path, '[scenario]\nextends = "b.toml"\n' + MINIMAL, "a.toml")
    _write(tmp_path, '[scenario]\nextends = "a.toml"\n', "b.toml")
    with pytest.raises(ScenarioError, match="a cycle"):
        load_scenario(tmp_path / "a.toml")
    with pytest.raises(ScenarioError, match="no file"):
        load_scenario(_write(tmp_path, '[scenario]\nextends = "none.toml"\n', "c.toml"))


def test_offline_command_reports_a_bad_scenario_and_exits_2(tmp_path: Path) -> None:
    """One clear line on stderr naming file and field; exit status 2; nothing on stdout."""
    path = _write(tmp_path, MINIMAL + "[model]\nts_s = 0\n")
    out = subprocess.run(
        [sys.executable, "-m", "deploy.cli", "offline", str(path), "--json"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert out.stdout == ""
    assert str(path) in out.stderr and "model.ts_s" in out.stderr


def _doc_tables() -> dict[str, dict[str, str]]:
    """docs/scenarios.md's field tables: `[table]` heading → field → default column."""
    tables: dict[str, dict[str, str]] = {}
    current: dict[str, str] | None = None
    for line in (ROOT / "docs" / "scenarios.md").read_text().splitlines():
        heading = re.match(r"^## `\[([a-z_.<>]+)\]`", line)
        if heading:
            current = tables.setdefault(heading.group(1), {})
            continue
        if line.startswith("#"):  # any other heading ends the table's section
            current = None
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if current is not None and len(cells) >= 4 and cells[0].startswith("`"):
            for name in re.findall(r"`([a-z_0-9]+)`", cells[0]):
                current[name] = cells[2]
    return tables


def _schema_tables() -> dict[str, type[schema.Table]]:
    """Every table of the schema by its TOML name."""
    out: dict[str, type[schema.Table]] = {}

    def walk(kind: type[schema.Table], prefix: str) -> None:
        hints = typing.get_type_hints(kind)
        for field in msgspec.structs.fields(kind):
            table = table_type(hints[field.name])
            if table is not None:
                name = (
                    f"{prefix}<link>" if table is schema.LinkSettings else f"{prefix}{field.name}"
                )
                out.setdefault(name, table)
                walk(table, f"{name}.")

    walk(schema.ScenarioFile, "")
    out["world.<robot>"] = schema.BodySettings
    for name in ("world.leader", "world.follower", "network"):  # [network] holds only links
        out.pop(name, None)
    return out


def test_the_docs_name_every_field_with_the_schemas_default() -> None:
    """docs/scenarios.md has a table per schema table, a row per field, and each row's default
    is the schema's (numbers compared as numbers)."""
    docs = _doc_tables()
    for name, kind in _schema_tables().items():
        assert name in docs, f"docs/scenarios.md has no [{name}] table"
        documented = docs[name]
        names = {field.name for field in msgspec.structs.fields(kind)}
        assert set(documented) <= names, f"[{name}] documents {set(documented) - names}"
        for field in msgspec.structs.fields(kind):
            if table_type(typing.get_type_hints(kind)[field.name]) is not None:
                continue
            assert field.name in documented, f"[{name}] {field.name} is not documented"
            if field.required:
                assert documented[field.name] == "required", f"[{name}] {field.name}"
                continue
            default = field.default if field.default_factory is msgspec.NODEFAULT else []
            shown = documented[field.name]
            assert _same_default(shown, default), f"[{name}] {field.name}: {shown} vs {default}"


def _same_default(shown: str, default: object) -> bool:
    """A documented default (`0.5`, `[1.0, 0.0]`, `"closed"`, `true`, `none`) equals the
    schema's."""
    text = shown.strip("`")
    if default is None:
        return text in ("none", "the model's", "the pose's x, y", "the file's stem")
    if isinstance(default, bool):
        return text == str(default).lower()
    if isinstance(default, str):
        return text in (f'"{default}"', default) or (default == "" and text == "the file's stem")
    if isinstance(default, int | float):
        return math.isclose(float(text), float(default))
    if isinstance(default, tuple | list):
        numbers = [float(v) for v in re.findall(r"-?[0-9.]+(?:e-?[0-9]+)?", text)]
        return numbers == [float(v) for v in default]
    return False
