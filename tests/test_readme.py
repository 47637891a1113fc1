"""The README's quick start stays true: its two commands are what CI runs."""

from __future__ import annotations

from .conftest import ROOT


def _quick_start_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = text.split("## Quick start", 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    return [line for line in block.splitlines() if line and not line.startswith("#")]


def test_quick_start_is_two_commands_and_ci_runs_both() -> None:
    """The demo (MuJoCo by default: no --world) and the tests, each verbatim in CI."""
    commands = _quick_start_commands()
    assert len(commands) == 2
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert commands[0] in ci and commands[1] in ci
    assert "pytest" in commands[1] and commands[0].endswith("tandem demo")
