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

from common.control.formation import FormationMatrix
from common.control.lipm import Array
from common.control.metrics import pair_errors, states_from_positions
from deploy.reports.plots import save_figure, series_figure
from deploy.reports.report import format_table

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
        **{key: world[key] for key in ("stretcher", "support") if key in world},
        **({"error": world["error"]} if "error" in world else {}),
        "versions": versions(),
    }


def stretcher_lines(metrics: dict[str, Any]) -> list[str]:
    """The stretcher section of report.md (a world that carries one says how it went)."""
    stretcher = metrics.get("stretcher")
    if not stretcher:
        return []
    if not stretcher.get("held_ticks"):
        return ["## Stretcher", "", "Not held.", ""]
    miss = stretcher["final_miss_m"]
    lines = [
        "## Stretcher",
        "",
        f"- held {stretcher['held_ticks']} ticks, lifted {stretcher['lift_max_m'] * 1e3:.1f} mm",
        f"- tilt max {stretcher['tilt_max_deg']:.2f}°, internal force max "
        f"{stretcher['internal_force_max_n']:.2f} N, hand force max "
        f"{stretcher['hand_force_max_n']:.2f} N",
        f"- ends {np.hypot(miss['x'], miss['y']) * 1e3:.1f} mm from its place, "
        f"{stretcher['final_height_m'] * 1e3:+.1f} mm high, tilted "
        f"{stretcher['final_tilt_deg']:.2f}°",
    ]
    for role, support in metrics.get("support", {}).items():
        lines.append(
            f"- {role}: measured ZMP outside the soles' support {support['zmp_outside_ticks']} "
            f"ticks, smallest margin {(support['zmp_min_margin_m'] or 0) * 1e3:.1f} mm"
        )
    return [*lines, ""]


def versions() -> dict[str, str]:
    """Installed versions of Tandem and what it runs on (each figure says what made it)."""
    found = {}
    for name in VERSIONS:
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


PAPER_FIGURES = {  # role → (ZMP against time, ZMP in XY): the paper's numbers (improved)
    "leader": (13, 14),
    "follower": (18, 19),
}


def write_run_figures(
    trace_path: Path, ts_s: float, formation: FormationMatrix, out: Path
) -> list[Path]:
    """One distributed run's equivalents of the paper's figures, from the world's trace:
    each robot's ZMP tracking against time and in XY (Figs. 13/14, 18/19), both robots' ZMP
    error (Fig. 15), the pair's CoM displacement, velocity and acceleration errors from the
    bodies' true CoM (Figs. 29-31)."""
    written: list[Path] = []
    trace = np.load(trace_path)
    errors: dict[str, Array] = {}
    times: Array = np.zeros(0)
    for role in ROBOTS:
        if f"{role}_tick" not in trace or len(trace[f"{role}_tick"]) < 2:
            continue
        times = trace[f"{role}_tick"] * ts_s
        reference, measured = trace[f"{role}_zmp_reference"], trace[f"{role}_zmp_measured"]
        estimate = trace[f"{role}_com_estimate"]
        time_fig, plane_fig = PAPER_FIGURES[role]
        series_figure(
            times,
            {"reference ZMP": reference, "measured ZMP": measured, "CoM (estimate)": estimate},
            "[m]",
            f"Fig. {time_fig} (this run): {role} ZMP tracking, own frame",
            out / f"{role}_zmp.png",
            written,
        )
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(reference[:, 0], reference[:, 1], "k", lw=1.2, label="reference")
        ax.plot(measured[:, 0], measured[:, 1], "g", lw=0.8, label="measured ZMP")
        ax.plot(estimate[:, 0], estimate[:, 1], "r", lw=1.0, label="CoM (estimate)")
        ax.set(xlabel="X [m]", ylabel="Y [m]", title=f"Fig. {plane_fig} (this run): {role} XY")
        ax.axis("equal")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        save_figure(fig, out / f"{role}_zmp_xy.png", written)
        errors[role] = measured - reference
    if len(errors) == len(ROBOTS) and len({len(e) for e in errors.values()}) == 1:
        series_figure(
            times, errors, "error [m]", "Fig. 15 (this run): ZMP error", out / "zmp_error.png",
            written,
        )  # fmt: skip
    leader, follower = trace["leader_com_world"], trace["follower_com_world"]
    n = min(len(leader), len(follower))
    if n >= 3:
        pair = pair_errors(
            states_from_positions(leader[:n], ts_s),
            states_from_positions(follower[:n], ts_s),
            formation,
        )
        for number, name, unit, values in (
            (29, "displacement", "[m]", pair.displacement_m),
            (30, "velocity", "[m/s]", pair.velocity_mps),
            (31, "acceleration", "[m/s²]", pair.acceleration_mps2),
        ):
            series_figure(
                np.arange(n) * ts_s,
                {"follower − leader − Δ (true CoM)": values},
                unit,
                f"Fig. {number} (this run): pair CoM {name} error",
                out / f"pair_{name}_error.png",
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
    lines += stretcher_lines(metrics)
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
