"""One distributed run's figures, the paper's equivalents (Figs. 13-15, 18-19, 29-31) and the
links' latency, from the world's trace and the run's metrics (matplotlib: imported only here,
when figures are asked for)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from common.control.formation import FormationMatrix
from common.control.lipm import Array
from common.control.metrics import pair_errors, states_from_positions
from deploy.reports.plots import PAIR_QUANTITIES, save_figure, series_figure, zmp_plane_figure

ROBOTS = ("leader", "follower")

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
        errors[role] = _tracking_figures(trace, role, times, out, written)
    if len(errors) == len(ROBOTS) and len({len(e) for e in errors.values()}) == 1:
        series_figure(
            times, errors, "error [m]", "Fig. 15 (this run): ZMP error", out / "zmp_error.png",
            written,
        )  # fmt: skip
    _pair_error_figures(trace, ts_s, formation, out, written)
    return written


def _tracking_figures(trace: Any, role: str, times: Array, out: Path, written: list[Path]) -> Array:
    """A robot's ZMP tracking against time and in XY, in its own frame; its ZMP error."""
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
    zmp_plane_figure(
        reference, measured, estimate, "CoM (estimate)",
        f"Fig. {plane_fig} (this run): {role} XY", out / f"{role}_zmp_xy.png", written,
    )  # fmt: skip
    return np.asarray(measured - reference)


def _pair_error_figures(
    trace: Any, ts_s: float, formation: FormationMatrix, out: Path, written: list[Path]
) -> None:
    """Figs. 29-31 (this run): the pair's errors from the bodies' true CoMs."""
    leader, follower = trace["leader_com_world"], trace["follower_com_world"]
    n = min(len(leader), len(follower))
    if n < 3:
        return
    pair = pair_errors(
        states_from_positions(leader[:n], ts_s),
        states_from_positions(follower[:n], ts_s),
        formation,
    )
    values = (pair.displacement_m, pair.velocity_mps, pair.acceleration_mps2)
    for number, (name, unit), series in zip((29, 30, 31), PAIR_QUANTITIES, values, strict=True):
        series_figure(
            np.arange(n) * ts_s,
            {"follower − leader − Δ (true CoM)": series},
            unit,
            f"Fig. {number} (this run): pair CoM {name} error",
            out / f"pair_{name}_error.png",
            written,
        )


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


def write_all_figures(
    directory: Path, ts_s: float, formation: FormationMatrix, metrics: dict[str, Any]
) -> list[Path]:
    """Every figure of a run directory (its world.trace.npz and metrics), the paths written."""
    figures: list[Path] = []
    trace = directory / "world.trace.npz"
    if trace.exists():
        figures = write_run_figures(trace, ts_s, formation, directory)
    for name in ("leader_to_follower", "follower_to_leader"):
        figure = write_latency_figure(
            metrics["network"][name], name, directory / f"latency_{name}.png"
        )
        if figure is not None:
            figures.append(figure)
    return figures
