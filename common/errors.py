"""One exception family for Tandem; every error carries the context that explains it."""

from __future__ import annotations


class TandemError(Exception):
    """Base of every error Tandem raises on purpose."""


class ControlError(TandemError):
    """A control computation was asked for something it cannot do (bad weights, bad shapes)."""


class ScenarioError(TandemError):
    """A scenario file is unreadable or invalid; names the file and every field at fault."""

    def __init__(self, path: str, problems: list[str]) -> None:
        self.path = path
        self.problems = problems
        listing = "\n".join(f"  - {p}" for p in problems)
        super().__init__(f"invalid scenario {path}:\n{listing}")
