"""A suite's report.md: the verdict per scenario, one table per scenario (each threshold on
the improved and the baseline run side by side), the worst runs and their figures (drawn on
request: deploy/reports/run_figures.py), where the pair's velocity and acceleration errors
arise (deploy/reports/impacts.py) and the thresholds with their sources."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from deploy.reports.impacts import LANDING_WINDOW_S, PHASES, SOURCES, PhaseSplit, phase_split
from deploy.reports.run_report import versions
from deploy.suite.thresholds import BIAS_RATIO, BOUNDS, NO_WORSE_SHARE, PAIR, ZMP_STEADY, bias_axes
from deploy.suite.verdict import KINDS, Check, RunResult, scenario_checks, scenario_passes

if TYPE_CHECKING:
    from deploy.suite.runner import SuiteOptions, SuiteScenario

Row = dict[str, Any]
WORST = (*PAIR, *ZMP_STEADY)  # the worst improved run of each of these gets its figures
MARK = {True: "pass", False: "**FAIL**", None: "—"}


def _mark(value: bool | None) -> str:
    return MARK[value]


def check_table(checks: Sequence[Check], kinds: Sequence[str] = KINDS) -> list[str]:
    """One scenario's markdown table: a line per check, the laws side by side."""
    header = "| check | bound | " + " | ".join(f"{k} | {k} holds" for k in kinds)
    header += " | improved no worse |"
    lines = [header, "|" + "---|" * (3 + 2 * len(kinds))]
    for check in checks:
        cells = " | ".join(f"{check.shown[k]} | {_mark(check.passed[k])}" for k in kinds)
        lines.append(f"| {check.label} | {check.bound} | {cells} | {_mark(check.no_worse)} |")
    return lines


def results_by_scenario(rows: Sequence[Row]) -> dict[str, dict[str, RunResult]]:
    """scenario → kind → its run (the rows of results.csv, plus the refused)."""
    out: dict[str, dict[str, RunResult]] = {}
    for row in rows:
        out.setdefault(str(row["scenario"]), {})[str(row["kind"])] = RunResult.of_row(row)
    return out


def _failures(checks: Sequence[Check]) -> str:
    failed = [c.label for c in checks if not c.ok]
    return "; ".join(failed) if failed else "—"


def _worst_runs(
    rows: Sequence[Row], stamps: dict[str, str], clean: bool = False
) -> list[tuple[str, Row, float]]:
    """For each WORST metric, the improved run with the largest value (of those that finished;
    `clean`: of those that completed the task without a fall)."""
    improved = [
        r
        for r in rows
        if r["kind"] == "improved"
        and r.get("status") in (("ok",) if clean else ("ok", "stopped"))
        and not (clean and (r.get("falls") or r.get("slips")))
        and stamps.get(str(r["scenario"])) == r.get("stamp")
    ]
    out = []
    for bound in WORST:
        valued = [
            (float(r[bound.name]), r) for r in improved if r.get(bound.name) not in (None, "")
        ]
        if valued:
            value, row = max(valued, key=lambda pair: pair[0])
            out.append((bound.label, row, value * bound.scale))
    return out


def _figures(run_dir: Path, draw: bool) -> list[Path]:
    if draw:
        from deploy.demo import draw_figures

        return draw_figures(run_dir)
    return sorted(run_dir.glob("*.png"))


def _worst_section(rows: Sequence[Row], options: SuiteOptions, stamps: dict[str, str]) -> list[str]:
    worst = _worst_runs(rows, stamps)
    if not worst:
        return []
    clean = {label: (row, value) for label, row, value in _worst_runs(rows, stamps, clean=True)}
    lines = ["## The worst runs (improved law)", ""]
    lines += [
        "| metric | worst | run | worst of the runs that completed, no fall | run |",
        "|---|---|---|---|---|",
    ]
    units = {b.label: b.unit for b in BOUNDS}
    for label, row, value in worst:
        best = clean.get(label)
        tail = "— | —" if best is None else f"{best[1]:.2f} {units[label]} | `{best[0]['run']}`"
        lines.append(f"| {label} | {value:.2f} {units[label]} | `{row['run']}` | {tail} |")
    lines.append("")
    drawn: dict[str, list[Path]] = {}
    for _, row, _ in [*worst, *((label, r, v) for label, (r, v) in clean.items())]:
        run = str(row["run"])
        if run not in drawn:
            run_dir = options.out / "runs" / run
            drawn[run] = _figures(run_dir, options.figures) if run_dir.is_dir() else []
    for run, figures in drawn.items():
        lines += [f"### `{run}`", ""]
        if figures:
            lines += [f"![{f.stem}]({f.relative_to(options.out)})" for f in figures]
        else:
            lines.append(
                f"Figures not drawn: `tandem figures {options.out / 'runs' / run}` (or the "
                "suite again with `--figures`)."
            )
        lines.append("")
    return lines


def _impacts_section(entries: Sequence[SuiteScenario], options: SuiteOptions) -> list[str]:
    """The pair's velocity and acceleration errors by phase, true CoMs against estimates."""
    splits = _phase_splits(entries, options)
    if not splits:
        return []
    return [*_phase_maxima_table(splits), *_landing_share_table(splits), ""]


def _phase_splits(
    entries: Sequence[SuiteScenario], options: SuiteOptions
) -> dict[tuple[str, str], PhaseSplit]:
    """Each run's errors split by walking phase (runs cut short before walking left out)."""
    splits = {}
    for entry in entries:
        for kind in KINDS:
            trace = options.out / "runs" / f"{entry.key}-{kind}" / "world.trace.npz"
            if trace.exists():
                try:
                    splits[(entry.key, kind)] = phase_split(trace, entry.scenario)
                except (KeyError, ValueError, IndexError):
                    continue  # a run cut short before it walked
    return splits


def _phase_maxima_table(splits: dict[tuple[str, str], PhaseSplit]) -> list[str]:
    lines = [
        "## Where the pair's velocity and acceleration errors arise",
        "",
        "Both laws walk the same body through the same landings: what the laws share is the "
        "body's, what the estimates do not see is the body's own motion.",
        "",
        f"Max |error| per phase, x / y. *landing*: within {LANDING_WINDOW_S * 1e3:.0f} ms after "
        "either robot's foot comes down; *lift-off*: as long after either robot's foot leaves "
        "the floor; *single*: else either robot on one foot; *double*: both feet down, "
        "walking; *standing*: before and after the walk (grasp, lift, place, release). "
        "*true*: from the bodies' CoMs (the metric, unfiltered); *estimate*: from the robots' "
        "own CoM observers (what their controllers act on).",
        "",
        "| scenario | law | source | "
        + " | ".join(f"velocity {p} mm/s" for p in PHASES)
        + " | "
        + " | ".join(f"acceleration {p} m/s²" for p in PHASES)
        + " |",
        "|" + "---|" * (3 + 2 * len(PHASES)),
    ]
    for (key, kind), split in splits.items():
        for source in SOURCES:
            v = split.max[(source, "velocity")] * 1e3
            a = split.max[(source, "acceleration")]
            cells = [f"{row[0]:.1f} / {row[1]:.1f}" for row in v]
            cells += [f"{row[0]:.2f} / {row[1]:.2f}" for row in a]
            lines.append(f"| {key} | {kind} | {source} | " + " | ".join(cells) + " |")
    return lines


def _landing_share_table(splits: dict[tuple[str, str], PhaseSplit]) -> list[str]:
    lines = [
        "",
        "The ticks over the paper's bound (20 / 15 mm/s, 0.6 / 0.45 m/s²) that lie in a "
        "landing, as a share of all the ticks over it (x / y; — none over); the landings' "
        "share of the task's ticks beside it:",
        "",
        "| scenario | law | source | landings' share of ticks | velocity | acceleration |",
        "|---|---|---|---|---|---|",
    ]

    def share(values: Any) -> str:
        return " / ".join("—" if np.isnan(v) else f"{100 * v:.0f} %" for v in values)

    for (key, kind), split in splits.items():
        for source in SOURCES:
            velocity = share(split.landing_share_over(source, "velocity"))
            acceleration = share(split.landing_share_over(source, "acceleration"))
            lines.append(
                f"| {key} | {kind} | {source} | {100 * split.landing_share:.0f} % | {velocity} | "
                f"{acceleration} |"
            )
    return lines


def _thresholds_section() -> list[str]:
    lines = ["## Thresholds", "", "| metric | bound | source |", "|---|---|---|"]
    for bound in BOUNDS:
        lines.append(
            f"| {bound.label} | ≤ {bound.limit * bound.scale:g} {bound.unit} | {bound.source} |"
        )
    lines += [
        "",
        "No stop and no fall: each robot finishes the task (exit status 0). *Improved no worse*: "
        f"improved ≤ {1 + NO_WORSE_SHARE:g} × baseline + a tolerance (0.2 mm, 2 mm/s, "
        "0.05 m/s²). Where the scenario puts a persistent ZMP bias (a sloped floor or an "
        "unmodelled offset of ≥ 1 mm: deploy/suite/thresholds.py bias_axes), the baseline's "
        f"steady-state ZMP error on that axis is ≥ {BIAS_RATIO:g} × the improved's, per robot.",
        "",
    ]
    return lines


def write_suite_report(
    rows: Sequence[Row], entries: Sequence[SuiteScenario], options: SuiteOptions
) -> tuple[Path, bool]:
    """report.md in the suite's out folder; whether the improved law passes everywhere."""
    stamps = {e.key: e.stamp for e in entries}
    current = [r for r in rows if stamps.get(str(r["scenario"])) == r.get("stamp")]
    results = results_by_scenario(current)
    kinds = [k for k in KINDS if k in options.kinds]
    lines = [f"# Suite report: {options.directory}", ""]
    made_by = ", ".join(f"{k} {v}" for k, v in versions().items())
    lines += [
        f"{options.world} world, laws: {', '.join(kinds)}; one row per run in "
        f"`{options.out / 'results.csv'}`; {made_by}.",
        "",
    ]
    summary = ["| scenario | verdict | what the improved law misses |", "|---|---|---|"]
    sections: list[str] = []
    passed_all = True
    for entry in entries:
        runs = results.get(entry.key, {})
        checks = scenario_checks({k: runs.get(k) for k in KINDS}, bias_axes(entry.scenario))
        if "improved" not in runs:
            verdict = "no verdict (improved not run)"
            passed_all = False
        elif entry.refused:
            verdict = "refused by the world"
            passed_all = False
        else:
            passed = scenario_passes(checks)
            passed_all &= passed
            verdict = "pass" if passed else "**FAIL**"
        sections += [f"### {entry.key}", "", entry.scenario.description or "", ""]
        if entry.refused:
            reason = "; ".join(entry.refused)
            summary.append(f"| {entry.key} | {verdict} | — |")
            sections += [f"Not run: the {options.world} world refuses it: {reason}", ""]
            continue
        summary.append(f"| {entry.key} | {verdict} | {_failures(checks)} |")
        sections += [*check_table(checks, kinds), ""]
    passing = sum(1 for line in summary[2:] if "| pass |" in line)
    lines += [f"**{passing} of {len(entries)} scenarios pass.**", "", *summary, ""]
    lines += ["## Scenarios", "", *sections]
    lines += _worst_section(current, options, stamps)
    lines += _impacts_section(entries, options)
    lines += _thresholds_section()
    path = options.out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path, passed_all
