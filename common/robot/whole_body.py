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

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from common.control.lipm import Array
from common.robot.leg_ik import (
    REACH_CLAMP_M,
    SWING_REACH_CLAMP_M,
    LegAngles,
    Mat3,
    Slack,
    SoleTarget,
    solve_leg,
    solve_leg_pair,
)
from common.robot.model import BodyPose
from common.robot.nao import SIDES, Side

COM_IN_TORSO = (0.0, 0.0, -0.0355)  # NAO's CoM with straight legs: the cold start's offset
ITERATIONS = 6  # the CoM moves ≪ 1 µm after this many
TOLERANCE_M = 1e-6  # stop once the CoM in the torso moves less than 1 µm
CLAMP_RAD = 0.03  # joint targets this close beyond a limit are clamped, not refused
YAW_TOLERANCE = 1e-2  # a loaded sole may miss this much yaw (sin, ≈ 0.6°)
SWING_YAW_TOLERANCE = 0.05  # a levelled swing sole this much (sin, ≈ 3°): it lands flat
STANCE_SLACK = Slack(CLAMP_RAD, YAW_TOLERANCE, REACH_CLAMP_M)
SWING_SLACK = Slack(CLAMP_RAD, SWING_YAW_TOLERANCE, SWING_REACH_CLAMP_M)
_ESTIMATE_SLACK = Slack(CLAMP_RAD, YAW_TOLERANCE, 1.0)  # any reach: for the Jacobian's estimate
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


class TorsoYaw:
    """The torso's yaw of the last yawed solve (rad, robot frame) and its offset from the
    soles' mean yaw: the next tick's warm start (solve_leg_pair)."""

    def __init__(self) -> None:
        self.yaw_rad = 0.0
        self.offset_rad = 0.0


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
    yaws: Mapping[Side, float] | None = None,
    torso_yaw: TorsoYaw | None = None,
) -> tuple[dict[Side, LegAngles], tuple[float, float, float]]:
    """Both legs' angles and the CoM's offset in the torso frame they converged to (see the
    module docstring); `pose` is left at the solution. `feet` are the soles' (x, y, z) in the
    robot frame; `sole_rotations` turn a sole in the torso frame (a swing sole levelled
    against the floor); the `swing` leg may fall short of its sole by SWING_REACH_CLAMP_M.
    With `newton` the guess is corrected by Newton's step (see the module docstring), else it
    takes the offset the legs gave (a plain fixed-point round).

    `yaws` turn the soles about z (rad, robot frame): both legs are then solved together
    (solve_leg_pair), one HipYawPitch for both, the torso yawed as that needs, and the torso
    placed so that the CoM's offset, turned with it, puts the CoM on target; `torso_yaw`
    carries that yaw from one tick to the next."""
    if yaws is not None and (yaws[Side.LEFT] != 0.0 or yaws[Side.RIGHT] != 0.0):
        target = (float(com_m[0]), float(com_m[1]), com_height_m)
        return _solve_yawed(
            pose, target, feet, arms, yaws, sole_rotations, start_offset, swing, iterations,
            tolerance_m, newton, torso_yaw or TorsoYaw(),
        )  # fmt: skip
    if torso_yaw is not None:
        torso_yaw.yaw_rad = torso_yaw.offset_rad = 0.0
    ox, oy, oz = COM_IN_TORSO if start_offset is None else start_offset
    tx, ty, tz = float(com_m[0]), float(com_m[1]), com_height_m
    left_arm, right_arm = list(arms[Side.LEFT]), list(arms[Side.RIGHT])
    legs: dict[Side, LegAngles] = {}
    for _ in range(iterations):  # fixed-point (or Newton) rounds on the CoM's offset
        legs = _legs_from((tx - ox, ty - oy, tz - oz), feet, sole_rotations, swing)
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


def _legs_from(
    torso: tuple[float, float, float],
    feet: Mapping[Side, Sequence[float]],
    sole_rotations: dict[Side, Mat3] | None,
    swing: Side | None,
) -> dict[Side, LegAngles]:
    """Each leg's angles from the torso's origin (robot frame, torso unyawed) to its sole."""
    px, py, pz = torso
    legs = {}
    for side in SIDES:
        fx, fy, fz = feet[side]
        rotation = LEVEL
        if sole_rotations is not None and side in sole_rotations:
            rotation = sole_rotations[side]
        slack = SWING_SLACK if side is swing else STANCE_SLACK
        legs[side] = solve_leg(side, rotation, (fx - px, fy - py, fz - pz), 0.0, slack)
    return legs


def _solve_yawed(
    pose: BodyPose,
    target: tuple[float, float, float],
    feet: Mapping[Side, Sequence[float]],
    arms: Mapping[Side, Sequence[float]],
    yaws: Mapping[Side, float],
    sole_rotations: dict[Side, Mat3] | None,
    start_offset: Sequence[float] | None,
    swing: Side | None,
    iterations: int,
    tolerance_m: float,
    newton: OffsetNewton | None,
    torso_yaw: TorsoYaw,
) -> tuple[dict[Side, LegAngles], tuple[float, float, float]]:
    """solve() for turned soles: the torso at target − Rz(τ)·offset, both legs by
    solve_leg_pair (which sets τ), the offset corrected as in solve()."""
    ox, oy, oz = COM_IN_TORSO if start_offset is None else start_offset
    tx, ty, tz = target
    left_arm, right_arm = list(arms[Side.LEFT]), list(arms[Side.RIGHT])
    tilts = sole_rotations or {}
    targets = {
        side: SoleTarget(
            (float(feet[side][0]), float(feet[side][1]), float(feet[side][2])),
            float(yaws[side]),
            tilts.get(side),
        )
        for side in SIDES
    }
    reach = tuple(SWING_REACH_CLAMP_M if side is swing else REACH_CLAMP_M for side in SIDES)
    yaw = torso_yaw.yaw_rad
    legs: dict[Side, LegAngles] = {}
    for _ in range(iterations):
        c, s = math.cos(yaw), math.sin(yaw)
        torso = (tx - (c * ox - s * oy), ty - (s * ox + c * oy), tz - oz)
        pair = solve_leg_pair(
            torso,
            targets[Side.LEFT],
            targets[Side.RIGHT],
            torso_yaw.offset_rad,
            CLAMP_RAD,
            (reach[0], reach[1]),
        )
        yaw = pair.torso_yaw_rad
        torso_yaw.yaw_rad, torso_yaw.offset_rad = yaw, pair.yaw_offset_rad
        legs = {Side.LEFT: pair.left, Side.RIGHT: pair.right}
        pose.set([*pair.left, *left_arm, *pair.right, *right_arm])
        mx, my, mz = pose.com().tolist()
        converged = max(abs(mx - ox), abs(my - oy), abs(mz - oz)) < tolerance_m
        if converged or newton is None or newton.gain is None:
            ox, oy, oz = mx, my, mz
        else:
            here = np.array([ox, oy, oz])
            ox, oy, oz = (here + newton.gain @ np.array([mx - ox, my - oy, mz - oz])).tolist()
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
        legs[side] = solve_leg(side, LEVEL, position, 0.0, _ESTIMATE_SLACK)
    pose.set(joined(legs, arms))
    return pose.com()


def as_arrays(legs: dict[Side, LegAngles]) -> dict[Side, Array]:
    return {side: np.array(angles) for side, angles in legs.items()}
