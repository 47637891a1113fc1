"""Where the camera is in the stance frame: the torso placed on the standing legs by their
forward kinematics, then the head's angles through the head kinematics (common/robot/camera.py).

Stance frame: on the floor, its origin midway between the two soles' origins (under the
ankles), z the floor's normal, x the soles' mean heading, y to the left. A standing robot's
camera pose in it needs no IMU: the joint encoders and the link lengths give the torso's height
and tilt against the floor the soles stand on (the handles' plane is parallel to that floor:
the stretcher rests on stands on it). Lengths in m, angles in rad.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from common.control.lipm import Array
from common.robot import nao
from common.robot.body import split_joints
from common.robot.camera import BOTTOM_CAMERA, CameraFacts, check_head_angles, optical_in_torso
from common.robot.kinematics import leg_fk, rot_z, transform
from common.robot.nao import Side


def stance_in_torso(joint_angles: Sequence[float] | Array) -> Array:
    """4×4 pose of the stance frame in the torso frame, from the legs' angles (JOINT_ORDER's
    22), both soles flat on the floor: the origin midway between the soles' origins, z the mean
    of their normals, x the mean of their x axes made normal to it."""
    joints = split_joints(joint_angles)
    soles = [leg_fk(side, joints[f"{side.value}_leg"]) for side in Side]
    up = soles[0][:3, 2] + soles[1][:3, 2]
    up = up / np.linalg.norm(up)
    forward = soles[0][:3, 0] + soles[1][:3, 0]
    forward = forward - (forward @ up) * up
    forward = forward / np.linalg.norm(forward)
    rotation = np.column_stack([forward, np.cross(up, forward), up])
    return transform(rotation, (soles[0][:3, 3] + soles[1][:3, 3]) / 2)


def torso_in_stance(joint_angles: Sequence[float] | Array) -> Array:
    """4×4 pose of the torso frame in the stance frame (stance_in_torso's inverse)."""
    return np.linalg.inv(stance_in_torso(joint_angles))


def optical_in_stance(
    torso: Array,
    head_yaw_rad: float,
    head_pitch_rad: float,
    camera: CameraFacts = BOTTOM_CAMERA,
) -> Array:
    """4×4 pose of the camera's optical frame (x right, y down, z forward) in the stance frame,
    given the torso's pose in it."""
    check_head_angles(head_yaw_rad, head_pitch_rad)
    return torso @ optical_in_torso(head_yaw_rad, head_pitch_rad, camera)


def gaze_angles(
    target_m: Sequence[float] | Array,
    torso: Array,
    camera: CameraFacts = BOTTOM_CAMERA,
    iterations: int = 20,
) -> tuple[float, float]:
    """HeadYaw and HeadPitch (rad) that put a point (x, y, z in the stance frame) at the image's
    centre, clipped to the head's limits (then the point is only as near the centre as they
    allow)."""
    target = np.append(np.asarray(target_m, dtype=float), 1.0)
    yaw_limits, pitch_limits = nao.HEAD_LIMITS["HeadYaw"], nao.HEAD_LIMITS["HeadPitch"]
    yaw = pitch = 0.0
    for _ in range(iterations):
        optical = np.linalg.inv(optical_in_stance(torso, yaw, pitch, camera)) @ target
        x, y, z = optical[:3]
        yaw = float(np.clip(yaw - math.atan2(x, z), *yaw_limits))
        pitch = float(np.clip(pitch + math.atan2(y, z), *pitch_limits))
    return yaw, pitch


def pose_on_floor(x_m: float, y_m: float, heading_rad: float) -> Array:
    """4×4 pose of a frame on the floor at (x, y), turned `heading_rad` about z."""
    return transform(rot_z(heading_rad), np.array([x_m, y_m, 0.0]))
