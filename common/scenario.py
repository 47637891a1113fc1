"""Scenario files (TOML): the task, the model, the controller, the formation and the plant.

`load_scenario(path)` returns typed objects or raises ScenarioError naming the file and every
field at fault (unknown keys included). The format is documented in docs/scenarios.md.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from common.control.formation import FormationMatrix, Pose2
from common.control.gains import PreviewWeights, preview_steps
from common.control.gait import Foot, Footstep, GaitPlan, GaitTiming
from common.control.lipm import STANDARD_GRAVITY_MPS2, CartTableModel
from common.control.preview import LoopMode
from common.errors import ControlError, ScenarioError
from common.plant import NAO_MASS_KG, Push, RobotMismatch, WorldMismatch
from common.robot.stabiliser import StabiliserConfig
from common.robot.task import TaskTiming
from common.transport.impairment import (
    ImpairmentConfig,
    ImpairmentError,
    Jitter,
    JitterKind,
    Loss,
    Window,
)

T = TypeVar("T")


class _Required:
    """Marks a field with no default: leaving it out is a problem."""


REQUIRED = _Required()
ORIGIN_2D: tuple[float, ...] = (0.0, 0.0)
FACING_1M_AHEAD: tuple[float, ...] = (1.0, 0.0, 180.0)


@dataclass(frozen=True)
class ControllerConfig:
    """Preview horizon, weights of Eq. 12 and the loop mode."""

    preview_s: float
    weights: PreviewWeights
    loop: LoopMode
    deviation_filter_s: float = 0.5  # follower: low-pass of the leader's deviation (preview)

    def preview_steps(self, ts_s: float) -> int:
        return preview_steps(self.preview_s, ts_s)


@dataclass(frozen=True)
class SafetyConfig:
    """Application deadlines (design.md, Safety): Zenoh's 10 s lease is far too slow."""

    deadline_ticks: int = 15  # no new state from the peer this long → both stop
    max_age_ticks: int = 50  # the peer's newest state older than this → both stop
    sensor_timeout_s: float = 3.0  # wall: no world tick this long → the world is gone
    peer_wait_s: float = 1.0  # wall: lockstep wait for the peer's state before going on
    command_timeout_s: float = 2.0  # wall: the world holds a silent robot's command after this
    # The wall waits detect a hung process; they nest (peer < command < sensor) so that one
    # robot waiting for the other is never taken for a silent robot, nor the world for gone.


@dataclass(frozen=True)
class MetricsConfig:
    """Steady state begins `settle_s` after the walk's last reference change."""

    settle_s: float = 1.0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    name: str
    description: str
    source: str
    model: CartTableModel
    controller: ControllerConfig
    follower_pose: Pose2
    formation: FormationMatrix
    leader_gait: GaitPlan
    world: WorldMismatch
    leader_body: RobotMismatch
    follower_body: RobotMismatch
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    task: TaskTiming = field(default_factory=TaskTiming)
    links: dict[str, ImpairmentConfig] = field(default_factory=dict)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    stabiliser: StabiliserConfig = field(default_factory=StabiliserConfig)
    stabiliser_on: bool = False  # the robots run the stabiliser (`--stabiliser` overrides)

    def gait_of(self, role: str) -> GaitPlan:
        """A robot's walk in its own frame: the leader's, or the follower's mirror of it."""
        return self.leader_gait if role == "leader" else self.follower_gait

    def link(self, name: str) -> ImpairmentConfig:
        """A directed link's impairments ("leader_to_follower", "follower_to_leader")."""
        return self.links.get(name, ImpairmentConfig())

    @property
    def follower_gait(self) -> GaitPlan:
        """The follower's mirror walk in its own frame (Eq. 17 with the offset)."""
        return self.leader_gait.transformed(self.follower_pose, self.formation.position_offset_m)


class _Fields:
    """Reads one TOML table, collecting problems as 'table.key: what is wrong'."""

    def __init__(self, table: Any, where: str, problems: list[str]) -> None:
        self.where = where
        self.problems = problems
        self.table: dict[str, Any] = table if isinstance(table, dict) else {}
        if not isinstance(table, dict):
            problems.append(f"{where}: must be a table")
        self.used: set[str] = set()

    def name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def get(
        self,
        key: str,
        kind: Callable[[Any], T],
        default: T | _Required | None = REQUIRED,
        check: Callable[[T], str | None] | None = None,
    ) -> T | None:
        self.used.add(key)
        fallback = None if isinstance(default, _Required) else default
        if key not in self.table:
            if isinstance(default, _Required):
                self.problems.append(f"{self.name(key)}: missing")
            return fallback
        try:
            value = kind(self.table[key])
        except (TypeError, ValueError) as exc:
            self.problems.append(f"{self.name(key)}: {exc}")
            return fallback
        if check is not None and (why := check(value)) is not None:
            self.problems.append(f"{self.name(key)}: {why} (got {self.table[key]!r})")
            return fallback
        return value

    def sub(self, key: str, required: bool = True) -> _Fields:
        self.used.add(key)
        if key not in self.table:
            if required:
                self.problems.append(f"{self.name(key)}: missing table")
            return _Fields({}, self.name(key), self.problems)
        return _Fields(self.table[key], self.name(key), self.problems)

    def finish(self) -> None:
        for key in sorted(set(self.table) - self.used):
            self.problems.append(f"{self.name(key)}: unknown field")


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"expected a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value}")
    return float(value)


def _integer(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"expected an integer, got {type(value).__name__}")
    return value


def _text(value: Any) -> str:
    if not isinstance(value, str):
        raise TypeError(f"expected a string, got {type(value).__name__}")
    return value


def _boolean(value: Any) -> bool:
    if not isinstance(value, bool):
        raise TypeError(f"expected true or false, got {type(value).__name__}")
    return value


def _vector(size: int) -> Callable[[Any], tuple[float, ...]]:
    def parse(value: Any) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != size:
            raise TypeError(f"expected a list of {size} numbers")
        return tuple(_number(v) for v in value)

    return parse


def _points(value: Any) -> list[tuple[float, float]]:
    if not isinstance(value, list) or not value:
        raise TypeError("expected a non-empty list of [x, y] points")
    out: list[tuple[float, float]] = []
    for i, item in enumerate(value):
        try:
            x, y = _vector(2)(item)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"point {i}: {exc}") from exc
        out.append((x, y))
    return out


def _positive(v: float) -> str | None:
    return None if v > 0 else "must be > 0"


def _non_negative(v: float) -> str | None:
    return None if v >= 0 else "must be ≥ 0"


def _fraction(v: float) -> str | None:
    return None if 0 < v < 1 else "must lie in (0, 1)"


def _one_of(*options: str) -> Callable[[str], str | None]:
    def check(v: str) -> str | None:
        return None if v in options else f"must be one of {', '.join(options)}"

    return check


def _footsteps(
    start: tuple[float, ...], points: list[tuple[float, float]], first: Foot, problems: list[str]
) -> list[Footstep]:
    """Alternate feet from `first`; each must land on its own side of the support point."""
    steps: list[Footstep] = []
    foot = first
    support_y = start[1]
    for i, (x, y) in enumerate(points):
        if (y - support_y) * foot.outward <= 0:
            side = "left of" if foot is Foot.LEFT else "right of"
            problems.append(
                f"gait.footsteps_m[{i}]: the {foot} foot must land {side} the support point "
                f"(y = {support_y:+.3f} m), got y = {y:+.3f} m"
            )
        steps.append(Footstep(foot, x, y))
        support_y = y
        foot = foot.other
    return steps


def _pushes(value: Any) -> tuple[Push, ...]:
    if not isinstance(value, list):
        raise TypeError("expected a list of {time_s, impulse_ns} tables")
    pushes = []
    for i, item in enumerate(value):
        if not isinstance(item, dict) or set(item) != {"time_s", "impulse_ns"}:
            raise TypeError(f"push {i}: expected exactly the keys time_s and impulse_ns")
        ix, iy = _vector(2)(item["impulse_ns"])
        pushes.append(Push(_number(item["time_s"]), (ix, iy)))
    return tuple(pushes)


def _body(fields: _Fields) -> RobotMismatch:
    offset = fields.get("zmp_offset_m", _vector(2), ORIGIN_2D) or ORIGIN_2D
    body = RobotMismatch(
        com_height_m=fields.get("com_height_m", _number, None, _positive),
        zmp_offset_m=(offset[0], offset[1]),
        pushes=fields.get("pushes", _pushes, ()) or (),
        mass_kg=fields.get("mass_kg", _number, NAO_MASS_KG, _positive) or NAO_MASS_KG,
        com_raise_m=fields.get("com_raise_m", _number, 0.0) or 0.0,
    )
    fields.finish()
    return body


LINKS = ("leader_to_follower", "follower_to_leader")


def _window(value: Any) -> Window | None:
    if value is None:
        return None
    start, end = _vector(2)(value)
    return Window(start, end)


def _impairment(fields: _Fields) -> ImpairmentConfig | None:
    """[network.<link>]: delay, jitter, loss (Bernoulli or burst), duplication, reordering,
    partition and pause windows (s from the run's start), seed."""
    get = fields.get
    delay = get("delay_s", _number, 0.0, _non_negative) or 0.0
    jitter_kind = get("jitter", _text, "none", _one_of(*[k.value for k in JitterKind]))
    jitter_s = get("jitter_s", _number, 0.0, _non_negative) or 0.0
    shape = get("jitter_shape", _number, 3.0, _positive) or 3.0
    loss = get("loss", _number, 0.0, _probability) or 0.0
    enter = get("burst_enter", _number, 0.0, _probability) or 0.0
    leave = get("burst_leave", _number, 1.0, _probability)
    duplicate = get("duplicate", _number, 0.0, _probability) or 0.0
    reorder = get("reorder", _number, 0.0, _probability) or 0.0
    reorder_delay = get("reorder_delay_s", _number, 0.0, _non_negative) or 0.0
    partition = get("partition_s", lambda v: v, None)
    pause = get("pause_s", lambda v: v, None)
    seed = get("seed", _integer, 0) or 0
    fields.finish()
    try:
        return ImpairmentConfig(
            delay_s=delay,
            jitter=Jitter(JitterKind(jitter_kind or "none"), jitter_s, shape),
            loss=Loss(rate=loss, p_good_to_bad=enter, p_bad_to_good=1.0 if leave is None else leave)
            if enter > 0
            else Loss(rate=loss),
            duplicate=duplicate,
            reorder=reorder,
            reorder_delay_s=reorder_delay,
            partition=_window(partition),
            pause=_window(pause),
            seed=seed,
        )
    except (ImpairmentError, TypeError, ValueError) as exc:
        fields.problems.append(f"{fields.where}: {exc}")
        return None


def _probability(v: float) -> str | None:
    return None if 0 <= v <= 1 else "must be a probability in [0, 1]"


def parse_scenario(data: dict[str, Any], source: str) -> Scenario:
    """Validate a parsed TOML document; raise ScenarioError listing every problem."""
    problems: list[str] = []
    root = _Fields(data, "", problems)

    meta = root.sub("scenario")
    name = meta.get("name", _text)
    description = meta.get("description", _text, "") or ""
    meta.finish()

    model_f = root.sub("model")
    ts = model_f.get("ts_s", _number, REQUIRED, _positive)
    zc = model_f.get("com_height_m", _number, REQUIRED, _positive)
    g = model_f.get("gravity_mps2", _number, STANDARD_GRAVITY_MPS2, _positive)
    model_f.finish()

    ctl = root.sub("controller")
    preview = ctl.get("preview_s", _number, REQUIRED, _positive)
    qe = ctl.get("qe", _number, 1.0, _positive)
    qx = ctl.get("qx", _number, 0.0, _non_negative)
    r = ctl.get("r", _number, 1e-6, _positive)
    loop = ctl.get("loop", _text, "closed", _one_of("open", "closed"))
    deviation_filter = ctl.get("deviation_filter_s", _number, 0.5, _non_negative)
    ctl.finish()

    form = root.sub("formation")
    pose = form.get("follower_pose", _vector(3), FACING_1M_AHEAD)
    offset = form.get("offset_m", _vector(2), None)
    dv = form.get("velocity_offset_mps", _number, 0.0)
    da = form.get("acceleration_offset_mps2", _number, 0.0)
    form.finish()

    gait_f = root.sub("gait")
    start = gait_f.get("start_zmp_m", _vector(2), ORIGIN_2D)
    first = gait_f.get("first_foot", _text, "left", _one_of("left", "right"))
    points = gait_f.get("footsteps_m", _points)
    stance = gait_f.get("stance_width_m", _number, REQUIRED, _positive)
    inset = gait_f.get("zmp_inset_m", _number, 0.0, _non_negative)
    step_s = gait_f.get("step_s", _number, 0.8, _positive)
    ds_ratio = gait_f.get("double_support_ratio", _number, 0.25, _fraction)
    stand0 = gait_f.get("initial_stand_s", _number, 1.5, _non_negative)
    stand1 = gait_f.get("final_stand_s", _number, 2.0, _non_negative)
    swing_h = gait_f.get("swing_height_m", _number, 0.025, _non_negative)
    close = gait_f.get("close", _boolean, True)
    gait_f.finish()

    plant_f = root.sub("plant", required=False)
    slope = plant_f.get("floor_slope_deg", _vector(2), ORIGIN_2D)
    noise = plant_f.get("zmp_noise_std_m", _number, 0.0, _non_negative)
    seed = plant_f.get("seed", _integer, 0)
    preroll = plant_f.get("preroll_s", _number, 3.0, _non_negative)
    leader_body = _body(plant_f.sub("leader", required=False))
    follower_body = _body(plant_f.sub("follower", required=False))
    plant_f.finish()

    metrics_f = root.sub("metrics", required=False)
    settle = metrics_f.get("settle_s", _number, 1.0, _non_negative)
    metrics_f.finish()

    task_f = root.sub("task", required=False)
    defaults = TaskTiming()
    task_values = {
        name: task_f.get(name, _number, getattr(defaults, name), _non_negative)
        for name in TaskTiming.__dataclass_fields__
    }
    task_f.finish()

    network_f = root.sub("network", required=False)
    links: dict[str, ImpairmentConfig] = {}
    for link_name in LINKS:
        if link_name in network_f.table:
            config = _impairment(network_f.sub(link_name))
            if config is not None:
                links[link_name] = config
    network_f.finish()

    safety_f = root.sub("safety", required=False)
    safe = SafetyConfig()
    deadline = safety_f.get(
        "deadline_ticks", _integer, safe.deadline_ticks, lambda v: None if v >= 1 else "≥ 1"
    )
    max_age = safety_f.get(
        "max_age_ticks", _integer, safe.max_age_ticks, lambda v: None if v >= 1 else "≥ 1"
    )
    sensor_timeout = safety_f.get("sensor_timeout_s", _number, safe.sensor_timeout_s, _positive)
    peer_wait = safety_f.get("peer_wait_s", _number, safe.peer_wait_s, _non_negative)
    command_timeout = safety_f.get("command_timeout_s", _number, safe.command_timeout_s, _positive)
    safety_f.finish()
    waits = (peer_wait, command_timeout, sensor_timeout)
    if None not in waits and not waits[0] < waits[1] < waits[2]:  # type: ignore[operator]
        problems.append(
            "safety: peer_wait_s < command_timeout_s < sensor_timeout_s must hold "
            f"(got {peer_wait} s, {command_timeout} s, {sensor_timeout} s)"
        )

    stabiliser_f = root.sub("stabiliser", required=False)
    stabiliser_on = stabiliser_f.get("enabled", _boolean, False)
    stabiliser_values = {
        name: stabiliser_f.get(name, _number, getattr(StabiliserConfig(), name))
        for name in StabiliserConfig.__dataclass_fields__
    }
    stabiliser_f.finish()
    stabiliser = StabiliserConfig(**{k: float(v or 0.0) for k, v in stabiliser_values.items()})
    problems.extend(f"stabiliser.{why}" for why in stabiliser.problems())
    root.finish()

    footsteps = _footsteps(start or (0.0, 0.0), points or [], Foot(first or "left"), problems)
    if problems:
        raise ScenarioError(source, problems)
    assert ts is not None and zc is not None and g is not None and preview is not None
    assert qe is not None and qx is not None and r is not None and loop is not None
    assert pose is not None and start is not None and stance is not None and inset is not None
    assert step_s is not None and ds_ratio is not None and stand0 is not None
    assert stand1 is not None and swing_h is not None and close is not None
    assert deadline is not None and sensor_timeout is not None and peer_wait is not None
    assert command_timeout is not None and max_age is not None
    try:
        model = CartTableModel(ts, zc, g)
        controller = ControllerConfig(
            preview,
            PreviewWeights(qe, qx, r),
            LoopMode(loop),
            0.5 if deviation_filter is None else deviation_filter,
        )
        controller.preview_steps(ts)
        follower_pose = Pose2(pose[0], pose[1], math.radians(pose[2]))
        dx, dy = offset if offset is not None else (pose[0], pose[1])
        formation = FormationMatrix(dx, dy, dv or 0.0, da or 0.0)
        timing = GaitTiming(step_s, ds_ratio, stand0, stand1, swing_h)
        gait = GaitPlan(np.array(start), footsteps, timing, stance, inset, close)
    except ControlError as exc:
        raise ScenarioError(source, [str(exc)]) from exc
    return Scenario(
        name=name or Path(source).stem,
        description=description,
        source=source,
        model=model,
        controller=controller,
        follower_pose=follower_pose,
        formation=formation,
        leader_gait=gait,
        world=WorldMismatch(
            (slope[0], slope[1]) if slope else (0.0, 0.0),
            noise or 0.0,
            seed or 0,
            3.0 if preroll is None else preroll,
        ),
        leader_body=leader_body,
        follower_body=follower_body,
        metrics=MetricsConfig(settle or 0.0),
        task=TaskTiming(**{k: float(v or 0.0) for k, v in task_values.items()}),
        links=links,
        safety=SafetyConfig(deadline, max_age, sensor_timeout, peer_wait, command_timeout),
        stabiliser=stabiliser,
        stabiliser_on=bool(stabiliser_on),
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    source = str(path)
    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        raise ScenarioError(source, [f"cannot read the file: {exc.strerror}"]) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, [f"not valid TOML: {exc}"]) from exc
    return parse_scenario(data, source)
