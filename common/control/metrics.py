"""Tracking and coordination metrics (the paper's Figs. 15, 23-25 and 29-31)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from common.control.formation import FormationMatrix
from common.control.lipm import Array
from common.errors import ControlError

AXES = ("x", "y")


def per_axis(values: Array) -> dict[str, float]:
    """{"x": v[0], "y": v[1]} as plain floats."""
    return {axis: float(values[i]) for i, axis in enumerate(AXES)}


@dataclass(frozen=True)
class ZmpTrackingErrors:
    """|measured ZMP − reference ZMP| per axis: over the run, RMS, and in steady state."""

    max_m: Array
    rms_m: Array
    steady_max_m: Array
    mid_single_max_m: Array | None = None  # over the middle half of each single support
    mid_single_rms_m: Array | None = None

    def as_dict(self) -> dict[str, dict[str, float]]:
        out = {
            "zmp_max_m": per_axis(self.max_m),
            "zmp_rms_m": per_axis(self.rms_m),
            "zmp_steady_max_m": per_axis(self.steady_max_m),
        }
        if self.mid_single_max_m is not None and self.mid_single_rms_m is not None:
            out["zmp_mid_single_support_max_m"] = per_axis(self.mid_single_max_m)
            out["zmp_mid_single_support_rms_m"] = per_axis(self.mid_single_rms_m)
        return out


def middle_of_single_supports(support: Sequence[str]) -> Array:
    """(n,) bool: the samples in the middle half of each run of "left" or "right" support
    (away from the lift-off and the landing, where the ZMP jumps between the feet)."""
    mask = np.zeros(len(support), dtype=bool)
    start = 0
    for i in range(1, len(support) + 1):
        if i == len(support) or support[i] != support[start]:
            if support[start] in ("left", "right"):
                length = i - start
                mask[start + length // 4 : start + length - length // 4] = True
            start = i
    return mask


def zmp_tracking_errors(
    times_s: Array,
    reference_m: Array,
    measured_m: Array,
    steady_from_s: float,
    mid_single: Array | None = None,
) -> ZmpTrackingErrors:
    """Errors of a (n, 2) ZMP trajectory against its reference; steady state from a time;
    mid single support over a mask (middle_of_single_supports) when one is given."""
    error = np.abs(np.asarray(measured_m) - np.asarray(reference_m))
    steady = np.asarray(times_s) >= steady_from_s
    if not steady.any():
        raise ControlError(f"no samples after the steady-state start {steady_from_s} s")
    mid = None if mid_single is None or not np.any(mid_single) else error[np.asarray(mid_single)]
    return ZmpTrackingErrors(
        max_m=error.max(axis=0),
        rms_m=np.sqrt(np.mean(error**2, axis=0)),
        steady_max_m=error[steady].max(axis=0),
        mid_single_max_m=None if mid is None else mid.max(axis=0),
        mid_single_rms_m=None if mid is None else np.sqrt(np.mean(mid**2, axis=0)),
    )


@dataclass(frozen=True)
class PairErrors:
    """Follower minus leader CoM in the leader's frame, less the formation (Figs. 23-25)."""

    displacement_m: Array  # (n, 2)
    velocity_mps: Array  # (n, 2)
    acceleration_mps2: Array  # (n, 2)

    def as_dict(self) -> dict[str, dict[str, float]]:
        return {
            "displacement_error_max_m": per_axis(np.abs(self.displacement_m).max(axis=0)),
            "velocity_error_max_mps": per_axis(np.abs(self.velocity_mps).max(axis=0)),
            "acceleration_error_max_mps2": per_axis(np.abs(self.acceleration_mps2).max(axis=0)),
        }


def states_from_positions(positions_m: Array, ts_s: float) -> Array:
    """(n, 3, 2) CoM states [x, ẋ, ẍ] from (n, 2) positions sampled every ts_s (central
    differences): what a world measures of a body, for pair_errors."""
    velocity = np.gradient(positions_m, ts_s, axis=0)
    return np.stack([positions_m, velocity, np.gradient(velocity, ts_s, axis=0)], axis=1)


def pair_errors(
    leader_com_world: Array,
    follower_com_world: Array,
    formation: FormationMatrix,
    planned: Array | None = None,
) -> PairErrors:
    """Coordination errors from (n, 3, 2) CoM states [x, ẋ, ẍ] of both robots, leader frame;
    `planned` (n, 3, 2), the states of the follower's planned CoM less the leader's, stands
    for the formation when the pair turns (the offset then turns with it)."""
    leader = np.asarray(leader_com_world)
    follower = np.asarray(follower_com_world)
    if leader.shape != follower.shape or leader.ndim != 3 or leader.shape[1:] != (3, 2):
        raise ControlError(
            f"CoM states must both be (n, 3, 2), got {leader.shape}, {follower.shape}"
        )
    diff = follower - leader
    if planned is not None:
        planned = np.asarray(planned)[: len(diff)]
        return PairErrors(
            diff[:, 0] - planned[:, 0], diff[:, 1] - planned[:, 1], diff[:, 2] - planned[:, 2]
        )
    _, _, dv, da = formation.delta
    return PairErrors(  # Δv and Δa of Eq. 19 are longitudinal: they act on x only
        displacement_m=diff[:, 0] - formation.position_offset_m,
        velocity_mps=diff[:, 1] - np.array([dv, 0.0]),
        acceleration_mps2=diff[:, 2] - np.array([da, 0.0]),
    )
