"""One NAO-scale humanoid's body as MJCF, generated from common/robot's NAO facts: the robot's
own model (common/robot/model.py) and every robot in simhost's world are built from it.

Primitives (capsules, boxes, spheres) with NAO's joints, limits and masses (common/robot/links.py:
each geom at its link's CoM, so MuJoCo's CoM is the link table's); position actuators with the
gains and torque limits of nao.LEG_SERVO / ARM_SERVO; a box sole over NAO's sole outline with a
touch site over each quarter around NAO's FSR positions; a torso IMU site; a hand site at each
grip point; the bottom camera on the head (common/robot/camera.py). Angles are radians
throughout (the MJCF document must say `<compiler angle="radian"/>`: MJCF's default is
degrees).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.robot import nao
from common.robot.camera import BOTTOM_CAMERA
from common.robot.links import HEAD, NECK, SOLE_BOX_HALF_Z, TORSO, arm_links, leg_links
from common.robot.nao import ARM_JOINTS, FSR_ORDER, LEG_JOINTS, Side, fsr_positions, joint_limit

SOLE_Z = -nao.FOOT_HEIGHT  # sole plane in the foot (ankle) frame
ROBOT_BITS = 1  # the robots' collision group (simhost adds the stretcher's and the stands')
MUJOCO_CAMERA_IN_CAMERA = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""MuJoCo's camera axes (columns: right, up, backward; it looks along its −z) in NAO's camera
frame (x along the optical axis, y left, z up)."""


@dataclass(frozen=True)
class RobotPlacement:
    """A robot's name (prefix of every element) and its pose on the floor."""

    name: str
    x_m: float
    y_m: float
    yaw_rad: float


def sole_extent(side: Side) -> tuple[tuple[float, float], tuple[float, float]]:
    """The sole box's (x range, y range) in the ankle frame."""
    y_left = nao.SOLE_Y_LEFT
    return nao.SOLE_X, (y_left if side is Side.LEFT else (-y_left[1], -y_left[0]))


def fsr_split(side: Side) -> tuple[float, float]:
    """Where the sole's quarters meet: the middle of its FSRs."""
    fsr = fsr_positions(side)
    return float(np.mean([x for x, _ in fsr])), float(np.mean([y for _, y in fsr]))


def joint_name(robot: str, side: Side, joint: str) -> str:
    return f"{robot}_{'L' if side is Side.LEFT else 'R'}{joint}"


def fmt(values: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def _joint(name: str, axis: tuple[float, float, float], low: float, high: float) -> str:
    return (
        f'<joint name="{name}" type="hinge" axis="{fmt(axis)}" range="{low:.6g} {high:.6g}"'
        f' limited="true" damping="{nao.JOINT_DAMPING_NMS}" armature="{nao.JOINT_ARMATURE_KGM2}"/>'
    )


def _fsr_pads(robot: str, side: Side) -> list[str]:
    """The sole's FSR touch sites. The sole box is what touches the ground (NAO's sole
    outline, docs/nao.md: 0.157 × 0.088 m, 3 cm ahead of the ankle). Each FSR reads the
    quarter of the sole around it: a touch site over that quarter catches the contact forces
    there, as a NAO sole's FSR bears its corner's load."""
    sole_x, sole_y = sole_extent(side)
    split_x, split_y = fsr_split(side)
    pads = []
    for corner, (x, y) in zip(FSR_ORDER, fsr_positions(side), strict=True):
        x0, x1 = (split_x, sole_x[1]) if x > split_x else (sole_x[0], split_x)
        y0, y1 = (split_y, sole_y[1]) if y > split_y else (sole_y[0], split_y)
        pad = f"{robot}_fsr_{side.value}_{corner}"
        pads.append(
            f'<site name="{pad}" type="box" size="{(x1 - x0) / 2 + 0.002:.6g}'
            f' {(y1 - y0) / 2 + 0.002:.6g} 0.006"'
            f' pos="{(x0 + x1) / 2:.6g} {(y0 + y1) / 2:.6g} {SOLE_Z:.6g}"/>'
        )
    return pads


AXES: dict[str, tuple[float, float, float]] = {
    "HipRoll": (1.0, 0.0, 0.0),
    "HipPitch": (0.0, 1.0, 0.0),
    "KneePitch": (0.0, 1.0, 0.0),
    "AnklePitch": (0.0, 1.0, 0.0),
    "AnkleRoll": (1.0, 0.0, 0.0),
    "ShoulderPitch": (0.0, 1.0, 0.0),
    "ShoulderRoll": (0.0, 0.0, 1.0),
    "ElbowYaw": (1.0, 0.0, 0.0),
    "ElbowRoll": (0.0, 0.0, 1.0),
    "WristYaw": (1.0, 0.0, 0.0),
}
"""Each limb joint's axis in its body's frame (HipYawPitch's depends on the side: _axis)."""

_LIGHT = 'contype="0" conaffinity="0"'  # a geom that collides with nothing
_HITS = f'contype="{ROBOT_BITS}" conaffinity="0"'  # a geom the stretcher and the stands hit


@dataclass(frozen=True)
class _Part:
    """One body of a limb: its name after the side, its position in its parent ("": at the
    parent's origin) and its geom's attributes but the mass (the link table's: _chain)."""

    body: str
    pos: str
    geom: str


def _axis(side: Side, joint: str) -> tuple[float, float, float]:
    if joint == "HipYawPitch":
        return (0.0, float(np.sqrt(0.5)), -side.sign * float(np.sqrt(0.5)))
    return AXES[joint]


def _limb_bodies(robot: str, side: Side) -> dict[str, _Part]:
    """The body each limb joint turns (LEG_JOINTS, then ARM_JOINTS)."""
    thigh, tibia = nao.THIGH_LENGTH, nao.TIBIA_LENGTH
    upper, lower, hand = nao.UPPER_ARM_LENGTH, nao.LOWER_ARM_LENGTH, nao.HAND_OFFSET_X
    sole_x, sole_y = sole_extent(side)
    sole_half = f"{(sole_x[1] - sole_x[0]) / 2:.6g} {(sole_y[1] - sole_y[0]) / 2:.6g}"
    sole = (
        f'name="{robot}_{side.value}_sole" type="box" size="{sole_half} {SOLE_BOX_HALF_Z}"'
        f' pos="{fmt(leg_links(side)[-1].com_m)}" contype="{ROBOT_BITS}" conaffinity="{ROBOT_BITS}"'
    )
    pelvis = f"0 {side.sign * nao.HIP_OFFSET_Y:.6g} {-nao.HIP_OFFSET_Z:.6g}"
    shoulder = f"0 {side.sign * nao.SHOULDER_OFFSET_Y:.6g} {nao.SHOULDER_OFFSET_Z:.6g}"
    elbow = f"{upper:.6g} {side.sign * nao.ELBOW_OFFSET_Y:.6g} 0"
    thigh_capsule = f'fromto="0 0 -0.01 0 0 {-thigh + 0.01:.6g}" {_HITS}'
    tibia_capsule = f'fromto="0 0 -0.01 0 0 {-tibia + 0.01:.6g}" {_HITS}'
    biceps_capsule = f'fromto="0.01 0 0 {upper - 0.01:.6g} 0 0" {_LIGHT}'
    forearm_capsule = f'fromto="0.005 0 0 {lower - 0.005:.6g} 0 0" {_LIGHT}'
    hand_capsule = f'fromto="0 0 0 {hand:.6g} 0 0" {_LIGHT}'
    bodies = (
        _Part("pelvis", pelvis, f'type="sphere" size="0.012" {_LIGHT}'),
        _Part("hip", "", f'type="sphere" size="0.014" {_LIGHT}'),
        _Part("thigh", "", f'type="capsule" size="0.022" {thigh_capsule}'),
        _Part("tibia", f"0 0 {-thigh:.6g}", f'type="capsule" size="0.02" {tibia_capsule}'),
        _Part("ankle", f"0 0 {-tibia:.6g}", f'type="sphere" size="0.012" {_LIGHT}'),
        _Part("foot", "", sole),
        _Part("shoulder", shoulder, f'type="sphere" size="0.012" {_LIGHT}'),
        _Part("biceps", "", f'type="capsule" size="0.016" {biceps_capsule}'),
        _Part("elbow", elbow, f'type="sphere" size="0.01" {_LIGHT}'),
        _Part("forearm", "", f'type="capsule" size="0.014" {forearm_capsule}'),
        _Part("wrist", f"{lower:.6g} 0 0", f'type="capsule" size="0.014" {hand_capsule}'),
    )
    return dict(zip(LEG_JOINTS + ARM_JOINTS, bodies, strict=True))


def _chain(robot: str, side: Side, joints: tuple[str, ...], end: str) -> str:
    """A limb's bodies (_limb_bodies), each inside the one before and weighing its link's mass
    (leg_links, arm_links); `end` goes inside the last."""
    bodies = _limb_bodies(robot, side)
    links = dict(zip(LEG_JOINTS + ARM_JOINTS, (*leg_links(side), *arm_links()), strict=True))
    xml = end
    for depth in reversed(range(len(joints))):
        joint = joints[depth]
        body, limit = bodies[joint], joint_limit(side, joint)
        hinge = _joint(joint_name(robot, side, joint), _axis(side, joint), limit.low, limit.high)
        at = f' pos="{body.pos}"' if body.pos else ""
        indent = "\n" + "  " * depth
        xml = (
            f'{indent}<body name="{robot}_{side.value}_{body.body}"{at}>'
            f"{indent}  {hinge}"
            f'{indent}  <geom {body.geom} mass="{links[joint].mass_kg}"/>{xml}{indent}</body>'
        )
    return xml


def _leg(robot: str, side: Side) -> str:
    frame = f'<site name="{robot}_{side.value}_sole_frame" pos="0 0 {SOLE_Z:.6g}" size="0.005"/>'
    return _chain(robot, side, LEG_JOINTS, "".join(_fsr_pads(robot, side)) + frame)


def _arm(robot: str, side: Side) -> str:
    hand_site = (
        f'<site name="{robot}_{side.value}_hand"'
        f' pos="{nao.HAND_OFFSET_X:.6g} 0 {-nao.HAND_OFFSET_Z:.6g}" size="0.008"/>'
    )
    return _chain(robot, side, ARM_JOINTS, hand_site)


def camera_name(robot: str) -> str:
    return f"{robot}_bottom_camera"


def _camera(robot: str) -> str:
    """The bottom camera on the head chain's end (common/robot/camera.py) as a MuJoCo camera;
    its fovy is the vertical field of view (MuJoCo's is always in degrees)."""
    mount = BOTTOM_CAMERA.mount.camera_in_head()
    axes = mount[:3, :3] @ MUJOCO_CAMERA_IN_CAMERA
    xyaxes = " ".join(f"{v:.17g}" for v in (*axes[:, 0], *axes[:, 1]))
    position = " ".join(f"{v:.17g}" for v in mount[:3, 3])
    return (
        f'<camera name="{camera_name(robot)}" pos="{position}" xyaxes="{xyaxes}"'
        f' fovy="{np.degrees(BOTTOM_CAMERA.vfov_rad):.17g}"/>'
    )


def robot_xml(placement: RobotPlacement, free: bool = True) -> str:
    """The robot's body tree (torso at the placement, on a free joint unless `free` is False:
    then the torso frame is the model's world)."""
    name = placement.name
    head_yaw, head_pitch = f"{name}_HeadYaw", f"{name}_HeadPitch"
    limbs = "".join(_leg(name, side) + _arm(name, side) for side in Side)
    quat = (np.cos(placement.yaw_rad / 2), 0.0, 0.0, np.sin(placement.yaw_rad / 2))
    root = f'<freejoint name="{name}_root"/>' if free else ""
    height = 0.32 if free else 0.0
    return f"""
<body name="{name}_torso" pos="{placement.x_m:.6g} {placement.y_m:.6g} {height}" quat="{fmt(quat)}">
  {root}
  <geom name="{name}_torso" type="box" size="0.045 0.055 0.065" pos="{fmt(TORSO.com_m)}"
        mass="{TORSO.mass_kg}" contype="{ROBOT_BITS}" conaffinity="0"/>
  <site name="{name}_imu" pos="0 0 0" size="0.01"/>
  <body name="{name}_neck" pos="0 0 {nao.NECK_OFFSET_Z:.6g}">
    {_joint(head_yaw, (0.0, 0.0, 1.0), *nao.HEAD_LIMITS["HeadYaw"])}
    <geom type="sphere" size="0.01" mass="{NECK.mass_kg}" contype="0" conaffinity="0"/>
    <body name="{name}_head">
      {_joint(head_pitch, (0.0, 1.0, 0.0), *nao.HEAD_LIMITS["HeadPitch"])}
      <geom name="{name}_head" type="sphere" size="0.055" pos="{fmt(HEAD.com_m)}"
            mass="{HEAD.mass_kg}" contype="0" conaffinity="0"/>
      {_camera(name)}
    </body>
  </body>
  {limbs}
</body>"""


def robot_joint_names(robot: str) -> list[str]:
    """The robot's actuated joints in JOINT_ORDER (then the head)."""
    return [f"{robot}_{j}" for j in nao.JOINT_ORDER] + [f"{robot}_HeadYaw", f"{robot}_HeadPitch"]


def _servo(joint: str) -> tuple[float, float, float]:
    bare = joint.split("_", 1)[1]
    if bare.startswith("Head"):
        return nao.HEAD_SERVO
    return nao.LEG_SERVO if bare[1:] in LEG_JOINTS else nao.ARM_SERVO


def actuators_and_sensors(robot: str) -> tuple[str, str]:
    """The robot's position servos and its sensors (IMU, FSR touch pads, joint angles) as
    MJCF <actuator> and <sensor> children."""
    actuators = []
    for joint in robot_joint_names(robot):
        kp, kv, limit = _servo(joint)
        actuators.append(
            f'<position name="{joint}" joint="{joint}" kp="{kp}" kv="{kv}"'
            f' forcerange="{-limit} {limit}" forcelimited="true"/>'
        )
    sensors = [
        f'<gyro name="{robot}_gyro" site="{robot}_imu"/>',
        f'<accelerometer name="{robot}_accelerometer" site="{robot}_imu"/>',
        f'<framequat name="{robot}_orientation" objtype="site" objname="{robot}_imu"/>',
    ]
    for side in Side:
        for corner in FSR_ORDER:
            pad = f"{robot}_fsr_{side.value}_{corner}"
            sensors.append(f'<touch name="{pad}" site="{pad}"/>')
    for joint in robot_joint_names(robot):
        sensors.append(f'<jointpos name="{joint}_q" joint="{joint}"/>')
    return "".join(actuators), "".join(sensors)
