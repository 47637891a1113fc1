"""Analytic leg inverse kinematics for NAO in plain `math` scalars (after Kofinas, Orfanoudakis
& Lagoudakis, "Complete analytical inverse kinematics for NAO", J. Intell. Robot. Syst.
77:251–264, 2015, derived for our chain).

The chain (kinematics.leg_rotations), torso frame, σ = ±1 for left / right:

    R_sole = H(θ)·Rx(φ)·Ry(β)·Ry(κ)·Ry(ψ)·Rx(ρ)
    sole   = hip + H(θ)·Rx(φ)·Ry(β)·(−a·e_z + Ry(κ)·(−b·e_z)) − h·R_sole·e_z

with θ HipYawPitch (H: the turn about (0, 1/√2, −σ/√2)), φ HipRoll, β HipPitch, κ KneePitch,
ψ AnklePitch, ρ AnkleRoll; a, b the thigh and tibia, h the foot height. Solved in order:

1. the ankle from the hip, q = sole + h·R_sole·e_z − hip, and the knee from the law of
   cosines on |q| (H is a rotation: both are free of θ);
2. the hip–ankle line in the foot's axes, r = R_soleᵀ·q = Rx(−ρ)·Ry(−(κ + ψ))·(−a·e_z −
   b·Ry(κ)·e_z) (free of θ too): ρ = atan2(−r_y, −r_z), then ψ from the x–z angles of r and of
   the leg's own hip–ankle line;
3. what is left, M = H(θ)ᵀ·F with F = R_sole·Rx(ρ)ᵀ·Ry(κ + ψ)ᵀ, must be Rx(φ)·Ry(β): φ and β
   from its entries, and M[0, 1] = 0 (Rx·Ry has none), the hip yaw the five joints lack.

A sole the leg reaches only with other hip yaw than θ is unreachable. `solve_leg_pair` finds the
shared θ and the torso's yaw for a pair of turned soles.

Rotations are plain row-major 9-tuples (Mat3) and vectors 3-tuples (Vec3): in this project a
numpy call on a 3×3 costs about 1 µs and a `math` operation on floats about 50 ns.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from common.control.lipm import Array
from common.errors import TandemError
from common.robot import nao
from common.robot.nao import LEG_JOINTS, Side, joint_limit

YAW_TOLERANCE = 1e-6  # rad of residual hip yaw accepted
REACH_CLAMP_M = 0.002  # when clamping: a sole this far beyond a straight leg is reached short
SWING_REACH_CLAMP_M = 0.012  # the same for a swing sole (in the air, a short reach is harmless)

Vec3 = tuple[float, float, float]
Mat3 = tuple[float, float, float, float, float, float, float, float, float]
"""A 3×3 rotation, row-major."""
LegAngles = tuple[float, float, float, float, float, float]
"""A leg's six joint angles (rad) in LEG_JOINTS order, HipYawPitch first."""


class KinematicsError(TandemError):
    """A kinematic target the robot cannot take."""


class UnreachableError(KinematicsError):
    pass


class JointLimitError(KinematicsError):
    pass


_THIGH_M, _TIBIA_M, _FOOT_M = nao.THIGH_LENGTH, nao.TIBIA_LENGTH, nao.FOOT_HEIGHT
_THIGH2, _TIBIA2, _TWO_AB = _THIGH_M**2, _TIBIA_M**2, 2 * _THIGH_M * _TIBIA_M
_STRAIGHT_M = _THIGH_M + _TIBIA_M  # hip to ankle, knee straight
_FOLDED_M = abs(_THIGH_M - _TIBIA_M)  # hip to ankle, knee folded flat
_HIP_Y_M = {side: side.sign * nao.HIP_OFFSET_Y for side in Side}
_HIP_Z_M = nao.HIP_OFFSET_Z  # the hips sit this far below the torso origin
_TWO_PI = 2 * math.pi
_SQRT_HALF = math.sqrt(0.5)
_LIMITS = {side: tuple(joint_limit(side, joint) for joint in LEG_JOINTS) for side in Side}
_BOUNDS = {  # (lows, highs) in LEG_JOINTS order
    side: (tuple(lim.low for lim in limits), tuple(lim.high for lim in limits))
    for side, limits in _LIMITS.items()
}


def as_mat3(rotation: Array) -> Mat3:
    """A numpy (3, 3) rotation as a row-major 9-tuple."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(rotation, float).tolist()
    return (r00, r01, r02, r10, r11, r12, r20, r21, r22)


class Slack(NamedTuple):
    """How far a leg's solution may miss its target (solve_leg): an angle at most `clamp_rad`
    beyond its limit is clamped to it (the sole then misses its pose by that much), and a sole
    at most `reach_clamp_m` beyond the straight leg is reached short along the hip–ankle line
    (only with clamp_rad > 0); a sole turned in roll and pitch may need a little yaw the leg
    does not have: up to `yaw_tolerance` (sin) is left out."""

    clamp_rad: float = 0.0
    yaw_tolerance: float = YAW_TOLERANCE
    reach_clamp_m: float = REACH_CLAMP_M


EXACT = Slack()
"""No clamping: a joint beyond its limit is an error."""


def leg_ik(
    side: Side, sole_in_torso: Array, hip_yaw_pitch: float = 0.0, slack: Slack = EXACT
) -> Array:
    """Six leg joint angles (6,) (HipYawPitch first) putting the sole at a torso-frame pose
    (4, 4): solve_leg for numpy callers."""
    (r00, r01, r02, x), (r10, r11, r12, y), (r20, r21, r22, z) = sole_in_torso[:3].tolist()
    rotation = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
    return np.array(solve_leg(side, rotation, (x, y, z), float(hip_yaw_pitch), slack))


def solve_leg(
    side: Side,
    sole_rotation: Mat3,
    sole_position_m: Vec3,
    hip_yaw_pitch_rad: float = 0.0,
    slack: Slack = EXACT,
) -> LegAngles:
    """Six leg joint angles (HipYawPitch first, as given) putting the sole at a torso-frame
    pose (steps 1–3 of the module's closed form).

    Raises UnreachableError (too far, too close, or needing other hip yaw) and JointLimitError
    (naming the joint, the value and the limits), but for what `slack` lets pass.
    """
    clamp_rad, yaw_tolerance, reach_clamp_m = slack
    ankle = ankle_from_hip(side, sole_rotation, sole_position_m)
    knee, ankle_pitch, ankle_roll = _knee_and_ankle(
        side, sole_rotation, ankle, clamp_rad, reach_clamp_m
    )
    hip_roll, hip_pitch = _hip_roll_pitch(
        side, sole_rotation, hip_yaw_pitch_rad, knee + ankle_pitch, ankle_roll, yaw_tolerance
    )
    angles = (hip_yaw_pitch_rad, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll)
    return _within_limits(side, angles, clamp_rad)


def ankle_from_hip(side: Side, sole_rotation: Mat3, sole_position_m: Vec3) -> Vec3:
    """q = sole + h·R_sole·e_z − hip (torso frame): the ankle seen from the hip."""
    x, y, z = sole_position_m
    return (
        x + sole_rotation[2] * _FOOT_M,
        (y - _HIP_Y_M[side]) + sole_rotation[5] * _FOOT_M,
        (z + _HIP_Z_M) + sole_rotation[8] * _FOOT_M,
    )


def _knee_and_ankle(
    side: Side, sole_rotation: Mat3, ankle: Vec3, clamp_rad: float, reach_clamp_m: float
) -> tuple[float, float, float]:
    """Knee, ankle pitch and ankle roll (steps 1–2): the knee by the law of cosines on the
    hip–ankle distance, the ankle's two angles from the hip seen from the ankle."""
    x, y, z = ankle
    reach = math.sqrt(x * x + y * y + z * z)
    if clamp_rad > 0 and _STRAIGHT_M < reach <= _STRAIGHT_M + reach_clamp_m:
        x, y, z = x * _STRAIGHT_M / reach, y * _STRAIGHT_M / reach, z * _STRAIGHT_M / reach
        reach = _STRAIGHT_M  # a straight knee, the sole a hair short
    if not _FOLDED_M <= reach <= _STRAIGHT_M:
        raise UnreachableError(
            f"{side} ankle {reach * 1e3:.1f} mm from the hip: reachable {_FOLDED_M * 1e3:.1f}"
            f"-{_STRAIGHT_M * 1e3:.1f} mm"
        )
    cos_knee = (reach**2 - _THIGH2 - _TIBIA2) / _TWO_AB
    knee = math.acos(-1.0 if cos_knee < -1.0 else 1.0 if cos_knee > 1.0 else cos_knee)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = sole_rotation
    r_x = r00 * x + r10 * y + r20 * z  # r = R_soleᵀ·q
    r_y = r01 * x + r11 * y + r21 * z
    r_z = r02 * x + r12 * y + r22 * z
    ankle_roll = math.atan2(-r_y, -r_z)
    leg = math.atan2(-_TIBIA_M * math.sin(knee), -_THIGH_M - _TIBIA_M * math.cos(knee))
    ankle_pitch = leg - math.atan2(r_x, -math.hypot(r_y, r_z)) - knee
    return knee, (ankle_pitch + math.pi) % _TWO_PI - math.pi, ankle_roll


def _hip_roll_pitch(
    side: Side,
    sole_rotation: Mat3,
    hip_yaw_pitch_rad: float,
    knee_ankle_pitch: float,
    ankle_roll: float,
    yaw_tolerance: float,
) -> tuple[float, float]:
    """Hip roll and pitch (step 3) from M = H(θ)ᵀ·F, F = R_sole·Rx(ρ)ᵀ·Ry(κ + ψ)ᵀ; refused if
    |M[0, 1]| (the hip yaw the five joints lack) exceeds `yaw_tolerance`.

    H(θ) by Rodrigues about k = (0, 1, −σ)/√2, with c = cos θ, s = sin θ, v = (1 − c)/2:
        H = [[c, σs/√2, s/√2], [−σs/√2, 1 − v, −σv], [−s/√2, −σv, 1 − v]],
    so M[0, j] = c·F[0, j] − (s/√2)·(σ·F[1, j] + F[2, j]) and
    M[1, 1], M[2, 1] = Hᵀ's rows 1 and 2 on F's column 1.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = sole_rotation
    c_r, s_r = math.cos(ankle_roll), math.sin(ankle_roll)
    c_p, s_p = math.cos(knee_ankle_pitch), math.sin(knee_ankle_pitch)
    g02 = r01 * s_r + r02 * c_r  # G = R_sole·Rx(ρ)ᵀ: column 0 is R_sole's
    f00, f01, f02 = r00 * c_p + g02 * s_p, r01 * c_r - r02 * s_r, g02 * c_p - r00 * s_p
    f11, f21 = r11 * c_r - r12 * s_r, r21 * c_r - r22 * s_r
    if hip_yaw_pitch_rad == 0.0:  # H = I: M = F exactly
        m00, m01, m02, m11, m21 = f00, f01, f02, f11, f21
    else:
        sign = side.sign
        g12, g22 = r11 * s_r + r12 * c_r, r21 * s_r + r22 * c_r
        f10, f12 = r10 * c_p + g12 * s_p, g12 * c_p - r10 * s_p
        f20, f22 = r20 * c_p + g22 * s_p, g22 * c_p - r20 * s_p
        c, s = math.cos(hip_yaw_pitch_rad), math.sin(hip_yaw_pitch_rad)
        s_half, v = s * _SQRT_HALF, (1.0 - c) / 2
        m00 = c * f00 - s_half * (sign * f10 + f20)
        m01 = c * f01 - s_half * (sign * f11 + f21)
        m02 = c * f02 - s_half * (sign * f12 + f22)
        m11 = sign * s_half * f01 + (1.0 - v) * f11 - sign * v * f21
        m21 = s_half * f01 - sign * v * f11 + (1.0 - v) * f21
    if abs(m01) > yaw_tolerance:
        raise UnreachableError(
            f"{side} sole yaw needs {math.degrees(math.asin(min(max(m01, -1.0), 1.0))):.2f}° of "
            f"hip yaw beyond HipYawPitch = {hip_yaw_pitch_rad:.4f} rad"
        )
    return math.atan2(m21, m11), math.atan2(m02, m00)


def _within_limits(side: Side, angles: LegAngles, clamp_rad: float) -> LegAngles:
    """The angles, each clamped to its joint's limits when at most `clamp_rad` beyond; the first
    joint further out (LEG_JOINTS order) raises JointLimitError."""
    lows, highs = _BOUNDS[side]
    for i, value in enumerate(angles):
        if value < lows[i] - clamp_rad or value > highs[i] + clamp_rad:
            limit = _LIMITS[side][i]
            raise JointLimitError(
                f"{limit.name} = {value:.4f} rad is outside [{limit.low}, {limit.high}]"
            )
    if clamp_rad <= 0:
        return angles
    return (
        _clamped(angles[0], lows[0], highs[0]),
        _clamped(angles[1], lows[1], highs[1]),
        _clamped(angles[2], lows[2], highs[2]),
        _clamped(angles[3], lows[3], highs[3]),
        _clamped(angles[4], lows[4], highs[4]),
        _clamped(angles[5], lows[5], highs[5]),
    )


def _clamped(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


PAIR_TOLERANCE_RAD = 1e-10  # |θ_L − θ_R| at which both legs' HipYawPitch count as one
PAIR_MAX_ITERATIONS = 8  # Newton steps on the torso's yaw before the pair is refused
_HIP_YAW_PITCH = joint_limit(Side.LEFT, "HipYawPitch")  # one motor: the right's is the same


class SoleTarget(NamedTuple):
    """A sole's target in the robot frame: position (m), yaw about z (rad), and an optional
    `tilt` (a rotation in the torso frame, e.g. levelling a swing sole against a sloped floor)
    left-multiplying its torso-frame rotation: R_sole = tilt·Rz(yaw − τ) for a torso yawed τ."""

    position_m: Vec3
    yaw_rad: float = 0.0
    tilt: Mat3 | None = None


class LegPair(NamedTuple):
    """Both legs' angles (one HipYawPitch in both), the torso's yaw (rad, robot frame) they
    were solved for, that yaw less the soles' mean yaw (the next tick's warm start), and the
    Newton steps it took."""

    left: LegAngles
    right: LegAngles
    hip_yaw_pitch_rad: float
    torso_yaw_rad: float
    yaw_offset_rad: float
    iterations: int


def solve_leg_pair(
    torso_m: Vec3,
    left: SoleTarget,
    right: SoleTarget,
    start_offset_rad: float = 0.0,
    clamp_rad: float = 0.0,
    reach_clamp_m: tuple[float, float] = (REACH_CLAMP_M, REACH_CLAMP_M),
    tolerance_rad: float = PAIR_TOLERANCE_RAD,
    max_iterations: int = PAIR_MAX_ITERATIONS,
) -> LegPair:
    """Both legs' angles putting both soles exactly at their robot-frame targets, the torso at
    `torso_m` upright (roll = pitch = 0) and yawed by whatever τ makes the one HipYawPitch θ
    serve both legs.

    For a torso yawed τ a sole's torso-frame target is R = tilt·Rz(yaw − τ), p = Rz(−τ)·(sole −
    torso). Each leg's five other joints realise it only for the θ that zeroes its residual
    hip yaw M[0, 1] (solve_leg): that θ is closed-form, θ_side(τ) (hip_yaw_pitch_for). The
    pair's two equations in (θ, τ) are so one in τ, h(τ) = θ_L(τ) − θ_R(τ) = 0, solved by
    Newton with the exact slope h′ = θ_L′ − θ_R′. HipYawPitch turns the feet in opposite
    yaw directions (θ > 0 turns both toes in: the left sole by about −θ/√2, the right by +θ/√2)
    and τ both the same way, so h′ ≈ 2√2 and h is monotonic: one root, and for soles turned
    mirror-alike about the torso (e.g. flat soles with mirrored ankle rolls) it is at the
    mean of the two yaws. Newton starts at that mean plus `start_offset_rad`: the previous
    tick's yaw_offset_rad (τ less the mean yaw), which the feet's geometry changes slowly,
    warm-starts a tick in one step or two. θ is no start value: it follows from τ. Untilted
    soles of one yaw ψ need no step: τ = ψ, θ = 0 (both soles are then unturned in the torso
    frame, where M[0, 1] = 0 exactly).

    `clamp_rad` and `reach_clamp_m` (left, right) as in Slack, for the five joints below
    HipYawPitch; HipYawPitch itself is never clamped (both soles would miss their yaws).
    Raises JointLimitError for a θ outside HipYawPitch's (asymmetric) limits or a leg joint
    outside its own, UnreachableError for a sole out of a leg's reach or a yaw that does not
    converge; each message names the foot or joint, with the pair's θ and τ.
    """
    mean_yaw = 0.5 * (left.yaw_rad + right.yaw_rad)
    if left.tilt is None and right.tilt is None and left.yaw_rad == right.yaw_rad:
        theta, torso_yaw, iterations = 0.0, left.yaw_rad, 0
    else:
        theta, torso_yaw, iterations = _shared_hip_yaw_pitch(
            torso_m, left, right, mean_yaw + start_offset_rad, tolerance_rad, max_iterations
        )
    rotation_l, position_l = sole_in_torso(torso_m, left, torso_yaw)
    rotation_r, position_r = sole_in_torso(torso_m, right, torso_yaw)
    _check_hip_yaw_pitch(theta, torso_yaw, left, right)
    try:
        slack_l, slack_r = (Slack(clamp_rad, YAW_TOLERANCE, reach) for reach in reach_clamp_m)
        angles_l = solve_leg(Side.LEFT, rotation_l, position_l, theta, slack_l)
        angles_r = solve_leg(Side.RIGHT, rotation_r, position_r, theta, slack_r)
    except KinematicsError as exc:
        raise type(exc)(
            f"{exc} (the pair's HipYawPitch {theta:.4f} rad, torso yaw {torso_yaw:.4f} rad)"
        ) from None
    return LegPair(angles_l, angles_r, theta, torso_yaw, torso_yaw - mean_yaw, iterations)


def _shared_hip_yaw_pitch(
    torso_m: Vec3,
    left: SoleTarget,
    right: SoleTarget,
    torso_yaw_rad: float,
    tolerance_rad: float,
    max_iterations: int,
) -> tuple[float, float, int]:
    """(θ, τ, Newton steps) with θ_L(τ) = θ_R(τ) = θ to `tolerance_rad`, from τ = torso_yaw_rad.

    A step from a gap g lands at a gap of about K·g², K = |h″| / (2h′²) (≤ 0.41 over soles
    within ±0.6 rad of yaw and τ within ±0.7 rad); from g ≤ √tolerance that is within the
    tolerance for any K ≤ 1, so that last step is not evaluated again: both legs' θ are carried
    along their slopes, where the step makes them equal.
    """
    torso_yaw, iterations = torso_yaw_rad, 0
    last_step_gap = math.sqrt(tolerance_rad)
    while True:
        theta_l, slope_l = hip_yaw_pitch_for(Side.LEFT, *sole_in_torso(torso_m, left, torso_yaw))
        theta_r, slope_r = hip_yaw_pitch_for(Side.RIGHT, *sole_in_torso(torso_m, right, torso_yaw))
        gap = theta_l - theta_r
        if abs(gap) <= tolerance_rad:
            return 0.5 * (theta_l + theta_r), torso_yaw, iterations
        if iterations == max_iterations or not slope_l - slope_r > 0:
            raise UnreachableError(
                f"no HipYawPitch serves both soles (left yaw {math.degrees(left.yaw_rad):.1f}°, "
                f"right {math.degrees(right.yaw_rad):.1f}°): after {iterations} steps the legs "
                f"want {theta_l:.4f} and {theta_r:.4f} rad at torso yaw {torso_yaw:.4f} rad"
            )
        step = -gap / (slope_l - slope_r)
        torso_yaw += step
        iterations += 1
        if abs(gap) <= last_step_gap:
            theta = 0.5 * ((theta_l + slope_l * step) + (theta_r + slope_r * step))
            return theta, torso_yaw, iterations


def sole_in_torso(torso_m: Vec3, target: SoleTarget, torso_yaw_rad: float) -> tuple[Mat3, Vec3]:
    """A sole's target in the frame of a torso at `torso_m` yawed `torso_yaw_rad`:
    R = tilt·Rz(yaw − τ), p = Rz(−τ)·(sole − torso)."""
    c, s = math.cos(target.yaw_rad - torso_yaw_rad), math.sin(target.yaw_rad - torso_yaw_rad)
    tilt = target.tilt
    if tilt is None:
        rotation: Mat3 = (c, 0.0 - s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)  # 0 − s: no −0.0 at yaw 0
    else:
        t00, t01, t02, t10, t11, t12, t20, t21, t22 = tilt
        rotation = (
            t00 * c + t01 * s,
            t01 * c - t00 * s,
            t02,
            t10 * c + t11 * s,
            t11 * c - t10 * s,
            t12,
            t20 * c + t21 * s,
            t21 * c - t20 * s,
            t22,
        )
    x, y, z = target.position_m
    tx, ty, tz = torso_m
    dx, dy = x - tx, y - ty
    c, s = math.cos(torso_yaw_rad), math.sin(torso_yaw_rad)
    return rotation, (c * dx + s * dy, c * dy - s * dx, z - tz)


def hip_yaw_pitch_for(
    side: Side, sole_rotation: Mat3, sole_position_m: Vec3
) -> tuple[float, float]:
    """The HipYawPitch θ (rad) with which this leg reaches a torso-frame sole pose exactly, and
    dθ/dτ, its rate as the torso yaws by τ (the pose turning by −τ about the torso's z).

    M[0, 1] = (H(θ)·e_x)·(F·e_y) (solve_leg, step 3), with H(θ)·e_x = (c, −σs/√2, −s/√2) and
    F·e_y = R·Rx(ρ)ᵀ·e_y = R·(0, cos ρ, −sin ρ) = f (Ry's turn leaves e_y be: only the ankle
    roll ρ matters), so M[0, 1] = 0 is tan θ = n / d with n = f_x, d = (σ·f_y + f_z)/√2:
    θ = atan2(σn, σd), the root within ±π/2 (which holds HipYawPitch's limits), since
    σd = cos θ·cos(φ − σπ/4) > 0 for θ and the hip roll φ within theirs.

    The rate: dR/dτ = −R·[e_z]×, dp/dτ = −e_z × p give dr/dτ = e_z × (r − h·e_z) −
    Rᵀ·(e_z × p) for r = Rᵀ·q (the ankle from the hip in the foot's axes), so dρ/dτ =
    (r_z·r_y′ − r_y·r_z′) / (r_y² + r_z²), df/dτ = cos ρ·R·e_x + ρ′·R·(0, −sin ρ, −cos ρ), and
    dθ/dτ = (d·n′ − n·d′) / (n² + d²).
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = sole_rotation
    p_x, p_y, p_z = sole_position_m
    x = p_x + r02 * _FOOT_M  # q, as ankle_from_hip (inline: this runs per Newton step)
    y = (p_y - _HIP_Y_M[side]) + r12 * _FOOT_M
    z = (p_z + _HIP_Z_M) + r22 * _FOOT_M
    r_x = r00 * x + r10 * y + r20 * z
    r_y = r01 * x + r11 * y + r21 * z
    r_z = r02 * x + r12 * y + r22 * z
    ry_rz2 = r_y * r_y + r_z * r_z
    length = math.sqrt(ry_rz2)
    c, s = -r_z / length, -r_y / length  # cos ρ, sin ρ for ρ = atan2(−r_y, −r_z)
    sign = side.sign
    n = r01 * c - r02 * s
    d = (sign * (r11 * c - r12 * s) + (r21 * c - r22 * s)) * _SQRT_HALF
    dr_y = r_x - (r11 * p_x - r01 * p_y)  # Rᵀ·(e_z × p), e_z × p = (−p_y, p_x, 0)
    dr_z = r02 * p_y - r12 * p_x
    d_roll = (r_z * dr_y - r_y * dr_z) / ry_rz2
    dn = c * r00 - d_roll * (r01 * s + r02 * c)
    dd = (
        sign * (c * r10 - d_roll * (r11 * s + r12 * c)) + (c * r20 - d_roll * (r21 * s + r22 * c))
    ) * _SQRT_HALF
    return math.atan2(sign * n, sign * d), (d * dn - n * dd) / (n * n + d * d)


def _check_hip_yaw_pitch(
    theta: float, torso_yaw_rad: float, left: SoleTarget, right: SoleTarget
) -> None:
    """Refuses a shared HipYawPitch outside its limits (the same for both legs: one motor)."""
    limit = _HIP_YAW_PITCH
    if not limit.low <= theta <= limit.high:
        raise JointLimitError(
            f"HipYawPitch (one motor, both legs) = {theta:.4f} rad is outside [{limit.low}, "
            f"{limit.high}]: the soles (left yaw {math.degrees(left.yaw_rad):.1f}°, right "
            f"{math.degrees(right.yaw_rad):.1f}°) are turned {'in' if theta > 0 else 'out'} "
            f"further than it turns them (torso yaw {torso_yaw_rad:.4f} rad)"
        )
