"""Arm motions for grasp, lift, place and release with the paper's accelerate–constant–
decelerate profile (section 4.2: the end effector accelerates, moves at constant speed, and
decelerates, so the hands reach the handles smoothly)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.control.lipm import Array
from common.errors import TandemError
from common.robot.body import hand_point
from common.robot.kinematics import arm_rotations
from common.robot.nao import ARM_JOINTS, SIDES, Side, joint_limit


def trapezoid(tau: float, accel_fraction: float = 0.25) -> float:
    """Fraction of the way s(τ) ∈ [0, 1] at normalised time τ ∈ [0, 1]: constant acceleration
    for `accel_fraction` of the time, constant speed, then the mirror deceleration."""
    if not 0 < accel_fraction <= 0.5:
        raise TandemError(f"accel_fraction must be in (0, 0.5], got {accel_fraction}")
    t = min(max(tau, 0.0), 1.0)
    ta = accel_fraction
    peak = 1.0 / (1.0 - ta)  # speed reached, so that the area is 1
    if t < ta:
        return 0.5 * peak / ta * t**2
    if t <= 1.0 - ta:
        return 0.5 * peak * ta + peak * (t - ta)
    remaining = 1.0 - t
    return 1.0 - 0.5 * peak / ta * remaining**2


def move_share(t_s: float, t0_s: float, duration_s: float) -> float:
    """How far (0 … 1, trapezoid) a move begun at t0 and lasting duration has got at t; a
    move of no duration is done at once."""
    return trapezoid((t_s - t0_s) / duration_s) if duration_s > 0 else 1.0


# arm poses (ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll, WristYaw), left arm; the right
# mirrors roll and elbow yaw
REST = (1.45, 0.15, -1.2, -0.5, 0.0)  # arms down by the sides
REACH = (0.35, 0.05, -0.2, -0.08, 0.0)  # arms forward, nearly straight: hands at the handles


def mirrored(pose: tuple[float, ...], side: Side) -> Array:
    q = np.array(pose, dtype=float)
    if side is Side.RIGHT:
        q[[1, 2, 3]] *= -1.0
    return q


def hand_arc(pose: tuple[float, ...]) -> tuple[float, float]:
    """(r, δ) of a pose's hand about the shoulder-pitch axis: its distance from the axis and
    its angle below the horizontal at shoulder pitch 0 (arm FK of the other four joints). The
    shoulder pitch turns the whole arm about that axis, so at pitch p the hand is
    r·(cos(p + δ), −sin(p + δ)) from the shoulder in x and z."""
    rotations, origins = arm_rotations(Side.LEFT, mirrored((0.0, *pose[1:]), Side.LEFT))
    x, _, z = hand_point(rotations, origins) - origins[0]
    return float(np.hypot(x, z)), float(np.arctan2(-z, x))


def grasp_pose(lift_height_m: float) -> tuple[float, ...]:
    """REACH with the hand half the lift's height below the shoulder's horizontal: the lift
    then ends as far above it, and the hands are as far forward held high as they were at
    the grasp. From REACH (the arm 20° down) a 5 cm lift swung the hands 12 mm forward,
    squeezing the stretcher's grips (0.33 N) and leaning both bodies, which face each other,
    towards it: the pair's CoMs 4 mm closer before the walk (docs/physics.md)."""
    r, delta = hand_arc(REACH)
    below = float(np.arcsin(np.clip(lift_height_m / 2 / r, -1.0, 1.0)))
    return (below - delta, *REACH[1:])


def lifted(pose: tuple[float, ...], height_m: float) -> tuple[float, ...]:
    """The pose with the hands raised by height_m (the shoulder pitch turns the arm)."""
    r, delta = hand_arc(pose)
    height_now = -r * np.sin(pose[0] + delta)
    target = np.clip(height_now + height_m, -r, r)
    return (float(np.arcsin(-target / r) - delta), *pose[1:])


@dataclass(frozen=True)
class ArmMotion:
    """Both arms from one pose to another between t0 and t0 + duration (s)."""

    start: tuple[float, ...]
    end: tuple[float, ...]
    t0_s: float
    duration_s: float

    def at(self, t_s: float) -> dict[Side, Array]:
        return self.at_share(self.share(t_s))

    def share(self, t_s: float) -> float:
        """How far (0 … 1) the move has got at t (move_share)."""
        return move_share(t_s, self.t0_s, self.duration_s)

    def at_share(self, s: float) -> dict[Side, Array]:
        """Both arms' five angles with the move `s` (0 … 1) of the way."""
        pose = [a + s * (b - a) for a, b in zip(self.start, self.end, strict=True)]
        return {side: _clamped_mirror(side, pose) for side in SIDES}


_ARM_LIMITS = {
    side: (
        np.array([joint_limit(side, j).low for j in ARM_JOINTS]),
        np.array([joint_limit(side, j).high for j in ARM_JOINTS]),
    )
    for side in SIDES
}


def clamp_arm(side: Side, q: Array) -> Array:
    """Arm angles held inside NAO's limits."""
    low, high = _ARM_LIMITS[side]
    return np.minimum(np.maximum(q, low), high)


_MIRROR = {Side.LEFT: (1.0, 1.0, 1.0, 1.0, 1.0), Side.RIGHT: (1.0, -1.0, -1.0, -1.0, 1.0)}
_ARM_BOUNDS = {
    side: tuple(zip(low.tolist(), high.tolist(), strict=True))
    for side, (low, high) in _ARM_LIMITS.items()
}


def _clamped_mirror(side: Side, pose: list[float]) -> Array:
    """mirrored(pose, side) held inside NAO's limits (clamp_arm), on plain floats."""
    out = []
    for value, sign, (low, high) in zip(pose, _MIRROR[side], _ARM_BOUNDS[side], strict=True):
        v = value * sign
        v = low if v < low else v  # min(max(v, low), high), without two builtin calls
        out.append(high if v > high else v)
    return np.array(out)
