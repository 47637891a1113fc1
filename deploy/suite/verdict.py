"""The suite's verdict on one scenario: each threshold (deploy/suite/thresholds.py) checked on
the improved and the baseline run side by side, the improved law against the baseline, and
where the scenario puts a persistent bias, the cumulative error's gain. Pure: rows in, checks
out (rows as results.csv holds them: every value a string, "" for none)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from deploy.suite.thresholds import (
    BIAS_RATIO,
    BOUNDS,
    COMPARED,
    ZMP_STEADY,
    Bound,
    no_worse,
)

KINDS = ("improved", "baseline")


@dataclass(frozen=True)
class RunResult:
    """One run as the verdict reads it (results.csv's row)."""

    status: str  # ok | stopped | error | refused
    reason: str = ""
    falls: str = ""  # "leader@906": the robots that fell, at which tick ("": none)
    slips: str = ""  # the same for soles the world could not hold (the LIPM world)
    values: Mapping[str, float | None] | None = None

    @classmethod
    def of_row(cls, row: Mapping[str, Any]) -> RunResult:
        values = {b.name: _number(row.get(b.name)) for b in BOUNDS}
        return cls(
            status=str(row.get("status", "")),
            reason=str(row.get("reason") or ""),
            falls=str(row.get("falls") or ""),
            slips=str(row.get("slips") or ""),
            values=values,
        )

    def value(self, name: str) -> float | None:
        return None if self.values is None else self.values.get(name)


def _number(value: Any) -> float | None:
    if value is None or value == "":
        return None
    return float(value)


@dataclass(frozen=True)
class Check:
    """One line of a scenario's table: the bound, each law's value and whether it holds, and
    (where compared) whether the improved law is no worse than the baseline."""

    label: str
    bound: str
    shown: dict[str, str]  # kind → its value as shown ("—": none, "not run")
    passed: dict[str, bool | None]  # kind → holds (None: not applicable or not run)
    no_worse: bool | None = None  # improved vs baseline (None: not compared)

    @property
    def ok(self) -> bool:
        """The improved law meets it (what the scenario's verdict needs)."""
        return self.passed.get("improved") is not False and self.no_worse is not False


def _shown(bound: Bound, value: float | None) -> str:
    if value is None:
        return "—"
    return f"{value * bound.scale:.2f}"


def _runs_line(runs: Mapping[str, RunResult | None]) -> list[Check]:
    shown: dict[str, str] = {}
    falls: dict[str, str] = {}
    passed: dict[str, bool | None] = {}
    fell: dict[str, bool | None] = {}
    for kind in KINDS:
        run = runs.get(kind)
        if run is None:
            shown[kind], passed[kind] = "not run", None
            falls[kind], fell[kind] = "not run", None
            continue
        shown[kind] = run.status if not run.reason else f"{run.status}: {run.reason}"
        passed[kind] = run.status == "ok"
        if run.status in ("error", "refused"):
            falls[kind], fell[kind] = "—", None
            continue
        down = ", ".join(p for p in (run.falls, f"slipped {run.slips}" if run.slips else "") if p)
        falls[kind], fell[kind] = down or "none", not down
    return [
        Check("completes the task (no stop)", "ok", shown, passed),
        Check("no fall", "none", falls, fell),
    ]


def scenario_checks(
    runs: Mapping[str, RunResult | None], bias_axes: Sequence[str] = ()
) -> list[Check]:
    """Every check of one scenario (runs: kind → its run, None when not run)."""
    checks = _runs_line(runs)
    for bound in BOUNDS:
        shown: dict[str, str] = {}
        passed: dict[str, bool | None] = {}
        values: dict[str, float | None] = {}
        for kind in KINDS:
            run = runs.get(kind)
            value = None if run is None else run.value(bound.name)
            values[kind] = value
            shown[kind] = "not run" if run is None else _shown(bound, value)
            passed[kind] = None if value is None else value <= bound.limit
        improved, baseline = values["improved"], values["baseline"]
        compared = None
        if bound in COMPARED and improved is not None and baseline is not None:
            compared = no_worse(improved, baseline, bound)
        label_bound = f"≤ {bound.limit * bound.scale:g} {bound.unit}"
        checks.append(Check(bound.label, label_bound, shown, passed, compared))
    checks += _bias_checks(runs, bias_axes)
    return checks


def _bias_checks(runs: Mapping[str, RunResult | None], axes: Sequence[str]) -> list[Check]:
    """Where the scenario biases the ZMP (thresholds.bias_axes): the baseline's steady-state
    ZMP error at least BIAS_RATIO × the improved's, per robot, on each biased axis."""
    improved, baseline = runs.get("improved"), runs.get("baseline")
    out = []
    for bound in ZMP_STEADY:
        axis = bound.name.rsplit("_", 2)[-2]
        if axis not in axes:
            continue
        a = None if improved is None else improved.value(bound.name)
        b = None if baseline is None else baseline.value(bound.name)
        ratio = None if a is None or b is None else b / max(a, 1e-9)
        shown = {"improved": _shown(bound, a), "baseline": _shown(bound, b)}
        held = None if ratio is None else ratio >= BIAS_RATIO
        label = f"persistent bias: {bound.label}, baseline ÷ improved"
        ratio_text = "—" if ratio is None else f"{ratio:.2f}×"
        out.append(
            Check(
                f"{label} = {ratio_text}",
                f"≥ {BIAS_RATIO:g}×",
                shown,
                {"improved": held, "baseline": None},
            )
        )
    return out


def scenario_passes(checks: Sequence[Check]) -> bool:
    """The improved law meets every check of the scenario."""
    return all(check.ok for check in checks)
