"""Wire messages: msgspec Structs, encoded as msgpack (docs/protocol.md).

Strict by construction: unknown fields are rejected, every float is bounded (so NaN and ±inf
are rejected), datetimes must carry a timezone, and the schema version is a literal, so a
message of another version does not decode. Every message carries its sender, a sequence
number, the sender's clock time and the schema version.

Schema evolution rules (msgspec's): a new field gets a default; a bump of SCHEMA_VERSION is
needed for anything else.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

import msgspec

SCHEMA_VERSION = 1

# Bounded scalars. A bound is what no sane robot message exceeds: it keeps NaN, inf and garbage
# out, not physics in.
Meters = Annotated[float, msgspec.Meta(ge=-1e3, le=1e3)]
MetersPerSecond = Annotated[float, msgspec.Meta(ge=-1e2, le=1e2)]
MetersPerSecond2 = Annotated[float, msgspec.Meta(ge=-1e4, le=1e4)]
Radians = Annotated[float, msgspec.Meta(ge=-10.0, le=10.0)]
RadiansPerSecond = Annotated[float, msgspec.Meta(ge=-1e3, le=1e3)]
Newtons = Annotated[float, msgspec.Meta(ge=-1e5, le=1e5)]
Parameter = Annotated[float, msgspec.Meta(ge=-1e6, le=1e6)]
Tick = Annotated[int, msgspec.Meta(ge=0, le=2**53)]
Nanoseconds = Annotated[int, msgspec.Meta(ge=-(2**62), le=2**62)]
Name = Annotated[str, msgspec.Meta(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
Text = Annotated[str, msgspec.Meta(max_length=2000)]
UtcDatetime = Annotated[datetime, msgspec.Meta(tz=True)]
Vec2 = tuple[Meters, Meters]
AxisState = tuple[Meters, MetersPerSecond, MetersPerSecond2]  # [x, ẋ, ẍ]


class Message(msgspec.Struct, kw_only=True, frozen=True, forbid_unknown_fields=True, tag=True):
    """Fields every message carries."""

    sender: Name
    seq: Tick
    sent_ns: Nanoseconds  # the sender's clock (its time base) when it sent this
    schema: Literal[1] = 1  # SCHEMA_VERSION


class PlannedStep(msgspec.Struct, frozen=True, forbid_unknown_fields=True, array_like=True):
    """One landing of a walk in the walking robot's own frame: the foot, its ZMP target (m)
    and its heading (rad, continuous). On the wire: [foot, x, y, heading]."""

    foot: Literal["left", "right"]
    x_m: Meters
    y_m: Meters
    heading_rad: Radians


Walk = Annotated[list[PlannedStep], msgspec.Meta(max_length=256)]


class PlanAction(msgspec.Struct, kw_only=True, frozen=True, forbid_unknown_fields=True):
    """One row of the consensus protocol (Table 3): a command and its execution datetime; a
    walk carries both robots' footsteps (`walks`, by role), so that both agree on them."""

    command: Annotated[str, msgspec.Meta(max_length=32)]  # validated against the known commands
    execute_at: UtcDatetime
    params: Annotated[dict[Name, Parameter], msgspec.Meta(max_length=16)] = {}
    walks: Annotated[dict[Name, Walk], msgspec.Meta(max_length=2)] = {}  # by role


class Plan(Message, frozen=True):
    """The leader's consensus command array. An amendment replaces the tail of an earlier plan
    from `replace_from` on (like NAOqi's ClearAfter)."""

    plan_id: Name
    digest: Annotated[str, msgspec.Meta(pattern=r"^[0-9a-f]{64}$")]
    actions: Annotated[list[PlanAction], msgspec.Meta(max_length=256)]
    amends: Name | None = None
    replace_from: UtcDatetime | None = None


class PlanAck(Message, frozen=True):
    """The follower accepts a plan (by id and digest) and will execute it."""

    plan_id: Name
    digest: Annotated[str, msgspec.Meta(pattern=r"^[0-9a-f]{64}$")]


class PlanNack(Message, frozen=True):
    """The follower refuses a plan, with every reason."""

    plan_id: Annotated[str, msgspec.Meta(max_length=64)]
    reasons: Annotated[list[Text], msgspec.Meta(min_length=1, max_length=64)]


class RobotState(Message, frozen=True):
    """A robot's state each control tick (own frame): the follower's reference when it is the
    leader's."""

    tick: Tick
    com_x: AxisState
    com_y: AxisState
    zmp_measured: Vec2  # the sole-sensor ZMP of tick zmp_tick (≤ tick)
    zmp_reference: Vec2  # where the soles' ZMP should be: the body's reference + load shift
    support: Literal["double", "left", "right"]
    zmp_tick: Tick = 0
    zmp_load_shift: Vec2 = (0.0, 0.0)  # the held load's part of zmp_measured
    stopping: bool = False
    finished: bool = False


class JointCommand(Message, frozen=True):
    """Joint position targets for one tick, in the robot model's joint order: the answer to
    the sample of tick `tick − Sensors.command_lead`."""

    tick: Tick
    positions: Annotated[list[Radians], msgspec.Meta(max_length=32)]
    head: tuple[Radians, Radians] = (0.0, 0.0)  # HeadYaw, HeadPitch targets


class Sensors(Message, frozen=True):
    """What a NAO's hardware reports each tick: joint angles, 4 FSRs per sole, torso IMU."""

    tick: Tick
    joint_angles: Annotated[list[Radians], msgspec.Meta(max_length=32)]
    fsr_left: tuple[Newtons, Newtons, Newtons, Newtons]  # FL, FR, RL, RR
    fsr_right: tuple[Newtons, Newtons, Newtons, Newtons]
    gyro: tuple[RadiansPerSecond, RadiansPerSecond, RadiansPerSecond]
    accelerometer: tuple[MetersPerSecond2, MetersPerSecond2, MetersPerSecond2]
    torso_angle: tuple[Radians, Radians]  # roll, pitch
    sim_ns: Nanoseconds = 0  # the world's time of this sample (lockstep runs)
    fsr_tick: Tick = 0  # the tick the FSR forces belong to (a sensor pipeline may lag)
    held_ticks: Tick = 0  # ticks the world has stepped on this robot's held command so far
    head_angles: tuple[Radians, Radians] = (0.0, 0.0)  # HeadYaw, HeadPitch encoders
    # ticks from this sample to the tick its answer is stepped at: 0, the world waits for it
    # before stepping this tick; 1, the world steps this tick meanwhile (a pipelined world)
    command_lead: Annotated[int, msgspec.Meta(ge=0, le=1)] = 0


MAX_IMAGE_BYTES = 640 * 480 * 3  # NAO's bottom camera at its native size, RGB


class CameraFrame(Message, frozen=True):
    """One image of a robot's bottom camera, taken at the state of tick `tick`'s sensors:
    `height` rows of `width` pixels from the top-left, each R, G, B (8 bits)."""

    tick: Tick
    width: Annotated[int, msgspec.Meta(ge=1, le=640)]
    height: Annotated[int, msgspec.Meta(ge=1, le=480)]
    pixels: Annotated[bytes, msgspec.Meta(max_length=MAX_IMAGE_BYTES)]
    encoding: Literal["rgb8"] = "rgb8"


class ApproachReady(Message, frozen=True):
    """The follower stands at its grasp pose (its last look's residual, own frame): the
    leader's grasp waits for this."""

    tick: Tick
    residual_m: Meters  # how far the last look put the grasp pose from where it stands
    residual_rad: Radians
    walks: Annotated[int, msgspec.Meta(ge=0, le=16)]  # the walks it took, the correction included


ALL_MESSAGES: tuple[type[Message], ...] = (
    Plan,
    PlanAck,
    PlanNack,
    RobotState,
    JointCommand,
    Sensors,
    CameraFrame,
    ApproachReady,
)
