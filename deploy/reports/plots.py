"""The paper's result figures (Figs. 11-31) from offline runs, as PNG files."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from common.control.gains import ControllerKind
from common.control.lipm import Array
from common.scenario import Scenario
from deploy.offline import OfflineRun, RobotTrace

LABEL = {
    ControllerKind.BASELINE: "reference [24] (no cumulative error)",
    ControllerKind.IMPROVED: "improved DMPC (cumulative error)",
}
AXES = ("X", "Y")


def save_figure(fig: Figure, path: Path, written: list[Path]) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)


def _zmp_time(run: OfflineRun, trace: RobotTrace, title: str, path: Path, out: list[Path]) -> None:
    """Figs. 11, 13, 16, 18: reference, tracked ZMP and CoM against time, X and Y."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(run.times_s, trace.reference_zmp_m[:, i], "k", lw=1.2, label="reference ZMP")
        ax.plot(run.times_s, trace.measured_zmp_m[:, i], "g", lw=1.0, label="ZMP")
        ax.plot(run.times_s, trace.com_state[:, 0, i], "r", lw=1.0, label="CoM")
        ax.set_ylabel(f"{AXES[i]} [m]")
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    axes[0].legend(loc="best", fontsize=8)
    axes[1].set_xlabel("time [s]")
    save_figure(fig, path, out)


def _zmp_plane(trace: RobotTrace, title: str, path: Path, out: list[Path]) -> None:
    """Figs. 12, 14, 17, 19: the same in the XY plane."""
    zmp_plane_figure(
        trace.reference_zmp_m, trace.measured_zmp_m, trace.com_state[:, 0, :], "CoM", title,
        path, out,
    )  # fmt: skip


def zmp_plane_figure(
    reference: Array,
    measured: Array,
    com: Array,
    com_label: str,
    title: str,
    path: Path,
    out: list[Path],
) -> None:
    """The reference ZMP (black), the measured ZMP (green) and the CoM (red) in the XY
    plane, each an (n, 2) path."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(reference[:, 0], reference[:, 1], "k", lw=1.2, label="reference")
    ax.plot(measured[:, 0], measured[:, 1], "g", lw=0.8, label="measured ZMP")
    ax.plot(com[:, 0], com[:, 1], "r", lw=1.0, label=com_label)
    ax.set(xlabel="X [m]", ylabel="Y [m]", title=title)
    ax.axis("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, path, out)


def series_figure(
    times: Array, series: dict[str, Array], ylabel: str, title: str, path: Path, out: list[Path]
) -> None:
    """Two stacked X/Y panels with one line per named (n, 2) series."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, ax in enumerate(axes):
        for name, values in series.items():
            ax.plot(times, values[:, i], lw=1.0, label=name)
        ax.set_ylabel(f"{AXES[i]} {ylabel}")
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("time [s]")
    save_figure(fig, path, out)


PAIR_QUANTITIES = (("displacement", "[m]"), ("velocity", "[m/s]"), ("acceleration", "[m/s²]"))


def write_paper_figures(
    scenario: Scenario, runs: dict[ControllerKind, OfflineRun], directory: str | Path
) -> list[Path]:
    """Write the figure set; returns the files written."""
    root = Path(directory)
    root.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    for kind, numbers in (
        (ControllerKind.BASELINE, (11, 12, 16, 17)),
        (ControllerKind.IMPROVED, (13, 14, 18, 19)),
    ):
        _tracking_figures(runs[kind], kind, numbers, root, out)
    base, improved = runs[ControllerKind.BASELINE], runs[ControllerKind.IMPROVED]
    series_figure(
        base.times_s,
        {
            "reference [24]": base.leader.measured_zmp_m - base.leader.reference_zmp_m,
            "improved": improved.leader.measured_zmp_m - improved.leader.reference_zmp_m,
        },
        "error [m]",
        "Fig. 15: leader ZMP tracking error",
        root / "fig15_leader_zmp_error.png",
        out,
    )
    for kind, first in ((ControllerKind.BASELINE, 20), (ControllerKind.IMPROVED, 26)):
        _pair_figures(scenario, runs[kind], kind, first, root, out)
    return out


def _tracking_figures(
    run: OfflineRun,
    kind: ControllerKind,
    numbers: tuple[int, int, int, int],
    root: Path,
    out: list[Path],
) -> None:
    """Figs. 11-14 and 16-19: each robot's ZMP tracking against time and in the plane."""
    for trace, role, (time_fig, plane_fig), frame in (
        (run.leader, "leader", numbers[:2], ""),
        (run.follower, "follower", numbers[2:], " (own frame)"),
    ):
        _zmp_time(
            run,
            trace,
            f"Fig. {time_fig}: {role} ZMP tracking{frame}, {LABEL[kind]}",
            root / f"fig{time_fig}_{role}_zmp_time_{kind}.png",
            out,
        )
        _zmp_plane(
            trace,
            f"Fig. {plane_fig}: {role} ZMP in XY{frame}, {LABEL[kind]}",
            root / f"fig{plane_fig}_{role}_zmp_xy_{kind}.png",
            out,
        )


def _pair_figures(
    scenario: Scenario,
    run: OfflineRun,
    kind: ControllerKind,
    first: int,
    root: Path,
    out: list[Path],
) -> None:
    """Figs. 20-25 and 26-31: the pair's CoM displacement, velocity and acceleration, then
    their errors (follower − leader − formation offset)."""
    pair = run.pair(scenario)
    offset = scenario.formation.position_offset_m
    for j, (name, unit) in enumerate(PAIR_QUANTITIES):
        follower = run.follower_com_world[:, j] - (offset if j == 0 else 0.0)
        series_figure(
            run.times_s,
            {"leader": run.leader.com_state[:, j], "follower (− formation offset)": follower},
            unit,
            f"Fig. {first + j}: pair CoM {name}, {LABEL[kind]}",
            root / f"fig{first + j}_pair_com_{name}_{kind}.png",
            out,
        )
    errors = (pair.displacement_m, pair.velocity_mps, pair.acceleration_mps2)
    for j, (name, unit) in enumerate(PAIR_QUANTITIES):
        number = first + 3 + j
        series_figure(
            run.times_s,
            {"follower − leader − Δ": errors[j]},
            unit,
            f"Fig. {number}: pair CoM {name} error, {LABEL[kind]}",
            root / f"fig{number}_pair_{name}_error_{kind}.png",
            out,
        )
