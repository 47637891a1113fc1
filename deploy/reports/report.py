"""Terminal tables of run metrics (the shape of `tandem offline --json`)."""

from __future__ import annotations

from typing import Any

ROWS = (
    ("leader", "zmp_max_m", "ZMP error max", 1e3, "mm"),
    ("leader", "zmp_rms_m", "ZMP error RMS", 1e3, "mm"),
    ("leader", "zmp_steady_max_m", "ZMP error steady max", 1e3, "mm"),
    ("leader", "zmp_mid_single_support_max_m", "ZMP error mid-SS max", 1e3, "mm"),
    ("follower", "zmp_max_m", "ZMP error max", 1e3, "mm"),
    ("follower", "zmp_rms_m", "ZMP error RMS", 1e3, "mm"),
    ("follower", "zmp_steady_max_m", "ZMP error steady max", 1e3, "mm"),
    ("follower", "zmp_mid_single_support_max_m", "ZMP error mid-SS max", 1e3, "mm"),
    ("pair", "displacement_error_max_m", "CoM displacement err max", 1e3, "mm"),
    ("pair", "velocity_error_max_mps", "CoM velocity err max", 1e3, "mm/s"),
    ("pair", "acceleration_error_max_mps2", "CoM accel. err max", 1.0, "m/s²"),
)


def format_table(report: dict[str, Any]) -> str:
    """Side-by-side table of every metric, each controller kind a pair of X/Y columns."""
    results: dict[str, Any] = report["results"]
    kinds = list(results)
    header = f"{'':9}{'metric':27}{'unit':>6}" + "".join(
        f"{k + ' X':>12}{k + ' Y':>12}" for k in kinds
    )
    lines = [f"scenario: {report['scenario']}", header, "-" * len(header)]
    for section, key, label, scale, unit in ROWS:
        found = [results[kind].get(section, {}).get(key) for kind in kinds]
        if all(values is None for values in found):
            continue  # e.g. no single support in a run that stopped before the walk
        cells = "".join(
            f"{'—':>12}{'—':>12}"
            if values is None
            else f"{values['x'] * scale:12.3f}{values['y'] * scale:12.3f}"
            for values in found
        )
        lines.append(f"{section:9}{label:27}{unit:>6}{cells}")
    return "\n".join(lines)
