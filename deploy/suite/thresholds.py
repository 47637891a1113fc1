"""The suite's thresholds, in one place, each with its source (docs/experiments.md lists them).

The paper's figures (Wen, Shi & Li 2024, section 4.3): with the improved DMPC the pair's CoM
displacement error is at most 0.004 m (Fig. 29), its velocity error 0.02 / 0.015 m/s in x / y
(Fig. 30), its acceleration error 0.6 / 0.45 m/s² (Fig. 31); the ZMP tracking error of each
robot within 0.01 m (section 5; Figs. 15, 18). The paper states the displacement bound in x;
the suite holds y to it too. The stretcher's bounds are the project's: the paper states none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from common.scenario import Scenario
from simhost.physics.model import GripCompliance

AXES = ("x", "y")


@dataclass(frozen=True)
class Bound:
    """An upper bound on a metric (SI units), with what it is and where it comes from."""

    name: str  # the metric: a results.csv column
    label: str  # what the table calls it
    limit: float
    unit: str  # how the tables show it: "mm", "mm/s", "m/s²", "N", "°"
    scale: float  # SI value × scale = shown value
    source: str
    tolerance: float  # SI: "improved no worse than the baseline" allows this much more


PAPER = "Wen, Shi & Li 2024"
ZMP_STEADY = tuple(
    Bound(
        f"{role}_zmp_steady_{axis}_m",
        f"{role} steady-state ZMP error {axis}",
        0.010,
        "mm",
        1e3,
        f"{PAPER}, section 5: tracking within 0.01 m (Figs. 15, 18)",
        2e-4,
    )
    for role in ("leader", "follower")
    for axis in AXES
)


def _pair(name: str, what: str, limit: float, unit: str, figure: int, tolerance: float) -> Bound:
    scale = 1e3 if unit.startswith("mm") else 1.0
    axis = name.split("_")[2]
    stated = " (stated for x)" if figure == 29 and axis == "y" else ""
    label = f"pair CoM {what} error {axis}"
    source = f"{PAPER}, section 4.3, Fig. {figure}{stated}"
    return Bound(name, label, limit, unit, scale, source, tolerance)


PAIR = (
    _pair("pair_disp_x_m", "displacement", 0.004, "mm", 29, 2e-4),
    _pair("pair_disp_y_m", "displacement", 0.004, "mm", 29, 2e-4),
    _pair("pair_vel_x_mps", "velocity", 0.020, "mm/s", 30, 2e-3),
    _pair("pair_vel_y_mps", "velocity", 0.015, "mm/s", 30, 2e-3),
    _pair("pair_acc_x_mps2", "acceleration", 0.60, "m/s²", 31, 0.05),
    _pair("pair_acc_y_mps2", "acceleration", 0.45, "m/s²", 31, 0.05),
)

GRIP = GripCompliance()
STRETCHER = (
    Bound(
        "stretcher_force_max_n",
        "stretcher internal force max",
        GRIP.stiffness_n_per_m[0] * GRIP.travel_m,
        "N",
        1.0,
        "the grips' mounts at the end of their travel along the poles (simhost/physics/model.py"
        " GripCompliance: 10 N/m × 6 cm): beyond it the hands crush or stretch the stretcher",
        0.05,
    ),
    Bound(
        "stretcher_tilt_max_deg",
        "stretcher tilt max",
        5.0,
        "°",
        1.0,
        "the project's bound (tests/integration/test_robots.py); the paper states none",
        0.2,
    ),
)
BOUNDS = (*ZMP_STEADY, *PAIR, *STRETCHER)
COMPARED = (*ZMP_STEADY, *PAIR)  # "the improved law no worse than the baseline" on these

NO_WORSE_SHARE = 0.05  # improved ≤ (1 + this) × baseline + the bound's tolerance
BIAS_RATIO = 2.0  # where a persistent bias acts, baseline ≥ this × improved (the issue's)
BIAS_MIN_M = 1e-3  # a static ZMP bias smaller than this is not "persistent" (1 mm)


def no_worse(improved: float, baseline: float, bound: Bound) -> bool:
    """The improved law no worse than the baseline on a metric: improved ≤ (1 +
    NO_WORSE_SHARE) × baseline + the bound's tolerance."""
    return improved <= (1 + NO_WORSE_SHARE) * baseline + bound.tolerance


def bias_axes(scenario: Scenario) -> tuple[str, ...]:
    """The axes (the leader's; the follower faces it along x) on which the scenario puts a
    persistent (static) bias between the bodies' ZMP and the flat-floor cart-table the
    controllers model, the bias Eq. 13's cumulative error exists to remove: a sloped floor
    (zc·tan α, the body's true height) or an unmodelled ZMP offset, of at least BIAS_MIN_M on
    either robot. A CoM height off the model alone biases
    nothing standing (its error is (Δz/g)·ẍ: zero where the CoM does not accelerate, and of
    alternating sign step by step)."""
    found = []
    for i, axis in enumerate(AXES):
        for role in ("leader", "follower"):
            body = scenario.body_of(role)
            height = body.com_height_m or scenario.model.com_height_m
            slope = math.tan(math.radians(scenario.world.floor_slope_deg[i])) * height
            if abs(slope) >= BIAS_MIN_M or abs(body.zmp_offset_m[i]) >= BIAS_MIN_M:
                found.append(axis)
                break
    return tuple(found)
