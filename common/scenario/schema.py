"""The scenario file's schema (docs/scenarios.md): one msgspec Struct per TOML table.

Every default is written here once and is the value that works in physics (the MuJoCo world):
a scenario file says what differs. Units are in the names (`_m`, `_s`, `_deg`, `_ns`, `_mps2`).
Constraints are part of the types, so a bad value is refused where it is read, with its field.
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec

Positive = Annotated[float, msgspec.Meta(gt=0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0)]
Fraction = Annotated[float, msgspec.Meta(ge=0, le=1)]
OpenFraction = Annotated[float, msgspec.Meta(gt=0, lt=1)]
Probability = Annotated[float, msgspec.Meta(ge=0, le=1)]
AtLeastOne = Annotated[int, msgspec.Meta(ge=1)]
Vec2 = tuple[float, float]
Footstep = Annotated[list[float], msgspec.Meta(min_length=2, max_length=3)]  # [x, y(, deg)]


class Table(msgspec.Struct, kw_only=True, frozen=True, forbid_unknown_fields=True):
    """A TOML table of a scenario: unknown fields are errors."""


class ScenarioMeta(Table, frozen=True):
    """`[scenario]`: what the file is."""

    name: str = ""  # "": the file's stem
    description: str = ""
    extends: str | None = None  # another scenario file (relative to this one) this one amends


class ModelSettings(Table, frozen=True):
    """`[model]`: the controllers' cart-table (Eq. 10)."""

    ts_s: Positive = 0.01  # NAO's DCM cycle
    com_height_m: Positive = 0.26  # NAO's walking CoM height
    gravity_mps2: Positive = 9.80665


class ControllerSettings(Table, frozen=True):
    """`[controller]`: Eq. 12's weights (Kajita et al. 2003's values), the preview, the loop."""

    preview_s: Positive = 1.6
    qe: Positive = 1.0
    qx: NonNegative = 0.0
    r: Positive = 1e-6
    loop: Literal["open", "closed"] = "closed"
    deviation_filter_s: NonNegative = 0.5  # follower: low-pass of the leader's deviation (preview)


class FormationSettings(Table, frozen=True):
    """`[formation]`: the follower's frame in the leader's (Eq. 17) and the offset of Eq. 19."""

    follower_pose: tuple[float, float, float] = (1.0, 0.0, 180.0)  # x m, y m, heading deg
    offset_m: Vec2 | None = None  # None: the pose's x, y
    velocity_offset_mps: float = 0.0
    acceleration_offset_mps2: float = 0.0


class GaitSettings(Table, frozen=True):
    """`[gait]`: the leader's walk in its frame."""

    footsteps_m: list[Footstep] = []  # ZMP target of each landing, alternately left and right
    goal: tuple[float, float, float] | None = None  # x m, y m, heading deg: walk there instead
    waypoints: list[tuple[float, float, float]] = []  # poses the walk to the goal passes first
    pivot: Literal["pair", "self"] = "pair"  # what the pair's walk turns about
    max_separation_m: Positive = 0.11  # a planned step's widest ankle separation (NAO: 0.16)
    start_zmp_m: Vec2 = (0.0, 0.0)
    first_foot: Literal["left", "right"] = "left"
    stance_width_m: Positive = 0.06
    zmp_inset_m: NonNegative = 0.01  # NAO's inner FSRs sit 1.9-2.3 cm inside the ankle
    step_s: Positive = 0.8
    double_support_ratio: OpenFraction = 0.25
    initial_stand_s: NonNegative = 1.5
    final_stand_s: NonNegative = 2.0
    swing_height_m: NonNegative = 0.025
    close: bool = True  # a closing step brings the last foot beside the other


class Push(Table, frozen=True):
    """An impulse on a body's CoM (simhost: on its torso, one physics step)."""

    time_s: float  # from the walk's start (negative: before it)
    impulse_ns: Vec2  # N·s, leader frame


class BodySettings(Table, frozen=True):
    """`[world.leader]`, `[world.follower]`: how one body differs from its robot's model."""

    com_height_m: Positive | None = None  # the body's true CoM height (None: the model's)
    zmp_offset_m: Vec2 = (0.0, 0.0)
    pushes: list[Push] = []
    mass_kg: Positive = 5.305


class WorldSettings(Table, frozen=True):
    """`[world]`: the world the robots are in (both worlds take every field)."""

    floor_slope_deg: Vec2 = (0.0, 0.0)  # the floor rises towards +x, +y of the leader's frame
    zmp_noise_std_m: NonNegative = 0.0  # FSR centre-of-pressure noise, per axis
    friction: Positive = 1.0
    seed: int = 0
    stretcher_mass_kg: Positive = 0.5
    stretcher_length_m: Positive = 1.0
    camera_hz: Annotated[float, msgspec.Meta(ge=0.0, le=30.0)] = 0.0  # 0: no camera frames
    leader: BodySettings = msgspec.field(default_factory=BodySettings)
    follower: BodySettings = msgspec.field(default_factory=BodySettings)


class MetricsSettings(Table, frozen=True):
    """`[metrics]`."""

    settle_s: NonNegative = 1.0  # steady state: from this long after the walk's last change


class TaskSettings(Table, frozen=True):
    """`[task]`: the plan's phases (the consensus command array, Table 3)."""

    lead_s: NonNegative = 3.0
    settle_s: NonNegative = 0.1
    grasp_s: NonNegative = 1.0
    lift_s: NonNegative = 1.0
    lift_height_m: NonNegative = 0.05
    place_s: NonNegative = 1.0
    release_s: NonNegative = 1.0
    final_stand_s: NonNegative = 1.0
    carry: bool = True  # grasp, lift, and place the stretcher around the walk


class LinkSettings(Table, frozen=True):
    """`[network.<link>]`: one directed link's injected impairments."""

    delay_s: NonNegative = 0.0
    jitter: Literal["none", "uniform", "normal", "pareto"] = "none"
    jitter_s: NonNegative = 0.0
    jitter_shape: Positive = 3.0
    loss: Probability = 0.0
    burst_enter: Probability = 0.0
    burst_leave: Probability = 1.0
    duplicate: Probability = 0.0
    reorder: Probability = 0.0
    reorder_delay_s: NonNegative = 0.0
    partition_s: Vec2 | None = None
    pause_s: Vec2 | None = None
    seed: int = 0


class NetworkSettings(Table, frozen=True):
    """`[network]`."""

    leader_to_follower: LinkSettings | None = None
    follower_to_leader: LinkSettings | None = None


class SafetySettings(Table, frozen=True):
    """`[safety]`: application deadlines (Zenoh's 10 s lease is far too slow)."""

    deadline_ticks: AtLeastOne = 15  # no new state from the peer this long: both stop
    max_age_ticks: AtLeastOne = 50  # the peer's newest state older than this: both stop
    tick_window: AtLeastOne = 1000  # a message's tick this far from the receiver's is refused
    sensor_timeout_s: Positive = 3.0  # wall: no world tick this long: the world is gone
    peer_wait_s: NonNegative = 1.0  # wall: lockstep wait for the peer's previous state
    command_timeout_s: Positive = 2.0  # wall: the world holds a silent robot's command after this


class StabiliserSettings(Table, frozen=True):
    """`[stabiliser]`: the sole-sensor stabiliser (Kajita et al. 2010 in spirit) for
    position-servoed legs. `enabled = false` runs the paper's controller alone, as on a
    cart-table body (the LIPM world); then [estimator], [feedforward] and [follower] are the
    paper's (no filters, every term of Eq. 13, a fast observer, no feedforward)."""

    enabled: bool = True
    com_zmp_gain_per_s: NonNegative = 0.0  # CoM–ZMP feedback
    com_leak_s: Positive = 1.0
    com_limit_m: NonNegative = 0.02
    ankle_pitch_gain_rad_per_ms: NonNegative = 0.5  # ankle damping on each foot's CoP
    ankle_roll_gain_rad_per_ms: NonNegative = 0.0
    ankle_leak_s: Positive = 0.5
    ankle_limit_rad: NonNegative = 0.1
    gyro_damping_s: NonNegative = 0.03  # ankles turn with the torso's rate
    force_gain_m_per_ns: NonNegative = 0.001  # foot force difference control (double support)
    force_leak_s: Positive = 0.5
    force_limit_m: NonNegative = 0.01
    foot_margin_m: NonNegative = 0.005


class EstimatorSettings(Table, frozen=True):
    """`[estimator]`: how a physical robot estimates its state (with the stabiliser on)."""

    observer_pole: Annotated[float, msgspec.Meta(ge=0, le=0.99)] = 0.98
    leg_odometry: bool = True  # feet taken where the legs' FK measures each landing
    load_sensing: bool = True  # the held load read from the arms' servos
    cumulative_error_y_share: Fraction = 0.1  # of the lateral ZMP error Eq. 13's sum takes
    zmp_bias_filter_s: Positive = 1.0  # Eq. 13 sums the soles' deviation from the model this slow
    standing_error_y_share: Fraction = 1.0  # … of the lateral error after the walk
    standing_y_filter_s: Positive = 0.1  # … and the lateral deviation this slow then


class FeedforwardSettings(Table, frozen=True):
    """`[feedforward]`: what a physical body needs beyond the cart-table (stabiliser on)."""

    multibody_share: Fraction = 1.0  # of the links' own ZMP the preview corrects
    multibody_delay_s: NonNegative = 0.04  # … as the body makes it, behind its targets
    command_lead_s: NonNegative = 0.01  # the IK aims this far ahead on the CoM plan
    swing_level: Fraction = 0.5  # share of the torso's tilt against the floor the swing undoes
    swing_sag_compensation: Fraction = 1.0  # the swing foot rides the stance leg's sag
    lateral_lag_feedback: Fraction = 0.5  # the CoM moves laterally against that error


class FollowerSettings(Table, frozen=True):
    """`[follower]`: how the follower takes the leader's ZMP (stabiliser on)."""

    reference_filter_s: NonNegative = 1.0  # low-pass of the leader's deviation (Eq. 17)
    lateral_filter_s: NonNegative = 3.0  # the same in y, reference and preview


class ApproachSettings(Table, frozen=True):
    """`[approach]`: each robot starts away from its grasp pose, finds the stretcher with its
    bottom camera and walks there (docs/perception.md, The approach)."""

    enabled: bool = False
    seed: int = 0  # the start poses' draw (a stream per robot)
    distance_m: tuple[Positive, Positive] = (0.4, 1.0)  # the start's distance from the grasp pose
    bearing_deg: Annotated[float, msgspec.Meta(ge=0.0, le=60.0)] = 30.0  # its direction, ± off
    heading_deg: Annotated[float, msgspec.Meta(ge=0.0, le=60.0)] = 30.0  # its heading, ± off
    budget_s: Positive = 50.0  # the task's first action this long after the approach's
    tolerance_m: Positive = 0.005  # a look that finds the grasp pose nearer: no correction walk
    tolerance_deg: Positive = 1.5
    corrections: Annotated[int, msgspec.Meta(ge=0, le=5)] = 2
    look_pitch_deg: Annotated[float, msgspec.Meta(ge=-38.5, le=29.5)] = -14.0  # up: negative


class ScenarioFile(Table, frozen=True):
    """A whole scenario file."""

    gait: GaitSettings
    scenario: ScenarioMeta = msgspec.field(default_factory=ScenarioMeta)
    model: ModelSettings = msgspec.field(default_factory=ModelSettings)
    controller: ControllerSettings = msgspec.field(default_factory=ControllerSettings)
    formation: FormationSettings = msgspec.field(default_factory=FormationSettings)
    world: WorldSettings = msgspec.field(default_factory=WorldSettings)
    metrics: MetricsSettings = msgspec.field(default_factory=MetricsSettings)
    task: TaskSettings = msgspec.field(default_factory=TaskSettings)
    network: NetworkSettings = msgspec.field(default_factory=NetworkSettings)
    safety: SafetySettings = msgspec.field(default_factory=SafetySettings)
    stabiliser: StabiliserSettings = msgspec.field(default_factory=StabiliserSettings)
    estimator: EstimatorSettings = msgspec.field(default_factory=EstimatorSettings)
    feedforward: FeedforwardSettings = msgspec.field(default_factory=FeedforwardSettings)
    follower: FollowerSettings = msgspec.field(default_factory=FollowerSettings)
    approach: ApproachSettings = msgspec.field(default_factory=ApproachSettings)
