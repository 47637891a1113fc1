"""One distributed run's results: `metrics.json` and `report.md` with its figures.

The metrics have the shape of `tandem offline --json` (scenario, results[kind] with leader,
follower and pair) plus what only a distributed run has: `network` (each link's impairment
statistics, stale and duplicate states, messages refused by the decoders) and `safety` (how
each robot ended, what the world saw of each robot's commands, falls).
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from common.plots import save_figure, series_figure
from common.report import format_table

ROBOTS = ("leader", "follower")
VERSIONS = ("tandem", "eclipse-zenoh", "mujoco", "rerun-sdk", "numpy", "scipy")


def run_metrics(
    run: str,
    world_kind: str,
    controller_kind: str,
    world: dict[str, Any],
    summaries: dict[str, dict[str, Any] | None],
) -> dict[str, Any]:
    """Join the world's metrics with the robots' `summary` events (None: the robot said none)."""
    results = {key: world[key] for key in (*ROBOTS, "pair") if key in world}

    def summary(role: str) -> dict[str, Any]:
        return summaries.get(role) or {}

    return {
        "scenario": world.get("scenario"),
        "run": run,
        "world": world_kind,
        "sim_s": world.get("sim_s"),
        "results": {controller_kind: results} if results else {},
        "network": {
            "leader_to_follower": summary("follower").get("link"),
            "follower_to_leader": summary("leader").get("link"),
            "stale_states": {r: summary(r).get("stale") for r in ROBOTS},
            "duplicate_states": {r: summary(r).get("duplicates") for r in ROBOTS},
            "rejected_messages": {
                "simhost": world.get("rejected_messages", {}),
                **{r: summary(r).get("rejections", {}) for r in ROBOTS},
            },
        },
        "safety": {
            **{
                r: {
                    "status": summary(r).get("status"),
                    "stop_reason": summary(r).get("reason"),
                    "stop_tick": summary(r).get("stop_tick"),
                    "standing_tick": summary(r).get("standing_tick"),
                }
                for r in ROBOTS
            },
            "hardware": world.get("robots", {}),
            "falls": {
                r: h["fell_at_tick"]
                for r, h in world.get("robots", {}).items()
                if h.get("fell_at_tick") is not None
            },
        },
        **({"error": world["error"]} if "error" in world else {}),
        "versions": versions(),
    }


def versions() -> dict[str, str]:
    """Installed versions of Tandem and what it runs on (each figure says what made it)."""
    found = {}
    for name in VERSIONS:
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def write_run_figures(trace_path: Path, ts_s: float, offset_m: Any, out: Path) -> list[Path]:
    """ZMP tracking of each robot and the pair's displacement error, from the world's trace."""
    written: list[Path] = []
    trace = np.load(trace_path)
    for role in ROBOTS:
        if f"{role}_tick" not in trace or len(trace[f"{role}_tick"]) < 2:
            continue
        times = trace[f"{role}_tick"] * ts_s
        series_figure(
            times,
            {
                "reference ZMP": trace[f"{role}_zmp_reference"],
                "measured ZMP": trace[f"{role}_zmp_measured"],
                "CoM (estimate)": trace[f"{role}_com_estimate"],
            },
            "[m]",
            f"{role}: ZMP tracking (own frame)",
            out / f"{role}_zmp.png",
            written,
        )
    leader, follower = trace["leader_com_world"], trace["follower_com_world"]
    n = min(len(leader), len(follower))
    if n >= 2:
        series_figure(
            np.arange(n) * ts_s,
            {"follower − leader − Δ (true CoM)": follower[:n] - leader[:n] - np.asarray(offset_m)},
            "[m]",
            "pair CoM displacement error",
            out / "pair_displacement_error.png",
            written,
        )
    return written


def write_latency_figure(link: dict[str, Any] | None, title: str, path: Path) -> Path | None:
    """The injected one-way latency histogram of a link (None when the link was clean)."""
    if not link or not link.get("latency_histogram_ms"):
        return None
    histogram = link["latency_histogram_ms"]
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.bar(range(len(histogram)), list(histogram.values()))
    ax.set_xticks(range(len(histogram)), list(histogram), rotation=45, fontsize=7)
    ax.set_xlabel("one-way latency [ms]")
    ax.set_ylabel("messages")
    ax.set_title(f"{title}: {link['delivered']} delivered, {link['dropped']} dropped")
    written: list[Path] = []
    save_figure(fig, path, written)
    return written[0]


def write_report(metrics: dict[str, Any], figures: list[Path], command: str, path: Path) -> Path:
    """report.md: the table, the network and safety sections, the figures, what made them."""
    lines = [f"# Run {metrics['run']}", "", f"Command: `{command}`", ""]
    lines += [f"World: {metrics['world']}; simulated {metrics.get('sim_s') or 0:.2f} s.", ""]
    if "error" in metrics:
        lines += [f"**The run did not produce metrics: {metrics['error']}**", ""]
    if metrics["results"]:
        lines += ["## Tracking and coordination", "", "```", format_table(metrics), "```", ""]
    lines += ["## Safety", "", "| robot | exit status | stop reason | stop tick |"]
    lines.append("|---|---|---|---|")
    for role in ROBOTS:
        s = metrics["safety"][role]
        lines.append(f"| {role} | {s['status']} | {s['stop_reason'] or '—'} | {s['stop_tick']} |")
    lines += ["", f"Falls: {metrics['safety']['falls'] or 'none'}.", ""]
    lines += ["## Network", ""]
    for name in ("leader_to_follower", "follower_to_leader"):
        link = metrics["network"][name]
        if link is None:
            lines.append(f"- {name}: clean (no impairment injected)")
        else:
            lines.append(
                f"- {name}: {link['sent']} sent, {link['delivered']} delivered, "
                f"{link['dropped']} dropped, latency mean {link['latency_mean_ms']:.1f} ms, "
                f"max {link['latency_max_ms']:.1f} ms"
            )
    lines += ["", "## Figures", ""]
    lines += [f"![{f.stem}]({f.name})" for f in figures]
    lines += ["", "## Made by", ""]
    lines += [f"- {name} {version}" for name, version in metrics["versions"].items()]
    path.write_text("\n".join(lines) + "\n")
    return path
