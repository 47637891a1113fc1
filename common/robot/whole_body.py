"""Whole-body inverse kinematics: both legs' angles putting the whole-body CoM at a target
(x, y) and height, the torso upright, each sole where the gait puts it.

The CoM in the torso frame depends on the legs only weakly: the torso is placed from a guess
of the CoM's offset in it, both legs solved in closed form (common/robot/leg_ik.py), the offset
they give read from MuJoCo (common/robot/model.py), and the guess corrected until the offset
moves less than the tolerance. The correction is Newton's on o = g(o) with g's Jacobian J
(≈ 0.2–0.27 on its diagonal: the legs' share of the mass that the torso's move carries along)
estimated once by finite differences: o ← o + (I − J)⁻¹·(g(o) − o), so a controller that
predicts the offset from its last two ticks needs one or two rounds, each two leg solves and
one MuJoCo kinematics pass — tens of microseconds.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from common.control.lipm import Array
from common.robot.leg_ik import (
    REACH_CLAMP_M,
    SWING_REACH_CLAMP_M,
    LegAngles,
    Mat3,
    solve_leg,
)
from common.robot.model import BodyPose
from common.robot.nao import SIDES, Side

COM_IN_TORSO = (0.0, 0.0, -0.0355)  # NAO's CoM with straight legs: the cold start's offset
ITERATIONS = 6  # the CoM moves ≪ 1 µm after this many
TOLERANCE_M = 1e-6  # stop once the CoM in the torso moves less than 1 µm
CLAMP_RAD = 0.03  # joint targets this close beyond a limit are clamped, not refused
YAW_TOLERANCE = 1e-2  # a levelled swing sole may miss this much yaw (sin, ≈ 0.6°)
LEVEL: Mat3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def joined(
    legs: Mapping[Side, Sequence[float]], arms: Mapping[Side, Sequence[float]]
) -> list[float]:
    """The 22 angles of JOINT_ORDER from both legs (6) and arms (5)."""
    return [
        *legs[Side.LEFT],
        *arms[Side.LEFT],
        *legs[Side.RIGHT],
        *arms[Side.RIGHT],
    ]


class OffsetNewton:
    """(I − J)⁻¹ of the offset's fixed point, J = ∂g/∂o estimated by central differences at
    the first pose it is asked for (J changes little over a walk: a few per cent)."""

    STEP_M = 1e-5

    def __init__(self) -> None:
        self.gain: Array | None = None

    def correction(self, evaluate: Callable[[Array], Array], offset: Array) -> Array:
        if self.gain is None:
            jacobian = np.zeros((3, 3))
            for i in range(3):
                step = np.zeros(3)
                step[i] = self.STEP_M
                jacobian[:, i] = (evaluate(offset + step) - evaluate(offset - step)) / (
                    2 * self.STEP_M
                )
            self.gain = np.linalg.inv(np.eye(3) - jacobian)
        return self.gain


def solve(
    pose: BodyPose,
    com_m: Sequence[float] | Array,
    com_height_m: float,
    feet: Mapping[Side, Sequence[float]],
    arms: Mapping[Side, Sequence[float]],
    sole_rotations: dict[Side, Mat3] | None = None,
    start_offset: Sequence[float] | None = None,
    swing: Side | None = None,
    iterations: int = ITERATIONS,
    tolerance_m: float = TOLERANCE_M,
    newton: OffsetNewton | None = None,
) -> tuple[dict[Side, LegAngles], tuple[float, float, float]]:
    """Both legs' angles and the CoM's offset in the torso frame they converged to (see the
    module docstring); `pose` is left at the solution. `feet` are the soles' (x, y, z) in the
    robot frame; `sole_rotations` turn a sole in the torso frame (a swing sole levelled
    against the floor); the `swing` leg may fall short of its sole by SWING_REACH_CLAMP_M.
    With `newton` the guess is corrected by Newton's step (see the module docstring), else it
    takes the offset the legs gave (a plain fixed-point round)."""
    ox, oy, oz = COM_IN_TORSO if start_offset is None else start_offset
    tx, ty, tz = float(com_m[0]), float(com_m[1]), com_height_m
    left_arm, right_arm = list(arms[Side.LEFT]), list(arms[Side.RIGHT])
    legs: dict[Side, LegAngles] = {}
    for _ in range(iterations):
        px, py, pz = tx - ox, ty - oy, tz - oz  # the torso's origin
        for side in SIDES:
            fx, fy, fz = feet[side]
            rotation = LEVEL
            if sole_rotations is not None and side in sole_rotations:
                rotation = sole_rotations[side]
            reach = SWING_REACH_CLAMP_M if side is swing else REACH_CLAMP_M
            legs[side] = solve_leg(
                side,
                rotation,
                (fx - px, fy - py, fz - pz),
                0.0,
                CLAMP_RAD,
                YAW_TOLERANCE,
                reach,
            )
        pose.set([*legs[Side.LEFT], *left_arm, *legs[Side.RIGHT], *right_arm])
        mx, my, mz = pose.com().tolist()
        converged = max(abs(mx - ox), abs(my - oy), abs(mz - oz)) < tolerance_m
        if converged or newton is None:
            ox, oy, oz = mx, my, mz
        else:
            here = np.array([ox, oy, oz])
            gain = newton.correction(lambda o: _offset_of(pose, o, tx, ty, tz, feet, arms), here)
            ox, oy, oz = (here + gain @ np.array([mx - ox, my - oy, mz - oz])).tolist()
        if converged:
            break
    return legs, (ox, oy, oz)


def _offset_of(
    pose: BodyPose,
    offset: Array,
    tx: float,
    ty: float,
    tz: float,
    feet: Mapping[Side, Sequence[float]],
    arms: Mapping[Side, Sequence[float]],
) -> Array:
    """g(offset): the CoM's offset in the torso frame for the legs reaching the feet from a
    torso placed by `offset` (flat soles; the Jacobian's estimate only)."""
    legs = {}
    for side in SIDES:
        fx, fy, fz = feet[side]
        position = (fx - (tx - offset[0]), fy - (ty - offset[1]), fz - (tz - offset[2]))
        legs[side] = solve_leg(side, LEVEL, position, 0.0, CLAMP_RAD, YAW_TOLERANCE, 1.0)
    pose.set(joined(legs, arms))
    return pose.com()


def as_arrays(legs: dict[Side, LegAngles]) -> dict[Side, Array]:
    return {side: np.array(angles) for side, angles in legs.items()}
