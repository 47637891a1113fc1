"""A run's merged recording read back: what makes its views — each robot in its own colour, the
true CoM and the measured ZMP where the world's own trace puts them, the support polygon, the
landed footsteps where the plan puts them, the event log at the plan's times, named and
coloured series, and the layout named after the run on sim time."""

from __future__ import annotations

import pickle
import shutil
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from common.clock import SIM_EPOCH, from_datetime
from common.robot import nao
from common.scenario import Scenario, load_scenario
from common.viz.recorder import merge_recordings
from deploy.demo import DemoError, recording_of
from deploy.inprocess import run_in_process
from simhost.physics.placement import robot_pose
from simhost.process import WorldOptions
from simhost.walk_view import sole_outlines
from tests.conftest import DEFAULT_TIMING

from .conftest import PAPER_SCENARIO

RUN = "recorded"
FLOAT32_M = 1e-6  # positions are stored as float32: ≈ 6e-8 m at 0.5 m, with margin
SEND_OFTEN_S = 0.1  # wall: the recorders' sends, far more often than the default second


class Recording:
    """Every chunk of a recording by entity path: its static components and its temporal rows
    (each with its tick)."""

    def __init__(self, path: Path) -> None:
        from rerun.chunk import RrdReader

        reader = RrdReader(path)
        self.path = path
        (self.info,) = reader.recordings()
        self.static: dict[str, dict[str, Any]] = defaultdict(dict)
        self.rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for chunk in reader.stream():
            batch = chunk.to_record_batch()
            columns = {n: batch.column(n).to_pylist() for n in batch.schema.names if ":" in n}
            if chunk.is_static:
                for name, values in columns.items():
                    self.static[chunk.entity_path][name] = values[-1]
            else:
                ticks = batch.column("tick").to_pylist()
                for i, tick in enumerate(ticks):
                    self.rows[chunk.entity_path].append(
                        {"tick": tick, **{n: v[i] for n, v in columns.items()}}
                    )
        self.blueprint: dict[str, dict[str, Any]] = defaultdict(dict)
        for blueprint in reader.blueprints():  # a run's recording has one; a bare stream none
            for chunk in reader.stream(store=blueprint):
                batch = chunk.to_record_batch()
                for name in (n for n in batch.schema.names if ":" in n):
                    self.blueprint[chunk.entity_path][name] = batch.column(name).to_pylist()[-1]

    def series(self, path: str, component: str) -> dict[int, Any]:
        return {row["tick"]: row[component] for row in self.rows[path]}


def rgb(packed: int) -> tuple[int, int, int]:
    """A stored colour (0xRRGGBBAA) as (r, g, b)."""
    return (packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255


def shoelace(points: np.ndarray) -> float:
    """The area of a closed polygon (its last corner its first)."""
    x, y = points[:, 0], points[:, 1]
    return float(abs(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1])) / 2)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario(PAPER_SCENARIO)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory, scenario: Scenario) -> tuple[Recording, Any]:
    """The paper's run in the LIPM world, every process recording, merged as the demo does;
    each process sends what it buffered every 0.1 s (many sends: none may lose or repeat a
    tick)."""
    directory = tmp_path_factory.mktemp("recording")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr("common.viz.recorder.SEND_EVERY_S", SEND_OFTEN_S)
        patch.setattr("simhost.recording.SEND_EVERY_S", SEND_OFTEN_S)
        result = run_in_process(
            scenario,
            run=RUN,
            world=WorldOptions("lipm"),
            metrics_out=directory / "world.json",
            recording_dir=directory,
        )
    assert result.status == {"follower": 0, "leader": 0}
    merged = merge_recordings(
        [directory / f"{p}.rrd" for p in ("simhost", "leader", "follower")], directory / "run.rrd"
    )
    return Recording(merged), np.load(directory / "world.trace.npz")


def test_view_finds_a_run_s_recording_and_merges_it_when_needed(
    run: tuple[Recording, Any], tmp_path: Path
) -> None:
    """`tandem view` takes an .rrd, a run's directory or a run id; a run whose files were
    never merged is merged (the same recording); anything else is refused, naming it."""
    recording, _ = run
    merged = Path(recording.path)
    directory = merged.parent
    assert recording_of(str(merged), tmp_path) == merged
    assert recording_of(str(directory), tmp_path) == merged
    assert recording_of(directory.name, directory.parent) == merged
    parts = tmp_path / "unmerged"
    parts.mkdir()
    for name in ("simhost", "leader", "follower"):
        shutil.copy(directory / f"{name}.rrd", parts)
    again = recording_of(str(parts), tmp_path)
    assert again == parts / "run.rrd" and Recording(again).info.recording_id == RUN
    with pytest.raises(DemoError, match="no run nowhere"):
        recording_of("nowhere", tmp_path)


def test_the_recording_and_its_layout_are_named_after_the_run(run: tuple[Recording, Any]) -> None:
    """Application tandem, recording id and name the run id; the layout's root container is
    named after the run; the time panel runs on sim_time."""
    recording, _ = run
    assert recording.info.application_id == "tandem" and recording.info.recording_id == RUN
    assert recording.static["/__properties"]["RecordingInfo:name"] == [RUN]
    names = [parts.get("ContainerBlueprint:display_name") for parts in recording.blueprint.values()]
    assert [f"tandem {RUN}"] in names
    panel = recording.blueprint["/time_panel"]
    assert panel["TimePanelBlueprint:timeline"] == ["sim_time"]


def test_every_plot_of_the_layout_draws_recorded_series(run: tuple[Recording, Any]) -> None:
    """Each plot of each tab (the LIPM run's: no stretcher) draws series the recording has,
    with its unit in its title; at most four plots a tab; the layout's tabs are the ones
    sent (by name)."""
    from common.viz.blueprint import plot_tabs

    recording, _ = run
    tabs = plot_tabs(physical=False)
    for name, plots in tabs:
        assert 1 <= len(plots) <= 4, name
        for title, contents in plots:
            assert "(" in title and ")" in title, title  # the unit
            for entity in contents:
                prefix = entity.removesuffix("/**")
                assert any(p == prefix or p.startswith(prefix + "/") for p in recording.rows), (
                    title,
                    entity,
                )
    names = {
        parts.get("ContainerBlueprint:display_name", [None])[0]
        for parts in (recording.blueprint.values())
    }
    assert {name for name, _ in tabs} <= names


def test_each_robot_is_drawn_solid_in_its_own_colour(run: tuple[Recording, Any]) -> None:
    """Every shape of the leader's links is blue (the paper's Fig. 10), every one of the
    follower's grey; all solid (not wireframes); the stretcher drawn too."""
    recording, _ = run
    shapes = {p: parts for p, parts in recording.static.items() if p.endswith("/shape")}
    for role in ("leader", "follower"):
        mine = [parts for p, parts in shapes.items() if p.startswith(f"/world/bodies/{role}_")]
        assert len(mine) >= 20, role
        for parts in mine:
            kind = next(k.split(":")[0] for k in parts if k.endswith(":colors"))
            r, g, b = rgb(parts[f"{kind}:colors"][0])
            assert parts[f"{kind}:fill_mode"] == [3], (role, kind)  # FillMode.Solid
            if role == "leader":
                assert b > 1.5 * r and b > g, (r, g, b)
            else:
                assert max(r, g, b) - min(r, g, b) < 12 and r > 100, (r, g, b)
    assert any(p.startswith("/world/bodies/stretcher/") for p in shapes)


def test_com_and_measured_zmp_are_where_the_world_and_the_robots_put_them(
    run: tuple[Recording, Any], scenario: Scenario
) -> None:
    """Per tick, each robot's CoM point is its true CoM in the world's trace (x, y) at the
    body's CoM height, and its measured ZMP point is its reported ZMP turned into the world
    frame, at the tick the measurement belongs to (the last of a tick's, when two states
    carry the same measurement: the first FSR sample lags)."""
    recording, trace = run
    for role, pose in (("leader", None), ("follower", scenario.follower_pose)):
        com = recording.series(f"/world/{role}/com", "Points3D:positions")
        truth = trace[f"{role}_com_world"]
        assert len(com) == len(truth)
        got = np.array([com[k][0] for k in range(len(truth))])
        np.testing.assert_allclose(got[:, :2], truth, atol=FLOAT32_M)
        assert np.all(np.abs(got[:, 2] - scenario.model.com_height_m) < 0.02)
        zmp = recording.series(f"/world/{role}/zmp/measured", "Points3D:positions")
        measured = trace[f"{role}_zmp_measured"]
        world = measured if pose is None else pose.to_world(measured)
        expected = dict(zip(trace[f"{role}_zmp_tick"].tolist(), world, strict=True))  # the last
        got = np.array([zmp[t][0][:2] for t in expected])
        np.testing.assert_allclose(got, np.array(list(expected.values())), atol=FLOAT32_M)


def test_the_pair_s_errors_are_every_tick_s_from_the_bodies_truth(
    run: tuple[Recording, Any], scenario: Scenario
) -> None:
    """The pair's displacement and velocity errors (Eqs. 19–20) have one row per tick of the
    run, each that tick's from the world's trace of both true CoMs: follower − leader − Δ, and
    its central difference less Δv — whatever ticks the sends fell between (mm, mm/s)."""
    recording, trace = run
    diff = trace["follower_com_world"] - trace["leader_com_world"]
    _, _, dv, _ = scenario.formation.delta
    expected = {
        "displacement_error": 1e3 * (diff - scenario.formation.position_offset_m),
        "velocity_error": 1e3 * (np.gradient(diff, scenario.model.ts_s, axis=0) - [dv, 0.0]),
    }
    for name, values in expected.items():
        for j, axis in enumerate("xy"):
            rows = [
                (row["tick"], row["Scalars:scalars"][0])
                for row in recording.rows[f"/pair/{name}/{axis}"]
            ]
            assert [tick for tick, _ in rows] == list(range(len(values))), name
            got = np.array([v for _, v in rows])
            np.testing.assert_allclose(got, values[:, j], atol=1e-6 * np.abs(values).max() + 1e-4)


def test_the_support_polygon_is_one_sole_in_single_support(
    run: tuple[Recording, Any],
) -> None:
    """Each robot's support polygon is closed; in single support its area is one sole's
    (NAO's sole outline, nao.SOLE_X × SOLE_Y_LEFT), in double support more than two soles'."""
    recording, trace = run
    sole = (nao.SOLE_X[1] - nao.SOLE_X[0]) * (nao.SOLE_Y_LEFT[1] - nao.SOLE_Y_LEFT[0])
    for role in ("leader", "follower"):
        hulls = recording.series(f"/world/{role}/support", "LineStrips3D:strips")
        support = dict(zip(trace[f"{role}_tick"], trace[f"{role}_support"], strict=True))
        singles = doubles = 0
        for tick, strips in hulls.items():
            (strip,) = strips
            points = np.array(strip)
            assert np.allclose(points[0], points[-1])
            if support[tick] in ("left", "right"):
                assert shoelace(points) == pytest.approx(sole, abs=1e-7)
                singles += 1
            else:
                assert shoelace(points) > 2 * sole
                doubles += 1
        assert singles > 300 and doubles > 300, (singles, doubles)


def test_landed_footsteps_are_where_the_plan_puts_them(
    run: tuple[Recording, Any], scenario: Scenario
) -> None:
    """Each robot lands every step of its walk (the paper's six and the closing one), and the
    outlines left at the end lie within 2 mm of the planned soles' (the kinematic world's
    feet go where they are sent)."""
    recording, _ = run
    for role in ("leader", "follower"):
        landed = recording.series(f"/world/{role}/footsteps/landed", "LineStrips3D:strips")
        last = landed[max(landed)]
        planned = recording.static[f"/world/{role}/footsteps/planned"]["LineStrips3D:strips"]
        steps = sole_outlines(scenario.gait_of(role), robot_pose(scenario, role))  # landings
        assert len(last) == len(steps) == 7
        for strip, plan in zip(last, planned[2:], strict=True):
            got, want = np.array(strip)[:4, :2], np.array(plan)[:4, :2]
            assert np.abs(got - want).max() < 0.002


def test_the_event_log_has_the_plan_and_each_action_at_its_time(
    run: tuple[Recording, Any], scenario: Scenario
) -> None:
    """Each robot's event log says the plan was agreed (with its actions in order), and
    every action at the tick the plan schedules it (within one tick), and how the run ended."""
    recording, _ = run
    epoch = from_datetime(SIM_EPOCH)
    actions = scenario.task_actions(epoch)
    ts_ns = scenario.model.ts_s * 1e9
    for role in ("leader", "follower"):
        lines = [(row["tick"], row["TextLog:text"][0]) for row in recording.rows[f"/events/{role}"]]
        texts = [text for _, text in lines]
        agreed = next(text for text in texts if "agreed" in text)
        assert " → ".join(a.command for a in actions) in agreed
        begun = [(tick, text) for tick, text in lines if text.endswith("begins")]
        assert len(begun) == len(actions)
        for (tick, text), action in zip(begun, actions, strict=True):
            assert text == f"{role}: {action.command} begins"
            assert abs(tick - (from_datetime(action.execute_at) - epoch) / ts_ns) <= 1
        assert "finished the task" in texts[-1]


def test_series_are_named_coloured_and_in_millimetres(
    run: tuple[Recording, Any], scenario: Scenario
) -> None:
    """The ZMP plots' series carry their legend names, measured in its robot's colour and the
    reference in another; their values are millimetres: the leader's reference x at the end
    is the middle of its last two footsteps (from the plan)."""
    recording, _ = run
    measured = recording.static["/leader/zmp/x/measured"]
    reference = recording.static["/leader/zmp/x/reference"]
    assert measured["SeriesLines:names"] == ["measured x"]
    assert reference["SeriesLines:names"] == ["reference x"]
    assert measured["SeriesLines:colors"] != reference["SeriesLines:colors"]
    r, _, b = rgb(measured["SeriesLines:colors"][0])
    assert b > 1.5 * r
    values = recording.series("/leader/zmp/x/reference", "Scalars:scalars")
    gait = scenario.leader_gait
    final = np.mean([gait.final_feet_zmp[f] for f in gait.final_feet_zmp], axis=0)
    assert values[max(values)][0] == pytest.approx(1e3 * final[0], abs=1e-3)
    for path in ("/pair/displacement_error/x", "/network/leader_to_follower/latency_ms"):
        assert recording.static[path]["SeriesLines:names"], path
        assert recording.rows[path], path


@pytest.fixture(scope="module")
def physics_run(tmp_path_factory: pytest.TempPathFactory, scenario: Scenario) -> Recording:
    """The paper's run in MuJoCo, every process recording, merged."""
    directory = tmp_path_factory.mktemp("physics")
    result = run_in_process(
        scenario, run=RUN, world=WorldOptions("mujoco"), recording_dir=directory
    )
    assert result.status == {"follower": 0, "leader": 0}
    return Recording(
        merge_recordings(
            [directory / f"{p}.rrd" for p in ("simhost", "leader", "follower")],
            directory / "run.rrd",
        )
    )


@pytest.mark.slow
def test_in_physics_the_support_is_the_soles_on_the_floor_and_the_world_logs_its_events(
    physics_run: Recording, scenario: Scenario
) -> None:
    """In MuJoCo each robot's support polygon is the hull of the soles touching the floor:
    in single support one sole's outline (nao.SOLE_X × SOLE_Y_LEFT, within 5 % for a sole
    rolled on its edge); the stretcher's tilt and internal force are plotted, the tilt within
    5°; the world's event log has the grasp and the release at the plan's ticks."""
    recording = physics_run
    sole = (nao.SOLE_X[1] - nao.SOLE_X[0]) * (nao.SOLE_Y_LEFT[1] - nao.SOLE_Y_LEFT[0])
    for role in ("leader", "follower"):
        areas = [
            shoelace(np.array(strips[0]))
            for strips in recording.series(f"/world/{role}/support", "LineStrips3D:strips").values()
        ]
        single = [a for a in areas if a < 1.5 * sole]
        assert len(single) > 300
        assert np.median(single) == pytest.approx(sole, rel=0.01)
        assert min(single) > 0.95 * sole and max(single) < 1.05 * sole
    tilt = recording.series("/stretcher/tilt_deg", "Scalars:scalars")
    assert len(tilt) > 1700 and max(v[0] for v in tilt.values()) < 5.0
    assert recording.rows["/stretcher/internal_force_n"]
    from simhost.world import Timeline

    grip = Timeline.of(scenario).grip_ticks
    assert grip is not None
    grasp, release = grip
    lines = {row["TextLog:text"][0]: row["tick"] for row in recording.rows["/events/simhost"]}
    assert lines[f"simhost: tick {grasp}: stretcher grasped"] == grasp
    assert lines[f"simhost: tick {release}: stretcher released"] == release


def test_planned_footsteps_are_drawn_with_their_headings() -> None:
    """A walk with turned steps, by a robot turned half round: each landing's outline is its
    sole turned by the step's heading and the robot's (its long edge along both), closed, and
    each foot's last one round the ankle where the walk leaves it."""
    import math

    from common.control.formation import Pose2
    from common.control.gait import Foot, Footstep, GaitPlan
    from common.control.support import margin_inside

    steps = [Footstep(Foot.LEFT, 0.08, 0.05, 0.3), Footstep(Foot.RIGHT, 0.14, -0.02, 0.6)]
    gait = GaitPlan(np.zeros(2), steps, DEFAULT_TIMING, stance_width_m=0.1, zmp_inset_m=0.01)
    pose = Pose2(1.0, 0.2, math.pi)
    outlines = sole_outlines(gait, pose)
    headings = [step.heading_rad for step in gait.footsteps]
    assert headings == [0.3, 0.6, 0.6]  # the closing step keeps the last heading
    for outline, heading in zip(outlines, headings, strict=True):
        edge = outline[1] - outline[0]  # the sole's long edge, along the foot's x
        turn = math.atan2(edge[1], edge[0]) - (heading + pose.theta_rad)
        assert math.remainder(turn, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        assert np.allclose(outline[0], outline[-1])
    end = gait.feet_at(gait.duration_s)  # each foot's last outline is round its last ankle
    last = {step.foot: o for step, o in zip(gait.footsteps, outlines, strict=True)}
    for foot in Foot:
        assert margin_inside(last[foot][:4], pose.to_world(end[foot][:2])) > 0.01


class _CapturedRelay:
    """A live relay that keeps each batch as the child process would get it (pickled)."""

    url, sent, dropped = "rerun+http://127.0.0.1:9/proxy", 0, 0

    def __init__(self) -> None:
        self.batches: list[Any] = []

    def put(self, batch: Any) -> None:
        self.batches.append(pickle.loads(pickle.dumps(batch)))

    def close(self) -> None:
        pass


def test_camera_frames_reach_the_live_viewer_as_they_reach_the_file(tmp_path: Path) -> None:
    """A camera frame and its detections, logged at tick 7 by a process with a live viewer:
    the samples its relay passes on (pickled, as through the relay's queue), streamed as the
    relay's child streams them, record the same JPEG bytes, boxes and points at the same tick
    as the process's own file."""
    import rerun as rr

    from common.perception.detection import Detection
    from common.viz.camera import log_camera_frame
    from common.viz.columns import send_samples
    from common.viz.recorder import RunRecorder

    recorder = RunRecorder("cam", "simhost", "save", tmp_path, 0.01)
    relay = _CapturedRelay()
    recorder.relay = relay  # type: ignore[assignment]
    image = np.zeros((24, 32, 3), dtype=np.uint8)
    image[4:12, 8:20] = (200, 40, 40)
    seen = [Detection(0, "handle", (8.0, 4.0, 20.0, 12.0), 0.9)]
    log_camera_frame(recorder, 7, "camera/leader", image, seen, target_px=[(14.0, 8.0)])
    recorder.close()
    recorder.stream.disconnect()  # the file's footer written
    live = rr.RecordingStream("tandem", recording_id="cam")
    live.save(str(tmp_path / "live.rrd"))
    for batch in relay.batches:
        if isinstance(batch, list):
            send_samples(live, batch, 0.01)
    live.disconnect()
    saved, streamed = Recording(tmp_path / "simhost.rrd"), Recording(tmp_path / "live.rrd")
    for entity in ("/camera/leader", "/camera/leader/detections", "/camera/leader/points"):
        (row,) = saved.rows[entity]
        assert row["tick"] == 7
        assert streamed.rows[entity] == [row], entity
    (frame,) = saved.rows["/camera/leader"]
    blob = next(v for n, v in frame.items() if n.endswith(":blob"))
    assert bytes(blob[0])[:2] == b"\xff\xd8"  # a JPEG file
