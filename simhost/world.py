"""What a world is to simhost's tick protocol: both robots' hardware (sensors out, joint
targets in) and the physics between two ticks; and what it leaves after each tick, for the
observers (simhost/observers.py).

Two worlds implement it: the MuJoCo world (simhost/physics/world.py), the centre of the
project, and the kinematic LIPM world (simhost/lipm_world.py), a fast stand-in.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from common.clock import Timebase, from_datetime
from common.control.formation import Pose2
from common.control.lipm import Array
from common.errors import TandemError
from common.protocol.codec import Header
from common.protocol.messages import CameraFrame, Sensors
from common.robot.task import task_end_ns, task_part
from common.scenario import Scenario

if TYPE_CHECKING:
    from simhost.physics.sensing import ContactFrame
    from simhost.physics.track import PhysicsTrack

ROLES = ("leader", "follower")


class WorldRefusalError(TandemError):
    """The world cannot play a scenario as written; says which field and why."""


@dataclass(frozen=True)
class Timeline:
    """When the task's parts happen in sim time (s from the epoch), from the agreed plan's
    actions as the leader will build them (the world knows the task as the robots do)."""

    ts_s: float
    task_start_s: float  # the first action
    walk_start_s: float  # a push's time counts from here
    steady_from_s: float  # the walk's last reference change plus the metrics' settling
    task_end_s: float
    grasp_end_s: float | None = None  # the hands close on the handles (None: no grasp)
    release_s: float | None = None  # … and open

    @property
    def grip_ticks(self) -> tuple[int, int] | None:
        """The ticks at which the hands close on the handles and open (None: no grasp)."""
        if self.grasp_end_s is None or self.release_s is None:
            return None
        return self.tick(self.grasp_end_s), self.tick(self.release_s)

    @classmethod
    def of(cls, scenario: Scenario) -> Timeline:
        time = Timebase(scenario.model.ts_s)
        actions = scenario.task_actions(time.epoch_ns)

        def seconds(t_ns: int) -> float:
            return time.seconds(t_ns)

        by_command = {a.command: a for a in actions}
        walk_s = seconds(from_datetime(by_command["walk"].execute_at))
        gait = scenario.leader_gait
        grasp, release = by_command.get("grasp"), by_command.get("release")
        grasp_end_s = release_s = None
        if grasp is not None and release is not None:
            grasp_end_s = seconds(from_datetime(grasp.execute_at))
            grasp_end_s += float(grasp.params.get("duration_s", 0.0))
            release_s = seconds(from_datetime(release.execute_at))
        return cls(
            scenario.model.ts_s,
            seconds(from_datetime(task_part(actions)[0].execute_at)),
            walk_s,
            walk_s + gait.walk_end_s + scenario.metrics.settle_s,
            seconds(task_end_ns(actions)),
            grasp_end_s,
            release_s,
        )

    def tick(self, t_s: float) -> int:
        return round(t_s / self.ts_s)


@dataclass(frozen=True)
class RobotSnapshot:
    """One robot's body after a tick (world frame unless said)."""

    com_m: Array  # (2,) its true CoM
    feet_m: Array | None = None  # (2, 2) the left and right ankles' (x, y)
    feet_yaw_rad: Array | None = None  # (2,) the left and right feet's yaw
    torso_z_axis: Array | None = None  # (3,) the torso's up axis
    tilt_rad: float = 0.0  # the torso's lean from the true vertical
    fell: bool = False
    joint_targets: Array | None = None  # (22,) the servos' targets the tick ended at
    com_height_m: float | None = None  # its true CoM's height above the floor


@dataclass(frozen=True)
class StretcherSnapshot:
    """The stretcher after a tick."""

    held: bool
    tilt_rad: float
    internal_force_n: float  # along the poles, > 0 compression
    hand_forces_n: Array  # (4,) |each hand's force| in grip order
    height_m: float
    position_m: Array  # (3,)


@dataclass(frozen=True)
class TickSnapshot:
    """What tick k's physics left: each robot's body, the stretcher, every body's pose, the
    contacts (raw, as the world's physics track reads them)."""

    tick: int
    robots: dict[str, RobotSnapshot]
    stretcher: StretcherSnapshot | None = None
    body_poses: Array | None = None  # (n, 7): position, quaternion (w, x, y, z)
    contacts: ContactFrame | None = None


@dataclass
class RobotPort:
    """What the tick protocol tracks of one robot's hardware link, whatever the world."""

    role: str
    responsive: bool = True
    gone: bool = False  # its liveliness token went: not waited for
    missed: int = 0  # ticks its command did not come in time
    held: int = 0  # ticks stepped on its held command (told to it in its samples)
    malformed: int = 0  # commands of the right tick with the wrong number of joints
    late: int = 0  # commands for a tick already stepped
    refused: int = 0  # states of a tick outside the world's window
    last_command_tick: int = -1
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Shot:
    """One robot's camera frame: the message and the image it carries (height, width, 3)."""

    frame: CameraFrame
    image: Array


class World(Protocol):
    """Both robots' hardware and the physics between ticks."""

    scenario: Scenario
    body_names: list[str]  # the bodies of `TickSnapshot.body_poses`, in order (none: [])
    destination_xy: tuple[float, float] | None  # where the stretcher is to be placed (none)

    def pose(self, role: str) -> Pose2:
        """The robot's own frame in the world (the leader's frame is the world's)."""
        ...

    def sensors(self, role: str, k: int, header: Header, sim_ns: int) -> Sensors:
        """What the robot's hardware reports at tick k."""
        ...

    def camera_shots(self, k: int, stamp: Callable[[], Header]) -> dict[str, Shot]:
        """Each robot's camera frame of tick k's state when one is due (`[world]
        camera_hz`), `stamp` giving each message its header; {} when none is (or no camera)."""
        ...

    def apply(
        self, role: str, positions: list[float], head: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        """This tick's joint targets (22, JOINT_ORDER; checked by the protocol) and the head's
        (HeadYaw, HeadPitch)."""
        ...

    def hold(self, role: str) -> None:
        """No command this tick: the last one is held (as NAO's DCM does)."""
        ...

    def advance(self) -> None:
        """Physics from this tick to the next."""
        ...

    def snapshot(self, k: int) -> TickSnapshot:
        """What tick k's physics left (nothing moves until the next `advance`)."""
        ...

    def physics_track(self) -> PhysicsTrack | None:
        """The books of what only a physical world has (None: the world has none)."""
        ...

    def report(self) -> dict[str, dict[str, Any]]:
        """Per robot, what the world's hardware saw beyond the protocol (clamped targets,
        a fall)."""
        ...

    def close(self) -> None:
        """What the run held (the cameras' renderers), let go in the thread that ran it."""
        ...
