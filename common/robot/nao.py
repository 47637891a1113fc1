"""Public NAO H25 facts (docs/nao.md, with their sources): lengths, masses, limits, FSR sites.

Lengths in m, angles in rad, masses in kg. Left side given; the right mirrors y and the roll
joints' limits.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import lru_cache

NECK_OFFSET_Z = 0.1265
SHOULDER_OFFSET_Y = 0.098
SHOULDER_OFFSET_Z = 0.100
UPPER_ARM_LENGTH = 0.105
ELBOW_OFFSET_Y = 0.015
LOWER_ARM_LENGTH = 0.05595
HAND_OFFSET_X = 0.05775
HAND_OFFSET_Z = 0.01231
HIP_OFFSET_Y = 0.050
HIP_OFFSET_Z = 0.085
THIGH_LENGTH = 0.100
TIBIA_LENGTH = 0.1029
FOOT_HEIGHT = 0.04519

# the paper's right-arm D-H (Table 2) uses NAO V3.2 arm numbers
PAPER_D3 = 0.090
PAPER_D5 = 0.10855

TOTAL_MASS_KG = 5.305

# The joints' position servos (kp N·m/rad, kv N·m·s/rad, torque limit N·m) and every joint's
# passive damping (N·m·s/rad) and armature (kg·m²): Tandem's choice for MuJoCo position servos
# (NAO publishes no servo model: docs/nao.md). simhost builds its actuators from these; the robot
# reads its arms' load from the servos' position errors with the same stiffness
# (common/robot/hand_load.py).
LEG_SERVO = (300.0, 3.0, 15.0)
ARM_SERVO = (30.0, 0.3, 6.0)
HEAD_SERVO = (10.0, 0.1, 2.0)
JOINT_DAMPING_NMS = 0.3
JOINT_ARMATURE_KGM2 = 0.005
WALKING_COM_HEIGHT = 0.26

SOLE_X = (-0.047, 0.11)  # sole outline in the ankle frame, left foot
SOLE_Y_LEFT = (-0.038, 0.050)
FSR_LEFT = {  # sensor positions in the ankle frame (x, y), z = −0.04511
    "FL": (0.07025, 0.0299),
    "FR": (0.07025, -0.0231),
    "RL": (-0.03025, 0.0299),
    "RR": (-0.02965, -0.0191),
}
FSR_ORDER = ("FL", "FR", "RL", "RR")

HEAD_JOINTS = ("HeadYaw", "HeadPitch")
HEAD_LIMITS = {"HeadYaw": (-2.0857, 2.0857), "HeadPitch": (-0.672, 0.515)}  # positive pitch: down


class Side(enum.StrEnum):
    LEFT = "left"
    RIGHT = "right"

    # plain attributes of each member, set below (a property costs the tick ~0.3–0.6 µs a read)
    sign: float  # +1 left, −1 right
    other: Side  # the other side


Side.LEFT.sign, Side.RIGHT.sign = 1.0, -1.0
Side.LEFT.other, Side.RIGHT.other = Side.RIGHT, Side.LEFT


SIDES = (Side.LEFT, Side.RIGHT)  # iterating the tuple is far cheaper than the enum (hot paths)
SIDE_NAMED = {side.value: side for side in SIDES}  # Side(name) as a lookup (hot paths)


@dataclass(frozen=True)
class JointLimit:
    name: str
    low: float
    high: float

    def contains(self, value: float, tolerance: float = 1e-9) -> bool:
        return self.low - tolerance <= value <= self.high + tolerance


LEG_JOINTS = ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")
ARM_JOINTS = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll", "WristYaw")

_LEFT_LIMITS = {
    "HipYawPitch": (-1.1453, 0.7407),
    "HipRoll": (-0.3794, 0.7905),
    "HipPitch": (-1.5359, 0.4840),
    "KneePitch": (-0.0923, 2.1126),
    "AnklePitch": (-1.1894, 0.9226),
    "AnkleRoll": (-0.3978, 0.7690),
    "ShoulderPitch": (-2.0857, 2.0857),
    "ShoulderRoll": (-0.3142, 1.3265),
    "ElbowYaw": (-2.0857, 2.0857),
    "ElbowRoll": (-1.5446, -0.0349),
    "WristYaw": (-1.8238, 1.8238),
}
_MIRRORED = {"HipRoll", "AnkleRoll", "ShoulderRoll", "ElbowRoll", "ElbowYaw"}


@lru_cache(maxsize=64)
def joint_limit(side: Side, joint: str) -> JointLimit:
    """Limits of a joint on one side (the right mirrors roll and elbow-yaw joints)."""
    low, high = _LEFT_LIMITS[joint]
    if side is Side.RIGHT and joint in _MIRRORED:
        low, high = -high, -low
    prefix = "L" if side is Side.LEFT else "R"
    return JointLimit(f"{prefix}{joint}", low, high)


def fsr_positions(side: Side) -> list[tuple[float, float]]:
    """FSR (x, y) in the ankle frame, in FSR_ORDER; the right foot mirrors y."""
    return [(x, side.sign * y) for x, y in (FSR_LEFT[name] for name in FSR_ORDER)]


JOINT_ORDER: tuple[str, ...] = tuple(
    f"{'L' if side is Side.LEFT else 'R'}{joint}"
    for side in (Side.LEFT, Side.RIGHT)
    for joint in (*LEG_JOINTS, *ARM_JOINTS)
)
"""The order of JointCommand.positions and Sensors.joint_angles (22 joints; head excluded)."""
