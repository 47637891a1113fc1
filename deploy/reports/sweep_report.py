"""A sweep's report: the pair's error against delay and against loss, per follower design and
controller, with the spread over seeds; a table; one run's figures. Readable offline."""

from __future__ import annotations

import statistics
import textwrap
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from common.scenario import load_scenario
from deploy.reports.plots import save_figure
from deploy.reports.run_figures import write_run_figures
from deploy.reports.run_report import versions

Row = dict[str, Any]
DESIGNS = (
    ("predictive", "improved"),
    ("naive", "improved"),
    ("predictive", "baseline"),
    ("naive", "baseline"),
)
STYLE = {
    ("predictive", "improved"): ("tab:blue", "-"),
    ("naive", "improved"): ("tab:red", "-"),
    ("predictive", "baseline"): ("tab:blue", "--"),
    ("naive", "baseline"): ("tab:red", "--"),
}
MAX_PANELS = 6
GROUP_KEYS = ("delay_s", "jitter_s", "loss", "burst", "follower", "kind")  # a cell but the seed


def _number(row: Row, name: str) -> float | None:
    value = row.get(name)
    if value in (None, ""):
        return None
    return float(value)


def _groups(rows: Iterable[Row], axis: str, panel_keys: tuple[str, ...]) -> dict[Any, Any]:
    """panel → design → axis value → pair errors over seeds (finished runs only)."""
    out: dict[Any, Any] = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for row in rows:
        error = _number(row, "pair_max_m")
        if row["status"] != "ok" or error is None:
            continue
        panel = tuple(float(row[k]) for k in panel_keys)
        design = (row["follower"], row["kind"])
        out[panel][design][float(row[axis])].append(error)
    return out


def _figure(
    rows: list[Row],
    axis: str,
    unit: float,
    xlabel: str,
    panel_keys: tuple[str, ...],
    caption: str,
    path: Path,
    written: list[Path],
) -> None:
    groups = _groups(rows, axis, panel_keys)
    if not groups:
        return
    panels = sorted(groups)[:MAX_PANELS]
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 3.2 * len(panels)), squeeze=False)
    for ax, panel in zip(axes[:, 0], panels, strict=True):
        for design in DESIGNS:
            by_x = groups[panel].get(design)
            if not by_x:
                continue
            xs = sorted(by_x)
            median = [1e3 * statistics.median(by_x[x]) for x in xs]
            low = [1e3 * min(by_x[x]) for x in xs]
            high = [1e3 * max(by_x[x]) for x in xs]
            color, line = STYLE[design]
            shown = [unit * x for x in xs]
            ax.plot(shown, median, line, color=color, marker="o", label=" / ".join(design))
            ax.fill_between(shown, low, high, color=color, alpha=0.15)
        ax.axhline(4.0, color="k", lw=0.8, ls=":", label="4 mm")
        names = ", ".join(f"{k} = {v:g}" for k, v in zip(panel_keys, panel, strict=True))
        first = ax is axes[0, 0]
        ax.set_title((textwrap.fill(caption, 110) + "\n" if first else "") + names, fontsize=8)
        ax.set_ylabel("pair max displacement error [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel(xlabel)
    save_figure(fig, path, written)


def _table(rows: list[Row]) -> list[str]:
    cells: dict[tuple[str, ...], list[Row]] = defaultdict(list)
    for row in rows:
        key = tuple(
            str(row[k]) for k in ("delay_s", "jitter_s", "loss", "burst", "follower", "kind")
        )
        cells[key].append(row)
    lines = [
        "| delay s | jitter s | loss | burst | follower | controller | runs ok "
        "| pair max median mm | pair max worst mm |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key in sorted(cells, key=lambda k: (float(k[0]), float(k[1]), float(k[2]), k[3:])):
        group = cells[key]
        errors = [e for r in group if r["status"] == "ok" and (e := _number(r, "pair_max_m"))]
        ok = sum(r["status"] == "ok" for r in group)
        median = f"{1e3 * statistics.median(errors):.2f}" if errors else "—"
        worst = f"{1e3 * max(errors):.2f}" if errors else "—"
        lines.append(f"| {' | '.join(key)} | {ok}/{len(group)} | {median} | {worst} |")
    return lines


def write_sweep_report(
    rows: list[Row], scenario_path: Path, world: str, seeds: Iterable[int], out: Path
) -> Path:
    """report.md and its PNGs in `out`."""
    written: list[Path] = []
    scenario = load_scenario(scenario_path)
    made_by = ", ".join(f"{k} {v}" for k, v in versions().items())
    caption = (
        f"scenario {scenario.name} ({scenario_path.name}), {world} world, seeds "
        f"{', '.join(map(str, seeds))}; median over seeds, band min–max; {made_by}"
    )
    _figure(
        rows,
        "delay_s",
        1e3,
        "one-way delay leader → follower [ms]",
        ("jitter_s", "loss", "burst"),
        caption,
        out / "pair_error_vs_delay.png",
        written,
    )
    _figure(
        rows,
        "loss",
        100.0,
        "loss leader → follower [%]",
        ("delay_s", "jitter_s", "burst"),
        caption,
        out / "pair_error_vs_loss.png",
        written,
    )
    example = _example_run(rows, out)
    if example is not None:
        written += write_run_figures(
            example / "world.trace.npz",
            scenario.model.ts_s,
            scenario.formation,
            out,
        )
    failed = [r for r in rows if r["status"] != "ok"]
    lines = ["# Sweep report", "", caption, ""]
    lines += [f"{len(rows)} runs, {len(rows) - len(failed)} finished their task.", ""]
    lines += ["## Pair displacement error", "", *_table(rows), ""]
    if failed:
        lines += ["## Runs that stopped", ""]
        lines += [f"- {r['cell']}: {r['status']}: {r.get('reason') or ''}" for r in failed]
        lines.append("")
    lines += ["## Figures", ""]
    lines += [f"![{p.stem}]({p.name})" for p in written]
    if example is not None:
        lines += ["", f"The ZMP and pair figures are the run `{example.name}`."]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _example_run(rows: list[Row], out: Path) -> Path | None:
    """The predictive, improved run at the largest delay that finished (the hardest good one)."""
    good = [
        r
        for r in rows
        if r["status"] == "ok" and r["follower"] == "predictive" and r["kind"] == "improved"
    ]
    for row in sorted(good, key=lambda r: (-float(r["delay_s"]), -float(r["loss"]))):
        directory = out / "runs" / row["cell"]
        if (directory / "world.trace.npz").exists():
            return directory
    return None
