"""Forward kinematics: the D-H transform of Eq. 1, chains of Eq. 2, NAO's legs and arm.

Homogeneous 4×4 transforms; frames: x forward, y left, z up.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.control.lipm import Array
from common.robot import nao
from common.robot.nao import Side


def dh_transform(a: float, alpha: float, d: float, theta: float) -> Array:
    """Eq. 1: A_i = Rot_z(θ)·Trans_z(d)·Trans_x(a)·Rot_x(α)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_chain(params: Sequence[tuple[float, float, float, float]], thetas: Sequence[float]) -> Array:
    """Eq. 2: T = A_1·A_2·…·A_n for rows (a, α, d, θ offset) and joint angles θ."""
    transform = np.eye(4)
    for (a, alpha, d, offset), theta in zip(params, thetas, strict=True):
        transform = transform @ dh_transform(a, alpha, d, theta + offset)
    return transform


PAPER_RIGHT_ARM_DH = (  # Table 2: (a, α, d, θ offset)
    (0.0, np.pi / 2, 0.0, 0.0),
    (0.0, -np.pi / 2, 0.0, -np.pi / 2),
    (0.0, np.pi / 2, nao.PAPER_D3, 0.0),
    (0.0, -np.pi / 2, 0.0, 0.0),
    (0.0, np.pi / 2, nao.PAPER_D5, -np.pi / 2),
)


def paper_right_arm(thetas: Sequence[float]) -> Array:
    """The right arm of Table 2 (shoulder → hand), V3.2 dimensions as in the paper."""
    return dh_chain(PAPER_RIGHT_ARM_DH, thetas)


def rot_x(angle: float) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_axis(axis: Array, angle: float) -> Array:
    """Rodrigues: rotation by angle about a unit axis."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * (kx @ kx)


def transform(rotation: Array, translation: Array) -> Array:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def hip_yaw_pitch_axis(side: Side) -> Array:
    """NAO's HipYawPitch axis in the torso frame: (0, 1/√2, ∓1/√2) for left / right."""
    return np.array([0.0, np.sqrt(0.5), -side.sign * np.sqrt(0.5)])


def hip_offset(side: Side) -> Array:
    return np.array([0.0, side.sign * nao.HIP_OFFSET_Y, -nao.HIP_OFFSET_Z])


def leg_after_yaw_pitch(q5: Sequence[float] | Array) -> Array:
    """Sole pose in the frame after HipYawPitch: Rx(roll)·Ry(pitch)·Tz(−thigh)·Ry(knee)·
    Tz(−tibia)·Ry(ankle pitch)·Rx(ankle roll)·Tz(−foot height)."""
    hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll = q5
    rotation = rot_x(hip_roll) @ rot_y(hip_pitch)
    position = rotation @ np.array([0.0, 0.0, -nao.THIGH_LENGTH])
    rotation = rotation @ rot_y(knee)
    position = position + rotation @ np.array([0.0, 0.0, -nao.TIBIA_LENGTH])
    rotation = rotation @ rot_y(ankle_pitch) @ rot_x(ankle_roll)
    position = position + rotation @ np.array([0.0, 0.0, -nao.FOOT_HEIGHT])
    return transform(rotation, position)


def leg_fk(side: Side, q6: Sequence[float] | Array) -> Array:
    """Sole pose in the torso frame for the six leg joints (HipYawPitch first)."""
    hyp = rot_axis(hip_yaw_pitch_axis(side), q6[0])
    return transform(hyp, hip_offset(side)) @ leg_after_yaw_pitch(q6[1:])
