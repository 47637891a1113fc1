"""What the hands hold, read from the arms' servos: the vertical force at the hands, as a mass.

Each ShoulderPitch servo is a spring of known stiffness (nao.ARM_SERVO, with its damping and the
joint's own): the torque it gives, kp·(q_commanded − q) − (kv + d)·q̇, holds up the arm's own
links and whatever the hand carries. Taking the arm's weight off (its links' masses and CoMs
through the measured angles, torso upright) leaves the load's moment about the shoulder, and
with the hand's lever the vertical force at the hand:

    m_hand = −(τ_servo + g·Σ mᵢ·(xᵢ − x_shoulder)) / (g·(x_hand − x_shoulder))

It sees what the hands really hold, when they hold it: the stands taking the stretcher at the
end of a place, hands pressing it down on them (a negative load), the lift taking it up in its
first centimetres. Robot-side only: joint angles and the targets the robot sent.
"""

from __future__ import annotations

from collections.abc import Sequence

from common.control.lipm import Array
from common.robot import nao
from common.robot.model import BodyPose
from common.robot.nao import JOINT_ORDER, SIDES, Side

GRAVITY = 9.81
MIN_LEVER_M = 0.02  # a hand closer than this (in x) to its shoulder tells nothing of its load


SHOULDER_PITCH = {
    side: JOINT_ORDER.index(f"{'L' if side is Side.LEFT else 'R'}ShoulderPitch") for side in SIDES
}


def hand_load_kg(
    measured: Sequence[float] | Array,
    commanded: Sequence[float] | Array,
    rates: Sequence[float] | Array,
    pose: BodyPose | None = None,
) -> float:
    """The mass (kg) both hands hold up, from all joints' measured angles, the targets sent for
    them and the measured angles' rates (rad/s), in JOINT_ORDER; 0 where a hand has no lever.
    `pose`: the measured angles' pose when the caller has it (else one is computed)."""
    kp, kv, _ = nao.ARM_SERVO
    damping = kv + nao.JOINT_DAMPING_NMS
    if pose is None:
        pose = BodyPose()
        pose.set(measured)
    total = 0.0
    for side in SIDES:
        moment, lever = pose.arm_moment_about_shoulder(side)
        if abs(lever) < MIN_LEVER_M:
            continue
        i = SHOULDER_PITCH[side]
        servo = kp * (commanded[i] - measured[i]) - damping * rates[i]
        total += -(servo + GRAVITY * moment) / (GRAVITY * lever)
    return total
