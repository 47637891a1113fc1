"""The shared MuJoCo world as MJCF, generated from common/robot's NAO facts.

Two NAO-scale humanoids from primitives (capsules, boxes, spheres) with NAO's joints, limits
and masses; position actuators with the gains and torque limits physics-notes.md found to walk;
a box sole over NAO's sole outline with a touch sensor over each quarter around NAO's FSR
positions; a torso IMU; the ground; a 1 m stretcher whose handles ride on compliant mounts
(GripCompliance), resting on two stands, with two more where the task places it, held by
`connect` equality constraints switched on at grasp and off at release. Angles are radians
throughout (<compiler angle="radian"/>: MJCF's default is degrees — physics-notes pitfall 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from common.control.lipm import Array
from common.robot import nao
from common.robot.links import HEAD, NECK, SOLE_BOX_HALF_Z, TORSO, arm_links, leg_links
from common.robot.nao import ARM_JOINTS, FSR_ORDER, LEG_JOINTS, Side, fsr_positions, joint_limit
from simhost.floor import MUJOCO_GRAVITY_MPS2

TIMESTEP_S = 0.001
SOLE_Z = -nao.FOOT_HEIGHT  # sole plane in the foot (ankle) frame
HEAD_LIMITS = {"HeadYaw": (-2.0857, 2.0857), "HeadPitch": (-0.672, 0.515)}

# collision groups: robots 1, stretcher 2, stands 4; the floor meets all
ROBOT_BITS, STRETCHER_BITS, STAND_BITS = 1, 2, 4


@dataclass(frozen=True)
class RobotPlacement:
    """A robot's name (prefix of every element) and its pose on the floor."""

    name: str
    x_m: float
    y_m: float
    yaw_rad: float


@dataclass(frozen=True)
class GripCompliance:
    """Each handle rides on a spring–damper mount in the stretcher's frame (x along the poles, y
    across, z up): the compliance of a hand's grip on a handle. A rigid grip couples the two
    position-servoed robots through ≈ 750 N/m of arm stiffness, so millimetres of disagreement
    become newtons at the hands and centimetres of ZMP (docs/physics.md). The mount's spring
    force is the hand's force on the stretcher: the world reports it (internal force)."""

    stiffness_n_per_m: tuple[float, float, float] = (10.0, 10.0, 400.0)
    damping_ns_per_m: float = 2.0
    travel_m: float = 0.06  # each axis's range; a mount at its end stops hard (not counted)
    handle_mass_kg: float = 0.01


@dataclass(frozen=True)
class StretcherSpec:
    """A 1 m stretcher: two poles along x (world), handles at both ends, on two stands; two
    more where the task places it. The stands touch only the stretcher."""

    length_m: float = 1.0
    width_m: float = 0.22  # between the poles (the robots' hands)
    mass_kg: float = 0.5
    center_xy: tuple[float, float] = (0.5, 0.0)
    height_m: float = 0.20  # pole axis above the floor, on the stands
    handle_inset_m: float = 0.18  # handles this far in from each end (at the hands)
    destination_xy: tuple[float, float] | None = None  # a second pair of stands: the place
    grip: GripCompliance = field(default_factory=lambda: GripCompliance())


@dataclass(frozen=True)
class WorldSpec:
    robots: tuple[RobotPlacement, ...]
    stretcher: StretcherSpec | None = field(default_factory=StretcherSpec)
    friction: float = 1.0
    grips: tuple[tuple[str, str], ...] = ()  # (hand site, handle site): connect, off at start
    gravity_mps2: tuple[float, float, float] = (0.0, 0.0, -MUJOCO_GRAVITY_MPS2)  # floor.py: a slope


def grip_name(hand: str) -> str:
    return f"grip_{hand}"


def sole_extent(side: Side) -> tuple[tuple[float, float], tuple[float, float]]:
    """The sole box's (x range, y range) in the ankle frame."""
    y_left = nao.SOLE_Y_LEFT
    return nao.SOLE_X, (y_left if side is Side.LEFT else (-y_left[1], -y_left[0]))


def _fsr_split(side: Side) -> tuple[float, float]:
    """Where the sole's quarters meet: the middle of its FSRs."""
    fsr = fsr_positions(side)
    return float(np.mean([x for x, _ in fsr])), float(np.mean([y for _, y in fsr]))


@lru_cache(maxsize=2)
def sole_corners(side: Side) -> Array:
    """(4, 2) the sole box's bottom corner in each FSR's quarter (FSR_ORDER), ankle frame:
    where MuJoCo's box–plane contact puts that quarter's force (read-only: it is shared)."""
    (x0, x1), (y0, y1) = sole_extent(side)
    split_x, split_y = _fsr_split(side)
    corners = np.array(
        [(x1 if x > split_x else x0, y1 if y > split_y else y0) for x, y in fsr_positions(side)]
    )
    corners.flags.writeable = False
    return corners


def joint_name(robot: str, side: Side, joint: str) -> str:
    return f"{robot}_{'L' if side is Side.LEFT else 'R'}{joint}"


def _fmt(values: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def _joint(name: str, axis: tuple[float, float, float], low: float, high: float) -> str:
    return (
        f'<joint name="{name}" type="hinge" axis="{_fmt(axis)}" range="{low:.6g} {high:.6g}"'
        f' limited="true" damping="{nao.JOINT_DAMPING_NMS}" armature="{nao.JOINT_ARMATURE_KGM2}"/>'
    )


def _leg(robot: str, side: Side) -> str:
    s = side.sign
    leg = leg_links(side)
    names = {j: joint_name(robot, side, j) for j in LEG_JOINTS}
    limits = {j: joint_limit(side, j) for j in LEG_JOINTS}
    axis_hyp = (0.0, float(np.sqrt(0.5)), -s * float(np.sqrt(0.5)))
    # The sole box is what touches the ground (physics-notes: 0.157 × 0.088 m, 3 cm ahead of
    # the ankle). Each FSR reads the quarter of the sole around it: a touch site over that
    # quarter catches the contact forces there, as a NAO sole's FSR bears its corner's load.
    sole_x, sole_y = sole_extent(side)
    fsr = fsr_positions(side)
    split_x, split_y = _fsr_split(side)
    pads = []
    for corner, (x, y) in zip(FSR_ORDER, fsr, strict=True):
        x0, x1 = (split_x, sole_x[1]) if x > split_x else (sole_x[0], split_x)
        y0, y1 = (split_y, sole_y[1]) if y > split_y else (sole_y[0], split_y)
        pad = f"{robot}_fsr_{side.value}_{corner}"
        pads.append(
            f'<site name="{pad}" type="box" size="{(x1 - x0) / 2 + 0.002:.6g}'
            f' {(y1 - y0) / 2 + 0.002:.6g} 0.006"'
            f' pos="{(x0 + x1) / 2:.6g} {(y0 + y1) / 2:.6g} {SOLE_Z:.6g}"/>'
        )
    sole_half = ((sole_x[1] - sole_x[0]) / 2, (sole_y[1] - sole_y[0]) / 2)

    def j(name: str) -> str:
        axis = axis_hyp if name == "HipYawPitch" else AXES[name]
        return _joint(names[name], axis, limits[name].low, limits[name].high)

    return f"""
<body name="{robot}_{side.value}_pelvis" pos="0 {s * nao.HIP_OFFSET_Y:.6g} {-nao.HIP_OFFSET_Z:.6g}">
  {j("HipYawPitch")}
  <geom type="sphere" size="0.012" mass="{leg[0].mass_kg}" contype="0" conaffinity="0"/>
  <body name="{robot}_{side.value}_hip">
    {j("HipRoll")}
    <geom type="sphere" size="0.014" mass="{leg[1].mass_kg}" contype="0" conaffinity="0"/>
    <body name="{robot}_{side.value}_thigh">
      {j("HipPitch")}
      <geom type="capsule" size="0.022" fromto="0 0 -0.01 0 0 {-nao.THIGH_LENGTH + 0.01:.6g}"
            mass="{leg[2].mass_kg}" contype="{ROBOT_BITS}" conaffinity="0"/>
      <body name="{robot}_{side.value}_tibia" pos="0 0 {-nao.THIGH_LENGTH:.6g}">
        {j("KneePitch")}
        <geom type="capsule" size="0.02" fromto="0 0 -0.01 0 0 {-nao.TIBIA_LENGTH + 0.01:.6g}"
              mass="{leg[3].mass_kg}" contype="{ROBOT_BITS}" conaffinity="0"/>
        <body name="{robot}_{side.value}_ankle" pos="0 0 {-nao.TIBIA_LENGTH:.6g}">
          {j("AnklePitch")}
          <geom type="sphere" size="0.012" mass="{leg[4].mass_kg}" contype="0" conaffinity="0"/>
          <body name="{robot}_{side.value}_foot">
            {j("AnkleRoll")}
            <geom name="{robot}_{side.value}_sole" type="box"
                  size="{sole_half[0]:.6g} {sole_half[1]:.6g} {SOLE_BOX_HALF_Z}"
                  pos="{_fmt(leg[5].com_m)}"
                  mass="{leg[5].mass_kg}"
                  contype="{ROBOT_BITS}" conaffinity="{ROBOT_BITS}"/>
            {"".join(pads)}
          </body>
        </body>
      </body>
    </body>
  </body>
</body>"""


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


def _arm(robot: str, side: Side) -> str:
    s = side.sign
    arm = arm_links()
    names = {j: joint_name(robot, side, j) for j in ARM_JOINTS}
    limits = {j: joint_limit(side, j) for j in ARM_JOINTS}

    def j(name: str) -> str:
        return _joint(names[name], AXES[name], limits[name].low, limits[name].high)

    upper, lower, hand = nao.UPPER_ARM_LENGTH, nao.LOWER_ARM_LENGTH, nao.HAND_OFFSET_X
    return f"""
<body name="{robot}_{side.value}_shoulder"
      pos="0 {s * nao.SHOULDER_OFFSET_Y:.6g} {nao.SHOULDER_OFFSET_Z:.6g}">
  {j("ShoulderPitch")}
  <geom type="sphere" size="0.012" mass="{arm[0].mass_kg}" contype="0" conaffinity="0"/>
  <body name="{robot}_{side.value}_biceps">
    {j("ShoulderRoll")}
    <geom type="capsule" size="0.016" fromto="0.01 0 0 {upper - 0.01:.6g} 0 0"
          mass="{arm[1].mass_kg}" contype="0" conaffinity="0"/>
    <body name="{robot}_{side.value}_elbow" pos="{upper:.6g} {s * nao.ELBOW_OFFSET_Y:.6g} 0">
      {j("ElbowYaw")}
      <geom type="sphere" size="0.01" mass="{arm[2].mass_kg}" contype="0" conaffinity="0"/>
      <body name="{robot}_{side.value}_forearm">
        {j("ElbowRoll")}
        <geom type="capsule" size="0.014" fromto="0.005 0 0 {lower - 0.005:.6g} 0 0"
              mass="{arm[3].mass_kg}" contype="0" conaffinity="0"/>
        <body name="{robot}_{side.value}_wrist" pos="{lower:.6g} 0 0">
          {j("WristYaw")}
          <geom type="capsule" size="0.014" fromto="0 0 0 {hand:.6g} 0 0" mass="{arm[4].mass_kg}"
                contype="0" conaffinity="0"/>
          <site name="{robot}_{side.value}_hand" pos="{hand:.6g} 0 {-nao.HAND_OFFSET_Z:.6g}"
                size="0.008"/>
        </body>
      </body>
    </body>
  </body>
</body>"""


def _robot(placement: RobotPlacement) -> str:
    name = placement.name
    head_yaw, head_pitch = f"{name}_HeadYaw", f"{name}_HeadPitch"
    limbs = "".join(_leg(name, side) + _arm(name, side) for side in Side)
    quat = (np.cos(placement.yaw_rad / 2), 0.0, 0.0, np.sin(placement.yaw_rad / 2))
    return f"""
<body name="{name}_torso" pos="{placement.x_m:.6g} {placement.y_m:.6g} 0.32" quat="{_fmt(quat)}">
  <freejoint name="{name}_root"/>
  <geom name="{name}_torso" type="box" size="0.045 0.055 0.065" pos="{_fmt(TORSO.com_m)}"
        mass="{TORSO.mass_kg}" contype="{ROBOT_BITS}" conaffinity="0"/>
  <site name="{name}_imu" pos="0 0 0" size="0.01"/>
  <body name="{name}_neck" pos="0 0 {nao.NECK_OFFSET_Z:.6g}">
    {_joint(head_yaw, (0.0, 0.0, 1.0), *HEAD_LIMITS["HeadYaw"])}
    <geom type="sphere" size="0.01" mass="{NECK.mass_kg}" contype="0" conaffinity="0"/>
    <body name="{name}_head">
      {_joint(head_pitch, (0.0, 1.0, 0.0), *HEAD_LIMITS["HeadPitch"])}
      <geom name="{name}_head" type="sphere" size="0.055" pos="{_fmt(HEAD.com_m)}"
            mass="{HEAD.mass_kg}" contype="0" conaffinity="0"/>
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


def _actuators_and_sensors(robot: str) -> tuple[str, str]:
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


HANDLE_AXES = ("x", "y", "z")


def handle_joint_name(handle: str, axis: str) -> str:
    return f"{handle}_{axis}"


def _handle(name: str, x: float, y: float, grip: GripCompliance) -> str:
    """A handle: a small body on three sprung slide joints, with the grip's site at its centre."""
    joints = "".join(
        f'<joint name="{handle_joint_name(name, axis)}" type="slide" axis="{direction}"'
        f' stiffness="{k:.6g}" damping="{grip.damping_ns_per_m:.6g}"'
        f' range="{-grip.travel_m:.6g} {grip.travel_m:.6g}"/>'
        for axis, direction, k in zip(
            HANDLE_AXES, ("1 0 0", "0 1 0", "0 0 1"), grip.stiffness_n_per_m, strict=True
        )
    )
    return (
        f'<body name="{name}" pos="{x:.6g} {y:.6g} 0">{joints}'
        f'<geom type="sphere" size="0.014" mass="{grip.handle_mass_kg:.6g}" contype="0"'
        f' conaffinity="0" rgba="0.2 0.2 0.2 1"/><site name="{name}" size="0.01"/></body>'
    )


def _stretcher(spec: StretcherSpec) -> str:
    cx, cy = spec.center_xy
    half_l, half_w = spec.length_m / 2, spec.width_m / 2
    frame_kg = spec.mass_kg - 4 * spec.grip.handle_mass_kg  # the handles' mass is in the total
    poles = "".join(
        f'<geom name="stretcher_pole_{i}" type="capsule" size="0.012" '
        f'fromto="{-half_l:.6g} {y:.6g} 0 {half_l:.6g} {y:.6g} 0" mass="{frame_kg * 0.35:.6g}"'
        f' contype="{STRETCHER_BITS}" conaffinity="{STAND_BITS}"/>'
        for i, y in enumerate((-half_w, half_w))
    )
    bed = (
        f'<geom name="stretcher_bed" type="box" size="{half_l - 0.22:.6g} {half_w:.6g} 0.004"'
        f' mass="{frame_kg * 0.3:.6g}" contype="{STRETCHER_BITS}" conaffinity="{STAND_BITS}"/>'
    )
    handles = "".join(
        _handle(f"stretcher_handle_{end}_{side}", x, y, spec.grip)
        for end, x in (
            ("near", -half_l + spec.handle_inset_m),
            ("far", half_l - spec.handle_inset_m),
        )
        for side, y in (("left", half_w), ("right", -half_w))
    )
    stand_half = (spec.height_m - 0.012) / 2
    places = [(cx, cy)] + ([] if spec.destination_xy is None else [spec.destination_xy])
    stands = "".join(
        f'<geom name="stand_{i}" type="box" size="0.03 {half_w + 0.04:.6g} {stand_half:.6g}"'
        f' pos="{x + dx:.6g} {y:.6g} {stand_half:.6g}"'
        f' contype="{STAND_BITS}" conaffinity="{STRETCHER_BITS}" rgba="0.5 0.4 0.3 1"/>'
        for i, (x, y, dx) in enumerate((x, y, dx) for x, y in places for dx in (-0.15, 0.15))
    )
    body = (
        f'<body name="stretcher" pos="{cx:.6g} {cy:.6g} {spec.height_m:.6g}">'
        f'<freejoint name="stretcher_root"/>{poles}{bed}{handles}</body>'
    )
    return stands + body


def world_xml(spec: WorldSpec) -> str:
    """The whole world as an MJCF document."""
    robots = "".join(_robot(r) for r in spec.robots)
    parts = [_actuators_and_sensors(r.name) for r in spec.robots]
    stretcher = _stretcher(spec.stretcher) if spec.stretcher else ""
    all_bits = ROBOT_BITS | STRETCHER_BITS | STAND_BITS
    return f"""<mujoco model="tandem">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP_S}" gravity="{_fmt(spec.gravity_mps2)}" integrator="implicitfast"
          cone="elliptic"/>
  <default><geom friction="{spec.friction} 0.005 0.0001" solref="0.004 1"/></default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="5 5 0.1" contype="{all_bits}" conaffinity="{all_bits}"/>
    {robots}
    {stretcher}
  </worldbody>
  <equality>{
        "".join(
            f'<connect name="{grip_name(hand)}" site1="{hand}" site2="{handle}" active="false"/>'
            for hand, handle in spec.grips
        )
    }</equality>
  <actuator>{"".join(a for a, _ in parts)}</actuator>
  <sensor>{"".join(s for _, s in parts)}</sensor>
</mujoco>"""
