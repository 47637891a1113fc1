"""The primitive NAO's mass distribution: each link's mass (NAO V5 URDF: docs/nao.md) and its
centre of mass in the link's frame (the centre of the primitive that carries it).

One table for both sides of the hardware interface: simhost builds its MuJoCo bodies from it,
and the robot estimates its whole-body CoM from it and its joint angles.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from common.robot import nao
from common.robot.nao import Side


@dataclass(frozen=True)
class Link:
    mass_kg: float
    com_m: tuple[float, float, float]  # in the frame after the joint that moves this link


TORSO = Link(1.04956, (-0.004, 0.0, 0.043))
NECK = Link(0.07842, (0.0, 0.0, 0.0))  # at the neck, NeckOffsetZ above the torso origin
HEAD = Link(0.60533, (-0.001, 0.0, 0.053))


def sole_center(side: Side) -> tuple[float, float]:
    """Centre of the sole outline in the ankle frame."""
    y_low, y_high = nao.SOLE_Y_LEFT
    if side is Side.RIGHT:
        y_low, y_high = -y_high, -y_low
    return (sum(nao.SOLE_X) / 2, (y_low + y_high) / 2)


SOLE_BOX_HALF_Z = 0.005


@lru_cache(maxsize=2)
def leg_links(side: Side) -> tuple[Link, ...]:
    """The links moved by HipYawPitch, HipRoll, HipPitch, KneePitch, AnklePitch, AnkleRoll."""
    x, y = sole_center(side)
    return (
        Link(0.06981, (0.0, 0.0, 0.0)),  # pelvis
        Link(0.14053, (0.0, 0.0, 0.0)),  # hip
        Link(0.38968, (0.0, 0.0, -nao.THIGH_LENGTH / 2)),  # thigh
        Link(0.30142, (0.0, 0.0, -nao.TIBIA_LENGTH / 2)),  # tibia
        Link(0.13416, (0.0, 0.0, 0.0)),  # ankle
        Link(0.17184, (x, y, -nao.FOOT_HEIGHT + SOLE_BOX_HALF_Z)),  # foot (the sole box)
    )


@lru_cache(maxsize=1)
def arm_links() -> tuple[Link, ...]:
    """The links moved by ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll, WristYaw."""
    return (
        Link(0.09304, (0.0, 0.0, 0.0)),  # shoulder
        Link(0.15777, (nao.UPPER_ARM_LENGTH / 2, 0.0, 0.0)),  # biceps
        Link(0.06483, (0.0, 0.0, 0.0)),  # elbow
        Link(0.07761, (nao.LOWER_ARM_LENGTH / 2, 0.0, 0.0)),  # forearm
        Link(0.18533, (nao.HAND_OFFSET_X / 2, 0.0, 0.0)),  # wrist and hand
    )


@lru_cache(maxsize=1)
def total_mass_kg() -> float:
    legs = sum(link.mass_kg for side in Side for link in leg_links(side))
    arms = 2 * sum(link.mass_kg for link in arm_links())
    return TORSO.mass_kg + NECK.mass_kg + HEAD.mass_kg + legs + arms
