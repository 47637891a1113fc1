"""Scenario files (TOML) → a validated `Scenario`: the task, the model, the controller, the
formation, the world and the robots' settings.

`load_scenario(path)` reads the file (and the files it `extends`), decodes it into the schema
(common/scenario/schema.py), and builds the domain objects; it raises ScenarioError naming the
file and every field at fault. The format is documented in docs/scenarios.md.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from common.control.footstep_planner import clear_footsteps
from common.control.formation import FormationMatrix, Pose2
from common.control.gains import PreviewWeights, preview_steps
from common.control.gait import Foot, Footstep, GaitPlan, GaitTiming, lateral_offset_m
from common.control.lipm import CartTableModel
from common.control.preview import LoopMode
from common.control.step_limits import walk_problems
from common.errors import ControlError, ScenarioError
from common.protocol.messages import PlanAction
from common.robot.task import approach_actions, task_actions
from common.scenario import schema
from common.scenario.bounds import plan_problems, settings_problems
from common.scenario.goal_walk import goal_walks, stance_limits
from common.scenario.validate import decode_table
from common.transport.impairment import (
    ImpairmentConfig,
    ImpairmentError,
    Jitter,
    JitterKind,
    Loss,
    Window,
)

LINKS = ("leader_to_follower", "follower_to_leader")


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
class Scenario:
    """A validated scenario: its settings (`settings`, the schema) and the objects built from
    them."""

    name: str
    description: str
    source: str
    settings: schema.ScenarioFile
    model: CartTableModel
    controller: ControllerConfig
    follower_pose: Pose2
    formation: FormationMatrix
    leader_gait: GaitPlan
    follower_gait: GaitPlan  # the follower's walk in its own frame (Eq. 17, or planned)
    links: dict[str, ImpairmentConfig]

    @property
    def world(self) -> schema.WorldSettings:
        return self.settings.world

    @property
    def leader_body(self) -> schema.BodySettings:
        return self.settings.world.leader

    @property
    def follower_body(self) -> schema.BodySettings:
        return self.settings.world.follower

    def body_of(self, role: str) -> schema.BodySettings:
        return self.leader_body if role == "leader" else self.follower_body

    @property
    def task(self) -> schema.TaskSettings:
        return self.settings.task

    @property
    def approach(self) -> schema.ApproachSettings:
        return self.settings.approach

    @property
    def load_share_kg(self) -> float:
        """What each robot's hands carry once the stretcher is lifted: half its mass."""
        return self.settings.world.stretcher_mass_kg / 2

    @property
    def safety(self) -> schema.SafetySettings:
        return self.settings.safety

    @property
    def metrics(self) -> schema.MetricsSettings:
        return self.settings.metrics

    @property
    def stabiliser_on(self) -> bool:
        return self.settings.stabiliser.enabled

    def changed(self, table: str, fields: tuple[str, ...] | None = None) -> list[str]:
        """`table.field = value` for each of a table's fields (all, or `fields`) the scenario
        sets away from the schema's default (a nested table: `table.sub.field`)."""
        return _changed(getattr(self.settings, table), table, fields)

    def with_settings(self, **tables: Any) -> Scenario:
        """The same scenario with some of its tables replaced (e.g. `world=WorldSettings()`)."""
        return build_scenario(msgspec.structs.replace(self.settings, **tables), self.source)

    def task_actions(self, start_ns: int) -> list[PlanAction]:
        """The task's consensus plan rows from start_ns (common/robot/task.py), the walk
        carrying both robots' footsteps."""
        walks = {"leader": self.leader_gait, "follower": self.follower_gait}
        approach: list[PlanAction] = []
        if self.approach.enabled:  # the approach first, in its budget (docs/perception.md)
            approach = approach_actions(start_ns, self.approach.budget_s)
            start_ns += round(self.approach.budget_s * 1e9)
        task = task_actions(start_ns, self.task, self.leader_gait, self.load_share_kg, walks)
        return approach + task

    def gait_of(self, role: str) -> GaitPlan:
        """A robot's walk in its own frame: the leader's, or the follower's mirror of it."""
        return self.leader_gait if role == "leader" else self.follower_gait

    @property
    def turns(self) -> bool:
        """Whether the walks turn or were planned to a goal: the follower then tracks its own
        plan plus the leader's deviation (follower/controller.py)."""
        gaits = (self.leader_gait, self.follower_gait)
        return self.settings.gait.goal is not None or any(g.turns for g in gaits)

    def link(self, name: str) -> ImpairmentConfig:
        """A directed link's impairments ("leader_to_follower", "follower_to_leader")."""
        return self.links.get(name, ImpairmentConfig())


def _changed(value: Any, where: str, fields: tuple[str, ...] | None = None) -> list[str]:
    if value is None:
        return []
    default = type(value)()
    out: list[str] = []
    for name in fields or value.__struct_fields__:
        mine, theirs = getattr(value, name), getattr(default, name)
        if isinstance(mine, schema.Table):
            out += _changed(mine, f"{where}.{name}") if mine != theirs else []
        elif mine != theirs:
            out.append(f"{where}.{name} = {mine!r}")
    return out


def _footsteps(gait: schema.GaitSettings, problems: list[str]) -> list[Footstep]:
    """Alternate feet from the first; each must land on its own side of the support point,
    along the support foot's lateral axis; a third number is the foot's heading (deg)."""
    steps: list[Footstep] = []
    foot = Foot(gait.first_foot)
    support = np.array(gait.start_zmp_m, dtype=float)
    support_heading = 0.0
    for i, point in enumerate(gait.footsteps_m):
        x, y = point[0], point[1]
        heading = math.radians(point[2]) if len(point) == 3 else 0.0
        lateral = float(np.dot(np.array([x, y]) - support, lateral_offset_m(support_heading, 1.0)))
        if lateral * foot.outward <= 0:
            side = "left of" if foot is Foot.LEFT else "right of"
            problems.append(
                f"gait.footsteps_m[{i}]: the {foot} foot must land {side} the support point "
                f"(y = {support[1]:+.3f} m), got y = {y:+.3f} m"
            )
        steps.append(Footstep(foot, x, y, heading))
        support, support_heading = np.array([x, y]), heading
        foot = foot.other
    if gait.goal is not None and steps:
        problems.append("gait: give footsteps_m or goal, not both")
    if gait.waypoints and gait.goal is None:
        problems.append("gait.waypoints: lead to a goal; give gait.goal too")
    if gait.goal is None and not steps:
        problems.append("gait.footsteps_m: give at least one footstep (or a goal)")
    return steps


def _walks(
    settings: schema.ScenarioFile,
    footsteps: list[Footstep],
    pose: Pose2,
    formation: FormationMatrix,
    timing: GaitTiming,
) -> tuple[GaitPlan, GaitPlan]:
    """Both robots' walks in their own frames: the leader's footsteps and the follower's mirror
    of them (Eq. 17 with the formation offset, turning with each landing's heading when the
    pair turns about itself: `pivot = "pair"`), or both planned in lockstep to the goal
    (common/control/pair_walk.py). ControlError when a walk breaks NAO's step limits."""
    g = settings.gait
    start = np.array(g.start_zmp_m, dtype=float)

    def walk(origin: np.ndarray, steps: list[Footstep], width: float) -> GaitPlan:
        return GaitPlan(origin, steps, timing, width, g.zmp_inset_m, g.close)

    if g.goal is None:
        cleared = clear_footsteps(start, footsteps, g.stance_width_m, g.zmp_inset_m)
        leader = walk(start, cleared, g.stance_width_m)
        follower = leader.transformed(
            pose, formation.position_offset_m, offset_turns=g.pivot == "pair"
        )
        if leader.turns:
            _check_limits({"leader": leader, "follower": follower}, g)
        return leader, follower
    follower_start = pose.to_local(start + formation.position_offset_m)
    try:
        width, (leader_steps, follower_steps) = goal_walks(g, start, follower_start, pose)
    except ControlError as exc:
        raise ControlError(f"gait.goal: {exc}") from exc
    return walk(start, leader_steps, width), walk(follower_start, follower_steps, width)


def _check_limits(walks: dict[str, GaitPlan], gait: schema.GaitSettings) -> None:
    """A turning walk given as footsteps must keep NAO's step limits, both robots'
    (`stance_limits`)."""
    limits = stance_limits(gait)
    problems = [f"{role}'s {p}" for role, w in walks.items() for p in walk_problems(w, limits)]
    if problems:
        raise ControlError(
            "gait.footsteps_m: the turning walk breaks NAO's step limits: " + "; ".join(problems)
        )


def _window(value: tuple[float, float] | None) -> Window | None:
    return None if value is None else Window(*value)


def link_config(link: schema.LinkSettings) -> ImpairmentConfig:
    """[network.<link>] as the impairment layer's config (ImpairmentError when inconsistent)."""
    loss = (
        Loss(rate=link.loss, p_good_to_bad=link.burst_enter, p_bad_to_good=link.burst_leave)
        if link.burst_enter > 0
        else Loss(rate=link.loss)
    )
    return ImpairmentConfig(
        delay_s=link.delay_s,
        jitter=Jitter(JitterKind(link.jitter), link.jitter_s, link.jitter_shape),
        loss=loss,
        duplicate=link.duplicate,
        reorder=link.reorder,
        reorder_delay_s=link.reorder_delay_s,
        partition=_window(link.partition_s),
        pause=_window(link.pause_s),
        seed=link.seed,
    )


def _links(network: schema.NetworkSettings, problems: list[str]) -> dict[str, ImpairmentConfig]:
    links = {}
    for name in LINKS:
        link = getattr(network, name)
        if link is None:
            continue
        try:
            links[name] = link_config(link)
        except (ImpairmentError, ValueError) as exc:
            problems.append(f"network.{name}: {exc}")
    return links


def _check_safety(safety: schema.SafetySettings, problems: list[str]) -> None:
    """The wall waits nest, so that a robot waiting for its peer is never taken for a silent
    one by the world, nor the world for gone."""
    waits = (safety.peer_wait_s, safety.command_timeout_s, safety.sensor_timeout_s)
    if not waits[0] < waits[1] < waits[2]:
        problems.append(
            "safety: peer_wait_s < command_timeout_s < sensor_timeout_s must hold "
            f"(got {waits[0]} s, {waits[1]} s, {waits[2]} s)"
        )


def _check_pivot(
    settings: schema.ScenarioFile, footsteps: list[Footstep], problems: list[str]
) -> None:
    """A carried stretcher turns with the pair: robots that each turn about their own place
    (`pivot = "self"`) would wrench it out of their hands, their grips a formation apart."""
    g = settings.gait
    headings = [s.heading_rad for s in footsteps] + [p[2] for p in (*g.waypoints, g.goal) if p]
    if settings.task.carry and g.pivot == "self" and any(h != 0 for h in headings):
        problems.append(
            'gait.pivot: "self" turns each robot about its own place, and the stretcher carried '
            'between them cannot turn so: carry it with pivot = "pair" (or task.carry = false)'
        )


def _check_approach(settings: schema.ScenarioFile, problems: list[str]) -> None:
    """An approach looks with the camera and fits its distances' range."""
    a = settings.approach
    if not a.enabled:
        return
    if settings.world.camera_hz <= 0:
        problems.append("approach.enabled: the robots look with their cameras: set world.camera_hz")
    if a.distance_m[0] > a.distance_m[1]:
        problems.append(f"approach.distance_m: {list(a.distance_m)} is not [min, max]")


def build_scenario(settings: schema.ScenarioFile, source: str) -> Scenario:
    """The domain objects of validated settings (ScenarioError for what only they can tell)."""
    problems: list[str] = []
    footsteps = _footsteps(settings.gait, problems)
    links = _links(settings.network, problems)
    _check_safety(settings.safety, problems)
    _check_approach(settings, problems)
    _check_pivot(settings, footsteps, problems)
    problems += settings_problems(settings)
    if problems:
        raise ScenarioError(source, problems)
    m, c, f, g = settings.model, settings.controller, settings.formation, settings.gait
    try:
        model = CartTableModel(m.ts_s, m.com_height_m, m.gravity_mps2)
        controller = ControllerConfig(
            c.preview_s, PreviewWeights(c.qe, c.qx, c.r), LoopMode(c.loop), c.deviation_filter_s
        )
        try:
            controller.preview_steps(m.ts_s)
        except ControlError as exc:
            raise ControlError(f"controller.preview_s: {exc} (model.ts_s)") from exc
        pose = Pose2(f.follower_pose[0], f.follower_pose[1], math.radians(f.follower_pose[2]))
        dx, dy = f.offset_m if f.offset_m is not None else (pose.x_m, pose.y_m)
        formation = FormationMatrix(dx, dy, f.velocity_offset_mps, f.acceleration_offset_mps2)
        timing = gait_timing(g)
        gait, follower_gait = _walks(settings, footsteps, pose, formation, timing)
    except ControlError as exc:
        raise ScenarioError(source, [str(exc)]) from exc
    scenario = Scenario(
        name=settings.scenario.name or Path(source).stem,
        description=settings.scenario.description,
        source=source,
        settings=settings,
        model=model,
        controller=controller,
        follower_pose=pose,
        formation=formation,
        leader_gait=gait,
        follower_gait=follower_gait,
        links=links,
    )
    problems = plan_problems(scenario)
    if problems:
        raise ScenarioError(source, problems)
    return scenario


def parse_scenario(data: dict[str, Any], source: str) -> Scenario:
    """Validate a parsed TOML document (no `extends`); raise ScenarioError listing every
    problem."""
    problems: list[str] = []
    settings = decode_table(data, schema.ScenarioFile, "", problems)
    if settings is None:
        raise ScenarioError(source, problems)
    return build_scenario(settings, source)


def _merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """`override` on top of `base`: tables merge field by field, anything else replaces."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _read(path: Path) -> dict[str, Any]:
    try:
        with open(path, "rb") as handle:
            return tomllib.load(handle)
    except OSError as exc:
        raise ScenarioError(str(path), [f"cannot read the file: {exc.strerror}"]) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), [f"not valid TOML: {exc}"]) from exc
    except UnicodeDecodeError as exc:
        raise ScenarioError(str(path), [f"not a TOML text (not UTF-8: {exc.reason})"]) from exc


def read_document(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """A scenario file's TOML with what it `extends` merged beneath it (paths relative to the
    file that names them)."""
    resolved = path.resolve()
    if resolved in seen:
        chain = " → ".join(str(p) for p in (*seen, resolved))
        raise ScenarioError(str(path), [f"scenario.extends: a cycle ({chain})"])
    data = _read(path)
    meta = data.get("scenario")
    parent = meta.get("extends") if isinstance(meta, dict) else None
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ScenarioError(str(path), [f"scenario.extends: expected a file name, got {parent!r}"])
    base_path = path.parent / parent
    if not base_path.is_file():
        what = f"{base_path} is a directory" if base_path.is_dir() else f"no file {base_path}"
        raise ScenarioError(str(path), [f"scenario.extends: {what}"])
    base = read_document(base_path, (*seen, resolved))
    base.get("scenario", {}).pop("name", None)  # a name is the file's own
    merged = _merge(base, data)
    merged["scenario"] = {k: v for k, v in merged["scenario"].items() if k != "extends"}
    return merged


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (and the files it extends)."""
    source = Path(path)
    return parse_scenario(read_document(source), str(source))


def gait_timing(gait: schema.GaitSettings) -> GaitTiming:
    """The walk's timing from `[gait]` (`gait_timing(GaitSettings())`: the defaults)."""
    return GaitTiming(
        gait.step_s,
        gait.double_support_ratio,
        gait.initial_stand_s,
        gait.final_stand_s,
        gait.swing_height_m,
    )
