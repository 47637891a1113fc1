"""The leg IK written with numpy 3×3 products: the independent reference the scalar core in
common/robot/leg_ik.py is held to (tests/test_leg_ik.py) and timed against
(bench/bench_leg_ik.py). Keep it as it is: its value is that it is a second, plain derivation."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from common.control.lipm import Array
from common.robot import nao
from common.robot.kinematics import hip_offset, hip_yaw_pitch_rotation, rot_x, rot_y
from common.robot.leg_ik import REACH_CLAMP_M, YAW_TOLERANCE, JointLimitError, UnreachableError
from common.robot.nao import LEG_JOINTS, Side, joint_limit


def _xz_angle(x: float, z: float) -> float:
    return math.atan2(x, z)


_ANKLE_IN_SOLE = np.array([0.0, 0.0, nao.FOOT_HEIGHT])


def reference_leg_ik(
    side: Side,
    sole_in_torso: Array,
    hip_yaw_pitch: float = 0.0,
    clamp_rad: float = 0.0,
    yaw_tolerance: float = YAW_TOLERANCE,
    reach_clamp_m: float = REACH_CLAMP_M,
) -> Array:
    """Six leg joint angles (HipYawPitch first) putting the sole at the given torso-frame pose.

    Raises UnreachableError (too far, too close, or needing yaw) and JointLimitError (naming
    the joint, the value and the limits). An angle at most `clamp_rad` beyond its limit is
    clamped to it instead (the sole then misses its pose by that much), and a sole at most
    `reach_clamp_m` beyond the straight leg is reached short along the hip–ankle line; a sole
    turned in roll and pitch may need a little yaw the leg does not have: up to
    `yaw_tolerance` (sin) is left out.
    """
    a, b = nao.THIGH_LENGTH, nao.TIBIA_LENGTH
    hyp = hip_yaw_pitch_rotation(side, hip_yaw_pitch)
    rotation = hyp.T @ sole_in_torso[:3, :3]
    sole = hyp.T @ (sole_in_torso[:3, 3] - hip_offset(side))
    ankle = sole + rotation @ _ANKLE_IN_SOLE
    reach = math.sqrt(float(ankle @ ankle))  # scalars through math: the IK runs ≈ 20× a tick
    if clamp_rad > 0 and a + b < reach <= a + b + reach_clamp_m:
        ankle, reach = ankle * (a + b) / reach, a + b  # a straight knee, the sole a hair short
    if not abs(a - b) <= reach <= a + b:
        raise UnreachableError(
            f"{side} ankle {reach * 1e3:.1f} mm from the hip: reachable {abs(a - b) * 1e3:.1f}"
            f"-{(a + b) * 1e3:.1f} mm"
        )
    cos_knee = min(max((reach**2 - a**2 - b**2) / (2 * a * b), -1.0), 1.0)
    knee = math.acos(cos_knee)
    # hip seen from the ankle: r = R_aᵀ·p_a = Rx(−ρ)·Ry(−(κ+ψ))·v
    r0, r1, r2 = (float(v) for v in rotation.T @ ankle)
    ankle_roll = math.atan2(-r1, -r2)
    w_x, w_z = r0, -math.hypot(r1, r2)
    v_x, v_z = -b * math.sin(knee), -a - b * math.cos(knee)
    ankle_pitch = _xz_angle(v_x, v_z) - _xz_angle(w_x, w_z) - knee
    ankle_pitch = (ankle_pitch + math.pi) % (2 * math.pi) - math.pi
    m = rotation @ rot_x(ankle_roll).T @ rot_y(knee + ankle_pitch).T  # = Rx(hip roll)·Ry(pitch)
    if abs(m[0, 1]) > yaw_tolerance:
        raise UnreachableError(
            f"{side} sole yaw needs {np.degrees(np.arcsin(np.clip(m[0, 1], -1, 1))):.2f}° of hip "
            f"yaw beyond HipYawPitch = {hip_yaw_pitch:.4f} rad"
        )
    hip_pitch = math.atan2(m[0, 2], m[0, 0])
    hip_roll = math.atan2(m[2, 1], m[1, 1])
    angles = np.array([hip_yaw_pitch, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll])
    lows, highs = _leg_limits(side)
    outside = (angles < lows - clamp_rad) | (angles > highs + clamp_rad)
    if outside.any():
        i = int(np.argmax(outside))
        limit, value = joint_limit(side, LEG_JOINTS[i]), angles[i]
        raise JointLimitError(
            f"{limit.name} = {value:.4f} rad is outside [{limit.low}, {limit.high}]"
        )
    return np.clip(angles, lows, highs) if clamp_rad > 0 else angles


@lru_cache(maxsize=2)
def _leg_limits(side: Side) -> tuple[Array, Array]:
    """The leg joints' lower and upper limits (LEG_JOINTS order)."""
    limits = [joint_limit(side, j) for j in LEG_JOINTS]
    return np.array([lim.low for lim in limits]), np.array([lim.high for lim in limits])
