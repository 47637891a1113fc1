"""Forward kinematics: the D-H transform of Eq. 1, chains of Eq. 2, NAO's legs and arm.

Homogeneous 4×4 transforms; frames: x forward, y left, z up.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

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
    c, s = math.cos(angle), math.sin(angle)  # scalars: math is 5× numpy's per call
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> Array:
    c, s = math.cos(angle), math.sin(angle)  # scalars: math is 5× numpy's per call
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> Array:
    c, s = math.cos(angle), math.sin(angle)  # scalars: math is 5× numpy's per call
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


_IDENTITY3 = np.eye(3)


def transform(rotation: Array, translation: Array) -> Array:
    out = np.zeros((4, 4))
    out[:3, :3] = rotation
    out[:3, 3] = translation
    out[3, 3] = 1.0
    return out


@lru_cache(maxsize=2)
def _hip_yaw_pitch_skew(side: Side) -> tuple[Array, Array]:
    """K and K² of the HipYawPitch axis (Rodrigues, precomputed per side)."""
    k = hip_yaw_pitch_axis(side)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return kx, kx @ kx


def hip_yaw_pitch_axis(side: Side) -> Array:
    """NAO's HipYawPitch axis in the torso frame: (0, 1/√2, ∓1/√2) for left / right."""
    return np.array([0.0, np.sqrt(0.5), -side.sign * np.sqrt(0.5)])


def hip_offset(side: Side) -> Array:
    return _hip_offset(side).copy()


@lru_cache(maxsize=2)
def _hip_offset(side: Side) -> Array:
    return np.array([0.0, side.sign * nao.HIP_OFFSET_Y, -nao.HIP_OFFSET_Z])


def hip_yaw_pitch_rotation(side: Side, angle: float) -> Array:
    """Rodrigues' rotation by angle about HipYawPitch's (unit) axis, from its precomputed
    skew matrices."""
    kx, kx2 = _hip_yaw_pitch_skew(side)
    return _IDENTITY3 + math.sin(angle) * kx + (1 - math.cos(angle)) * kx2


def leg_rotations(side: Side, q6: Sequence[float] | Array) -> tuple[Array, Array]:
    """(6, 3, 3) rotations and (6, 3) origins of leg_frames' links (the hot path of the IK's
    CoM: composed as 3×3 rotations and offsets, not 4×4 products)."""
    hyp, roll, pitch, knee, ankle_pitch, ankle_roll = (float(v) for v in q6)
    rotations = np.empty((6, 3, 3))
    rotations[0] = hip_yaw_pitch_rotation(side, hyp)
    for i, turn in enumerate(
        (rot_x(roll), rot_y(pitch), rot_y(knee), rot_y(ankle_pitch), rot_x(ankle_roll)), 1
    ):
        np.matmul(rotations[i - 1], turn, out=rotations[i])
    origins = np.empty((6, 3))
    origins[0:3] = _hip_offset(side)
    origins[3] = origins[0] - nao.THIGH_LENGTH * rotations[2][:, 2]  # the knee
    origins[4:6] = origins[3] - nao.TIBIA_LENGTH * rotations[3][:, 2]  # the ankle
    return rotations, origins


def leg_frames(side: Side, q6: Sequence[float] | Array) -> list[Array]:
    """Torso-frame pose of the link after each leg joint: pelvis (HipYawPitch), hip (roll),
    thigh (pitch), tibia (knee), ankle (pitch), foot (roll)."""
    rotations, origins = leg_rotations(side, q6)
    return [transform(r, p) for r, p in zip(rotations, origins, strict=True)]


def leg_fk(side: Side, q6: Sequence[float] | Array) -> Array:
    """Sole pose in the torso frame for the six leg joints (HipYawPitch first)."""
    rotations, origins = leg_rotations(side, q6)
    foot = rotations[-1]
    return transform(foot, origins[-1] - nao.FOOT_HEIGHT * foot[:, 2])


def arm_rotations(side: Side, q5: Sequence[float] | Array) -> tuple[Array, Array]:
    """(5, 3, 3) rotations and (5, 3) origins of arm_frames' links (3×3 compositions)."""
    s = side.sign
    shoulder_pitch, shoulder_roll, elbow_yaw, elbow_roll, wrist_yaw = (float(v) for v in q5)
    rotations = np.empty((5, 3, 3))
    rotations[0] = rot_y(shoulder_pitch)
    for i, turn in enumerate(
        (rot_z(shoulder_roll), rot_x(elbow_yaw), rot_z(elbow_roll), rot_x(wrist_yaw)), 1
    ):
        np.matmul(rotations[i - 1], turn, out=rotations[i])
    origins = np.empty((5, 3))
    origins[0:2] = (0.0, s * nao.SHOULDER_OFFSET_Y, nao.SHOULDER_OFFSET_Z)
    upper_arm = np.array([nao.UPPER_ARM_LENGTH, s * nao.ELBOW_OFFSET_Y, 0.0])
    origins[2:4] = origins[0] + rotations[1] @ upper_arm  # the elbow
    origins[4] = origins[2] + nao.LOWER_ARM_LENGTH * rotations[3][:, 0]  # the wrist
    return rotations, origins


def arm_frames(side: Side, q5: Sequence[float] | Array) -> list[Array]:
    """Torso-frame pose of the link after each arm joint: shoulder (pitch), biceps (roll),
    elbow (yaw), forearm (roll), wrist (yaw)."""
    rotations, origins = arm_rotations(side, q5)
    return [transform(r, p) for r, p in zip(rotations, origins, strict=True)]
