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
from common.robot.body import arm_mass_table, hand_point, split_joints
from common.robot.kinematics import arm_rotations
from common.robot.nao import Side

GRAVITY = 9.81
MIN_LEVER_M = 0.02  # a hand closer than this (in x) to its shoulder tells nothing of its load


def hand_load_kg(
    measured: Sequence[float] | Array,
    commanded: Sequence[float] | Array,
    rates: Sequence[float] | Array,
) -> float:
    """The mass (kg) both hands hold up, from all joints' measured angles, the targets sent for
    them and the measured angles' rates (rad/s), in JOINT_ORDER; 0 where a hand has no lever."""
    kp, kv, _ = nao.ARM_SERVO
    damping = kv + nao.JOINT_DAMPING_NMS
    angles, targets, speeds = (split_joints(v) for v in (measured, commanded, rates))
    masses, coms = arm_mass_table()
    total = 0.0
    for side in Side:
        key = f"{side.value}_arm"
        rotations, origins = arm_rotations(side, angles[key])
        shoulder = origins[0]
        lever = hand_point(rotations, origins)[0] - shoulder[0]
        if abs(lever) < MIN_LEVER_M:
            continue
        links_x = (rotations @ coms)[:, 0, 0] + origins[:, 0]
        weight_moment = GRAVITY * float(masses @ (links_x - shoulder[0]))
        servo = kp * (targets[key][0] - angles[key][0]) - damping * speeds[key][0]
        total += -(servo + weight_moment) / (GRAVITY * lever)
    return total
