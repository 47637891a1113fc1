"""The shared MuJoCo world as MJCF: the floor, both robots (common/robot/body_mjcf.py), a 1 m
stretcher whose handles ride on compliant mounts (GripCompliance), resting on two stands, with
two more where the task places it, held by `connect` equality constraints switched on at grasp
and off at release. Angles are radians throughout (<compiler angle="radian"/>: MJCF's default
is degrees).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from common.perception.grip import GRIP_HALF_LENGTH_M, GRIP_RADIUS_M, GRIP_RGB, POLE_RADIUS_M
from common.robot.body_mjcf import (
    ROBOT_BITS,
    RobotPlacement,
    actuators_and_sensors,
    fmt,
    robot_xml,
)
from common.robot.camera import BOTTOM_CAMERA
from simhost.floor import MUJOCO_GRAVITY_MPS2

TIMESTEP_S = 0.001
# friction constraints 10x stiffer than the normal ones (elliptic cones): a sole loaded below
# its friction limit creeps 0.016 mm/s at 0.3 mu N instead of 0.16, and slides as Coulomb's
# law says above it (docs/decisions/0021-soles-that-hold.md)
FRICTION_IMPEDANCE_RATIO = 10
OFFSCREEN_SIZE_PX = BOTTOM_CAMERA.native_size_px  # the largest image a camera renders

# collision groups: robots 1 (body_mjcf.ROBOT_BITS), stretcher 2, stands 4; the floor meets all
STRETCHER_BITS, STAND_BITS = 2, 4

__all__ = [
    "RobotPlacement",
    "StretcherSpec",
    "WorldSpec",
    "contact_physics",
    "grip_geom_name",
    "world_xml",
]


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


HANDLE_AXES = ("x", "y", "z")


def handle_joint_name(handle: str, axis: str) -> str:
    return f"{handle}_{axis}"


def grip_geom_name(handle: str) -> str:
    return f"{handle}_grip"


def _handle(name: str, x: float, y: float, grip: GripCompliance) -> str:
    """A handle: a small body on three sprung slide joints, with the grip's site at its centre
    and a grip sleeve around the pole for the cameras to see (common/perception/grip.py):
    massless and touching nothing, it changes no physics."""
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
        f' conaffinity="0" rgba="0.2 0.2 0.2 1"/>'
        f'<geom name="{grip_geom_name(name)}" type="capsule" size="{GRIP_RADIUS_M:.6g}"'
        f' fromto="{-GRIP_HALF_LENGTH_M:.6g} 0 0 {GRIP_HALF_LENGTH_M:.6g} 0 0" mass="0"'
        f' contype="0" conaffinity="0" rgba="{fmt(GRIP_RGB)} 1"/>'
        f'<site name="{name}" size="0.01"/></body>'
    )


def _stretcher(spec: StretcherSpec) -> str:
    cx, cy = spec.center_xy
    half_l, half_w = spec.length_m / 2, spec.width_m / 2
    frame_kg = spec.mass_kg - 4 * spec.grip.handle_mass_kg  # the handles' mass is in the total
    poles = "".join(
        f'<geom name="stretcher_pole_{i}" type="capsule" size="{POLE_RADIUS_M:.6g}" '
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


def contact_physics(gravity_mps2: tuple[float, float, float], friction: float) -> str:
    """The world's <option> and geom <default>: the step, the integrator and how contacts
    hold (elliptic friction cones, FRICTION_IMPEDANCE_RATIO, a 4 ms contact time constant)."""
    return f"""<option timestep="{TIMESTEP_S}" gravity="{fmt(gravity_mps2)}"
          integrator="implicitfast" cone="elliptic" impratio="{FRICTION_IMPEDANCE_RATIO}"/>
  <default><geom friction="{friction} 0.005 0.0001" solref="0.004 1"/></default>"""


def world_xml(spec: WorldSpec) -> str:
    """The whole world as an MJCF document."""
    robots = "".join(robot_xml(r) for r in spec.robots)
    parts = [actuators_and_sensors(r.name) for r in spec.robots]
    stretcher = _stretcher(spec.stretcher) if spec.stretcher else ""
    all_bits = ROBOT_BITS | STRETCHER_BITS | STAND_BITS
    return f"""<mujoco model="tandem">
  <compiler angle="radian" autolimits="true"/>
  {contact_physics(spec.gravity_mps2, spec.friction)}
  <visual><global offwidth="{OFFSCREEN_SIZE_PX[0]}" offheight="{OFFSCREEN_SIZE_PX[1]}"/></visual>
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
