"""Every scenario field acts in every world with one meaning, or the world refuses it by name:
the MuJoCo world, the kinematic LIPM world and the offline cart-table run (docs/scenarios.md
says what each field does in each)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import msgspec
import numpy as np
import pytest

from common.control.formation import Pose2
from common.control.gains import ControllerKind
from common.control.lipm import STANDARD_GRAVITY_MPS2, CartTableModel
from common.control.preview import LoopMode
from common.errors import ScenarioError
from common.plant import LipmPlant
from common.protocol.messages import Sensors
from common.robot.nao import Side, fsr_positions
from common.scenario import Scenario, load_scenario
from common.scenario.schema import BodySettings, Push, WorldSettings
from deploy.offline import run_offline, unplayed
from simhost.lipm_world import LipmWorld
from simhost.process import world_refusals
from simhost.world import Timeline, WorldRefusalError

ROOT = Path(__file__).resolve().parent.parent
FLAT = ROOT / "scenarios" / "suite" / "flat.toml"
HEADER = {"sender": "simhost", "seq": 0, "sent_ns": 0}


@pytest.fixture
def flat() -> Scenario:
    return load_scenario(FLAT)


def _world(scenario: Scenario, **fields: object) -> Scenario:
    return scenario.with_settings(world=msgspec.structs.replace(scenario.world, **fields))


def _bodies(scenario: Scenario, **bodies: BodySettings) -> Scenario:
    return _world(scenario, **bodies)


def _soles_zmp(sensors: Sensors, feet: dict[Side, np.ndarray]) -> np.ndarray:
    """The soles' centre of pressure over all eight FSRs (own frame)."""
    total, moment = 0.0, np.zeros(2)
    for side, forces in ((Side.LEFT, sensors.fsr_left), (Side.RIGHT, sensors.fsr_right)):
        f = np.asarray(forces)
        total += f.sum()
        moment += f @ (np.asarray(fsr_positions(side)) + feet[side][:2])
    return moment / total


# --- the MuJoCo world ----------------------------------------------------------------------


def test_mujoco_bodies_stand_with_the_scenarios_true_com_height(flat: Scenario) -> None:
    """`[world.leader] com_height_m` 2 cm above the model's: the leader's body, standing in the
    same pose, has its whole-body CoM 20 mm higher (±1 mm: it settles 0.5 s under the moved
    weight) and the same mass; the follower's is where it was (0.1 mm)."""
    from simhost.physics.world import MujocoWorld

    raised = _bodies(flat, leader=BodySettings(com_height_m=flat.model.com_height_m + 0.02))
    heights, masses = [], []
    for scenario in (flat, raised):
        world = MujocoWorld(scenario, grasp=False)
        m, d = world.model, world.data
        heights.append({r: d.subtree_com[b.torso][2] for r, b in world.bodies.items()})
        masses.append(m.body_subtreemass[world.bodies["leader"].torso])
    assert heights[1]["leader"] - heights[0]["leader"] == pytest.approx(0.02, abs=1e-3)
    assert heights[1]["follower"] == pytest.approx(heights[0]["follower"], abs=1e-4)
    assert masses[1] == pytest.approx(masses[0], rel=1e-12)


def test_mujoco_stretcher_has_the_scenarios_mass_and_length(flat: Scenario) -> None:
    """`[world] stretcher_mass_kg = 1.0, stretcher_length_m = 1.2`: MuJoCo's stretcher (poles,
    bed, handles) weighs 1.0 kg (1e-9) and its poles run 1.2 m end to end (1e-9), the handles
    still at the hands."""
    from simhost.physics.world import MujocoWorld

    world = MujocoWorld(_world(flat, stretcher_mass_kg=1.0, stretcher_length_m=1.2))
    m = world.model
    assert m.body_subtreemass[world.stretcher] == pytest.approx(1.0, abs=1e-9)
    pole = m.geom("stretcher_pole_0")
    assert 2 * m.geom_size[pole.id][1] == pytest.approx(1.2, abs=1e-9)
    assert world.spec.stretcher is not None and world.spec.stretcher.length_m == 1.2


def test_mujoco_refuses_a_stretcher_shorter_than_the_hands_span(flat: Scenario) -> None:
    """A 0.5 m stretcher cannot reach hands ≈ 0.64 m apart: refused, the field named, before
    any world is built (world_refusals) and by the world itself."""
    from simhost.physics.world import MujocoWorld

    short = _world(flat, stretcher_length_m=0.5)
    (problem,) = world_refusals(short, "mujoco")
    assert problem.startswith("world.stretcher_length_m: 0.5 m is shorter than the 0.6")
    with pytest.raises(WorldRefusalError, match=r"world\.stretcher_length_m"):
        MujocoWorld(short)
    assert world_refusals(flat, "mujoco") == []


def test_mujoco_fsr_noise_moves_each_soles_centre_of_pressure(flat: Scenario) -> None:
    """`zmp_noise_std_m = 1 mm`: read again and again in one state, each sole's FSR centre of
    pressure scatters with a standard deviation of 1 mm per axis (±10 %, 800 reads) about its
    noiseless place; the two robots' draws are independent (|correlation| < 0.15)."""
    from simhost.physics.world import MujocoWorld

    world = MujocoWorld(_world(flat, zmp_noise_std_m=0.001, seed=3), grasp=False)
    cops: dict[str, list[np.ndarray]] = {"leader": [], "follower": []}
    for _ in range(800):
        for role in cops:
            sensors = world.sensors(role, 0, HEADER, 0)  # type: ignore[arg-type]
            forces = np.asarray(sensors.fsr_left)
            cops[role].append(forces @ np.asarray(fsr_positions(Side.LEFT)) / forces.sum())
    for role, samples in cops.items():
        spread = np.std(np.array(samples), axis=0)
        np.testing.assert_allclose(spread, [0.001, 0.001], rtol=0.1, err_msg=role)
    a, b = (np.array(cops[r])[:, 0] for r in ("leader", "follower"))
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.15


def test_mujoco_push_time_counts_from_the_walks_start(flat: Scenario) -> None:
    """A push at `time_s = 0.5` acts in the tick 0.5 s after the walk action (lead, settle,
    grasp and lift: 5.1 s into the run), as offline counts it from the walk's start, and in
    no other tick."""
    from simhost.physics.world import MujocoWorld

    pushed = _bodies(flat, leader=BodySettings(pushes=[Push(time_s=0.5, impulse_ns=(0.0, 1.0))]))
    world = MujocoWorld(pushed, grasp=False)
    timeline = Timeline.of(pushed)
    assert timeline.walk_start_s == pytest.approx(5.1)
    due = []
    for k in range(round(8.0 / world.ts_s)):
        if world._push_forces(k):
            due.append(k)
            world.data.xfrc_applied[:] = 0.0
    assert due == [round((timeline.walk_start_s + 0.5) / world.ts_s)]


# --- the kinematic LIPM world ----------------------------------------------------------------


def test_lipm_fsr_noise_is_each_soles_as_in_mujoco(flat: Scenario) -> None:
    """Each sole's centre of pressure read off by N(0, σ) per axis: standing on both feet with
    loads w and 1 − w the soles' ZMP scatters by σ·√(w² + (1 − w)²) (≈ σ/√2 here; ±6 %, 2000
    reads), not by σ; its mean stays the noiseless ZMP (0.1 mm)."""
    sigma = 0.002
    clean, noisy = LipmWorld(flat), LipmWorld(_world(flat, zmp_noise_std_m=sigma, seed=5))
    body = clean.bodies["leader"]
    reference = clean.sensors("leader", 0, HEADER, 0)  # type: ignore[arg-type]
    loads = np.array([sum(reference.fsr_left), sum(reference.fsr_right)])
    w = loads / loads.sum()
    expected = sigma * math.hypot(*w)
    zmps = np.array(
        [
            _soles_zmp(noisy.sensors("leader", 0, HEADER, 0), body.feet)  # type: ignore[arg-type]
            for _ in range(2000)
        ]
    )
    np.testing.assert_allclose(np.std(zmps, axis=0), [expected, expected], rtol=0.06)
    np.testing.assert_allclose(zmps.mean(axis=0), _soles_zmp(reference, body.feet), atol=1e-4)
    assert expected < 0.8 * sigma  # the two soles share the load: the test tells them apart


def test_lipm_checks_the_floors_friction(flat: Scenario) -> None:
    """Standing still on a floor rising 2°, the soles need friction tan 2° (1e-9): the world
    reports it, and on a floor of friction 0.03 < tan 2° the first tick the soles slip."""
    sloped = _world(flat, floor_slope_deg=(2.0, 0.0))
    for friction, slipped in ((1.0, None), (0.03, 1)):
        world = LipmWorld(_world(sloped, friction=friction))
        for k in range(5):
            for role in world.bodies:
                world.hold(role)
            world.snapshot(k)
        report = world.report()["leader"]
        assert report["friction_needed_max"] == pytest.approx(math.tan(math.radians(2)), abs=1e-9)
        assert report["slipped_at_tick"] == slipped


def test_lipm_world_has_standard_gravity_whatever_the_model_says(flat: Scenario) -> None:
    """`[model] gravity_mps2` is the controllers' belief: the LIPM world's bodies fall under
    standard gravity (their weight on the FSRs: m·g₀, 1e-9)."""
    believed = flat.with_settings(
        model=msgspec.structs.replace(flat.settings.model, gravity_mps2=9.5)
    )
    world = LipmWorld(believed)
    sensors = world.sensors("leader", 0, HEADER, 0)  # type: ignore[arg-type]
    weight = sum(sensors.fsr_left) + sum(sensors.fsr_right)
    assert weight == pytest.approx(flat.leader_body.mass_kg * STANDARD_GRAVITY_MPS2, rel=1e-9)


def test_lipm_refuses_pushes_by_name(flat: Scenario) -> None:
    pushed = _bodies(flat, follower=BodySettings(pushes=[Push(time_s=1.0, impulse_ns=(1, 0))]))
    (problem,) = world_refusals(pushed, "lipm")
    assert problem.startswith("world.follower.pushes: the LIPM world is kinematic")
    with pytest.raises(WorldRefusalError, match=r"world\.follower\.pushes"):
        LipmWorld(pushed)


# --- offline ----------------------------------------------------------------------------------


def test_offline_plant_has_standard_gravity_whatever_the_model_says() -> None:
    """The cart-table plant's ZMP p = x − (z/g₀)·ẍ with g₀ standard, not the model's 9.5."""
    model = CartTableModel(0.01, 0.26, 9.5)
    state = np.array([[0.01, 0.02], [0.0, 0.0], [1.0, -0.5]])
    plant = LipmPlant(model, Pose2(0.0, 0.0, 0.0), BodySettings(), WorldSettings(), state)
    expected = state[0] - 0.26 / STANDARD_GRAVITY_MPS2 * state[2]
    np.testing.assert_allclose(plant.true_zmp(), expected, atol=1e-15)


def test_offline_noise_is_each_robots_own(flat: Scenario) -> None:
    """Open loop (the measurement does not steer the plants), the noise each robot's FSRs add is
    its own stream: the leader's and the follower's are uncorrelated (|ρ| < 0.1 over the
    walk), not the same draws."""
    noisy = _world(flat, zmp_noise_std_m=0.001, seed=2)
    clean_run = run_offline(flat, ControllerKind.IMPROVED, LoopMode.OPEN)
    noisy_run = run_offline(noisy, ControllerKind.IMPROVED, LoopMode.OPEN)
    noise = {
        role: getattr(noisy_run, role).measured_zmp_m - getattr(clean_run, role).measured_zmp_m
        for role in ("leader", "follower")
    }
    assert np.std(noise["leader"][:, 0]) == pytest.approx(0.001, rel=0.1)
    assert abs(np.corrcoef(noise["leader"][:, 0], noise["follower"][:, 0])[0, 1]) < 0.1


def test_offline_stands_until_the_walk_and_plays_a_push_before_it(flat: Scenario) -> None:
    """Offline the robots stand from the task's start to the walk, as in the worlds (5.1 s
    here): a push 4 s before the walk (in the worlds: during the grasp) acts — the recorded run
    is not the same, though 4 s of control all but undo it by the walk (≈ 1e-11 m) — and a
    push before the task's start, which no world could play, is refused by name."""
    base = run_offline(flat, ControllerKind.IMPROVED)
    pushes = [Push(time_s=-4.0, impulse_ns=(0.0, 0.5))]
    run = run_offline(_bodies(flat, leader=BodySettings(pushes=pushes)), ControllerKind.IMPROVED)
    assert np.abs(run.leader.com_state[:, 0] - base.leader.com_state[:, 0]).max() > 0.0
    early = [Push(time_s=-6.0, impulse_ns=(0.0, 0.5))]
    with pytest.raises(ScenarioError, match=r"world\.leader\.pushes\[0\]\.time_s: the run spans"):
        _bodies(flat, leader=BodySettings(pushes=early))


def test_the_pre_roll_is_the_tasks_stand_not_a_field_of_its_own(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(f'[scenario]\nextends = "{FLAT}"\n[world]\npreroll_s = 3.0\n')
    with pytest.raises(ScenarioError, match=r"world\.preroll_s: unknown field"):
        load_scenario(path)


def test_offline_names_what_it_does_not_play(tmp_path: Path) -> None:
    """A 1 kg stretcher and a friction of 0.6 mean nothing to cart-table plants: `tandem
    offline` says so on stderr and in its JSON, and still runs (exit 0)."""
    scenario = ROOT / "scenarios" / "suite" / "stretcher-1kg.toml"
    assert unplayed(load_scenario(scenario)) == ["world.stretcher_mass_kg = 1.0"]
    done = subprocess.run(
        [sys.executable, "-m", "deploy.cli", "offline", str(scenario), "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "does not play world.stretcher_mass_kg = 1.0" in done.stderr
    assert '"not_played": [\n    "world.stretcher_mass_kg = 1.0"' in done.stdout
    assert unplayed(load_scenario(FLAT)) == []
