"""One distributed run's results: `metrics.json` and `report.md` (its figures, drawn on request,
are deploy/reports/run_figures.py).

The metrics have the shape of `tandem offline --json` (scenario, results[kind] with leader,
follower and pair) plus what only a distributed run has: `network` (each link's impairment
statistics, stale and duplicate states, messages refused by the decoders) and `safety` (how
each robot ended, what the world saw of each robot's commands, falls).
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path
from typing import Any

import numpy as np

from deploy.reports.report import format_table

ROBOTS = ("leader", "follower")
VERSIONS = ("tandem", "eclipse-zenoh", "mujoco", "rerun-sdk", "numpy", "scipy")


def run_metrics(
    run: str,
    world_kind: str,
    controller_kind: str,
    world: dict[str, Any],
    summaries: dict[str, dict[str, Any] | None],
    exit_codes: dict[str, int] | None = None,
) -> dict[str, Any]:
    """Join the world's metrics with the robots' `summary` events (None: the robot said none)
    and the processes' exit codes (a process killed by a signal says no summary: its status is
    reported as that signal, e.g. "SIGKILL")."""
    codes = exit_codes or {}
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
                    "status": exit_status(summary(r).get("status"), codes.get(r)),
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
        **live_viewer(world, {r: summary(r) for r in ROBOTS}),
        **({"error": world["error"]} if "error" in world else {}),
        "versions": versions(),
    }


def live_viewer(world: dict[str, Any], summaries: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """`{"viewer": {process: {url, batches, dropped}}}` of a live run (each process's stream
    to the viewer: batches passed on, batches dropped because the viewer did not keep up);
    {} when nothing streamed live."""
    streams = {
        "simhost": world.get("recording", {}).get("simhost_live"),
        **{role: summaries[role].get("viewer") for role in ROBOTS},
    }
    present = {name: stream for name, stream in streams.items() if stream is not None}
    return {"viewer": present} if present else {}


def exit_status(reported: int | None, code: int | None) -> int | str | None:
    """A process's status: what it reported, else its exit code — a negative code is the
    signal that killed it, named ("SIGKILL")."""
    if code is not None and code < 0:
        import signal

        try:
            return signal.Signals(-code).name
        except ValueError:
            return f"signal {-code}"
    return reported if reported is not None else code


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
            lines.append(
                f"- {name}: clean (no impairment injected): each state arrives the tick after "
                "it leaves; no latency histogram (the recording's network tab plots each "
                "state's latency)"
            )
        else:
            lines.append(
                f"- {name}: {link['sent']} sent, {link['delivered']} delivered, "
                f"{link['dropped']} dropped, latency mean {link['latency_mean_ms']:.1f} ms, "
                f"max {link['latency_max_ms']:.1f} ms"
            )
    if "viewer" in metrics:
        lines += ["", "## Live viewer", ""]
        for name, stream in metrics["viewer"].items():
            lines.append(
                f"- {name} → {stream['url']}: {stream['batches']} batches streamed, "
                f"{stream['dropped']} dropped (the viewer did not keep up; the files have all)"
            )
    lines += ["", "## Figures", ""]
    if figures:
        lines += [f"![{f.stem}]({f.name})" for f in figures]
    else:
        lines.append(f"None drawn yet: `tandem figures {path.parent}` draws them.")
    lines += ["", "## Made by", ""]
    lines += [f"- {name} {version}" for name, version in metrics["versions"].items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def rewrite_report(directory: Path, figures: list[Path]) -> Path:
    """A run's report.md again, from its metrics.json, now listing `figures`."""
    import json

    metrics = json.loads((directory / "metrics.json").read_text())
    return write_report(
        metrics, figures, metrics.get("command", "tandem demo"), directory / "report.md"
    )
