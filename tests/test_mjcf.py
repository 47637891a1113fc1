"""The MuJoCo world generated from NAO's facts: structure, masses, limits, standing, sensing."""

from __future__ import annotations

import math

import msgspec
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from common.protocol.messages import Sensors  # noqa: E402
from common.robot import nao  # noqa: E402
from common.robot.arm import grasp_pose, lifted, mirrored  # noqa: E402
from common.robot.body import (  # noqa: E402
    centre_of_pressure,
    fsr_sites_world,
    whole_body_com,
)
from common.robot.body_estimates import load_zmp_shift  # noqa: E402
from common.robot.hand_load import hand_load_kg  # noqa: E402
from common.robot.model import BodyPose  # noqa: E402
from common.robot.nao import ARM_JOINTS, FSR_ORDER, JOINT_ORDER, Side, joint_limit  # noqa: E402
from common.scenario import Scenario  # noqa: E402
from simhost.floor import tilt_from_vertical  # noqa: E402
from simhost.physics.model import RobotPlacement, WorldSpec, world_xml  # noqa: E402
from simhost.physics.sensing import fsr_readings, fsr_shares, sole_corners  # noqa: E402
from simhost.physics.world import MujocoWorld  # noqa: E402

ROBOTS = (RobotPlacement("leader", 0.0, 0.0, 0.0), RobotPlacement("follower", 1.0, 0.0, math.pi))
HEADER = {"sender": "simhost", "seq": 0, "sent_ns": 0}


def _tick(world: MujocoWorld) -> None:
    """One tick outside the lockstep: the physics, then what it left (as the loop does)."""
    world.advance()
    world.snapshot(world.tick)


def _sense(world: MujocoWorld, role: str) -> Sensors:
    return world.sensors(role, world.tick, HEADER, 0)  # type: ignore[arg-type]


def _torso_z(world: MujocoWorld, role: str) -> np.ndarray:
    return world.data.xmat[world.bodies[role].torso].reshape(3, 3)[:, 2]


@pytest.fixture(scope="module")
def model() -> object:
    return mujoco.MjModel.from_xml_string(world_xml(WorldSpec(ROBOTS)))


def test_each_robot_has_nao_mass_joints_limits_and_sensors(model: object) -> None:
    """Mass 5.305 kg (±1 %); every joint of JOINT_ORDER with NAO's limits (1e-6 rad); four
    FSR touch sensors per sole; a gyro, an accelerometer and an orientation on the torso."""
    m = model
    for robot in ("leader", "follower"):
        mass = m.body_subtreemass[m.body(f"{robot}_torso").id]
        assert mass == pytest.approx(nao.TOTAL_MASS_KG, rel=0.01)
        for name in JOINT_ORDER:
            side = Side.LEFT if name[0] == "L" else Side.RIGHT
            limit = joint_limit(side, name[1:])
            low, high = m.jnt_range[m.joint(f"{robot}_{name}").id]
            assert (low, high) == pytest.approx((limit.low, limit.high), abs=1e-6)
            actuator = m.actuator(f"{robot}_{name}")
            assert m.joint(actuator.trnid[0]).name == f"{robot}_{name}"
            servo = nao.LEG_SERVO if name[1:] in nao.LEG_JOINTS else nao.ARM_SERVO
            assert actuator.gainprm[0] == pytest.approx(servo[0])  # kp
        for side in Side:
            for corner in FSR_ORDER:
                assert m.sensor(f"{robot}_fsr_{side.value}_{corner}").type[0] == (
                    mujoco.mjtSensor.mjSENS_TOUCH
                )
        kinds = {
            "gyro": mujoco.mjtSensor.mjSENS_GYRO,
            "accelerometer": mujoco.mjtSensor.mjSENS_ACCELEROMETER,
            "orientation": mujoco.mjtSensor.mjSENS_FRAMEQUAT,
        }
        for kind, sensor_type in kinds.items():
            assert m.sensor(f"{robot}_{kind}").type[0] == sensor_type
    assert m.body_subtreemass[m.body("stretcher").id] == pytest.approx(0.5)
    assert m.opt.timestep == 0.001


def test_both_robots_stand_on_their_soles(paper: Scenario) -> None:
    """From the standing IK pose, after 2 s of physics with the servos holding it: torso
    height within 5 mm of its start, tilt from the floor's normal < 0.03 rad, the FSRs carry
    the weight (±3 %), and the centre of pressure they measure lies inside the FSR polygon."""
    world = MujocoWorld(paper)
    start = {r: world.data.xpos[body.torso][2] for r, body in world.bodies.items()}
    for _ in range(200):
        _tick(world)
    for role, body in world.bodies.items():
        assert abs(world.data.xpos[body.torso][2] - start[role]) < 0.005
        assert tilt_from_vertical(_torso_z(world, role), np.array([0.0, 0.0, 1.0])) < 0.03
        reading = _sense(world, role)
        total = sum(reading.fsr_left) + sum(reading.fsr_right)
        weight = world.model.body_subtreemass[body.torso] * 9.81
        assert total == pytest.approx(weight, rel=0.03)
        assert body.fell_at_tick is None
    ankles = {
        side: world.data.xpos[world.model.body(f"leader_{side.value}_foot").id][:2] for side in Side
    }
    reading = _sense(world, "leader")
    cop = centre_of_pressure({Side.LEFT: reading.fsr_left, Side.RIGHT: reading.fsr_right}, ankles)
    sites = np.vstack([fsr_sites_world(side, ankles[side]) for side in Side])
    assert sites[:, 0].min() < cop[0] < sites[:, 0].max()
    assert sites[:, 1].min() < cop[1] < sites[:, 1].max()


def test_targets_beyond_the_limits_are_clamped_and_counted(paper: Scenario) -> None:
    """A target past a joint's limit reaches the servo at the limit, and is counted."""
    world = MujocoWorld(paper)
    body = world.bodies["leader"]
    targets = list(world.data.ctrl[body.actuators])
    targets[3] = 5.0  # LKneePitch far past 2.1126 rad
    world.apply("leader", targets)
    assert body.clamped == 1
    _tick(world)
    assert world.data.ctrl[body.actuators[3]] == pytest.approx(body.high[3])


def test_the_servos_move_to_a_ticks_targets_over_the_tick(paper: Scenario) -> None:
    """apply(): the servos' targets over the tick's physics steps are the way from the last
    ones to these, linearly (step i of n at (i + 1)/n, exact to 1e-12); a held tick (no
    command) keeps them where they are."""
    world = MujocoWorld(paper)
    body = world.bodies["leader"]
    before = world.data.ctrl[body.actuators].copy()
    targets = before + 0.01
    world.apply("leader", list(targets))
    np.testing.assert_array_equal(world.data.ctrl[body.actuators], before)  # not yet
    assert body.steps is not None
    n = world.substeps
    np.testing.assert_allclose(body.steps[2], before + 0.01 * 3 / n, atol=1e-12)
    _tick(world)
    np.testing.assert_allclose(world.data.ctrl[body.actuators], targets, atol=1e-12)
    world.hold("leader")
    _tick(world)
    np.testing.assert_allclose(world.data.ctrl[body.actuators], targets, atol=1e-12)


def test_the_robots_whole_body_com_matches_mujocos(model: object, rng: np.random.Generator) -> None:
    """whole_body_com (robot side: link table + FK) against MuJoCo's subtree CoM of the same
    model, at random joint angles within the limits: equal to 1e-9 m. This checks the legs'
    and arms' forward kinematics against MuJoCo's own tree."""
    m = model
    d = mujoco.MjData(m)
    names = [f"leader_{j}" for j in JOINT_ORDER]
    ids = [m.joint(n).id for n in names]
    torso = m.body("leader_torso").id
    for _ in range(10):
        q = np.array([rng.uniform(*m.jnt_range[i]) for i in ids])
        d.qpos[[m.jnt_qposadr[i] for i in ids]] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        rotation = d.xmat[torso].reshape(3, 3)
        expected = rotation.T @ (d.subtree_com[torso] - d.xpos[torso])
        np.testing.assert_allclose(whole_body_com(q), expected, atol=1e-9)


def _fsr_cop(world: MujocoWorld, role: str) -> np.ndarray:
    body = world.bodies[role]
    reading = _sense(world, role)
    ankles = {side: world.data.xpos[body.feet[i]][:2] for i, side in enumerate(Side)}
    return centre_of_pressure({Side.LEFT: reading.fsr_left, Side.RIGHT: reading.fsr_right}, ankles)


def _arms_to(world: MujocoWorld, pose: tuple[float, ...]) -> None:
    """Both robots' arm servos to a pose (mirrored for the right arm)."""
    m, d = world.model, world.data
    for role in world.bodies:
        for side in Side:
            for joint, value in zip(ARM_JOINTS, mirrored(pose, side), strict=True):
                name = f"{role}_{'L' if side is Side.LEFT else 'R'}{joint}"
                d.ctrl[m.actuator(name).id] = value


def _hang(world: MujocoWorld, role: str, load_kg: float) -> None:
    """3 s of physics with load_kg hanging from the robot's hands (half at each hand site;
    < 0: pushing them up)."""
    m, d = world.model, world.data
    hands = [m.site(f"{role}_{side.value}_hand").id for side in Side]
    weight = np.array([0.0, 0.0, -load_kg * 9.81 / 2])
    for _ in range(300):
        d.qfrc_applied[:] = 0.0
        for site in hands:
            at, body = d.site_xpos[site], m.site_bodyid[site]
            mujoco.mj_applyFT(m, d, weight, np.zeros(3), at, body, d.qfrc_applied)
        for _ in range(10):
            mujoco.mj_step(m, d)


@pytest.mark.parametrize("load_kg", [0.25, -0.25])
def test_the_fsrs_see_the_true_centre_of_pressure_and_the_held_loads_shift(
    paper: Scenario, load_kg: float
) -> None:
    """Standing with the arms in the lifted carry pose, then with 0.25 kg hanging from the
    hands (a downward force at the hand sites) — or the hands pushed up as hard, as when they
    press the stretcher down on its stands (−0.25 kg): the FSR centre of pressure equals the
    one MuJoCo's contact forces give (0.2 mm), and the load moves it as load_zmp_shift
    predicts from the joint angles (1.5 mm: the body gives under the load on its servos,
    which the prediction leaves out; in the carry pose, hands above the shoulders, the push
    moved the CoP 1.2 mm further than predicted), forwards for a load and back for a push.
    Read as-is, the quarter loads would see only ≈ 0.64 of the shift."""
    world = MujocoWorld(paper, grasp=False)
    d = world.data
    _arms_to(world, lifted(grasp_pose(paper.task.lift_height_m), paper.task.lift_height_m))
    for _ in range(150):
        _tick(world)
    before = _fsr_cop(world, "leader")
    assert np.allclose(before, world.true_cop("leader"), atol=2e-4)
    _hang(world, "leader", load_kg)
    pose = BodyPose()
    pose.set(d.qpos[world.bodies["leader"].qpos])  # as sensed now
    predicted = load_zmp_shift(pose, load_kg, pose.com())
    after = _fsr_cop(world, "leader")
    assert np.allclose(after, world.true_cop("leader"), atol=2e-4)
    assert predicted[0] * np.sign(load_kg) > 0.005  # the hands are well ahead of the CoM
    assert np.allclose(after - before, predicted, atol=1.5e-3)


def test_the_soles_on_the_floor_are_the_bottom_corners_of_the_soles_touching(
    paper: Scenario,
) -> None:
    """Standing, a tick's soles on the floor are both soles' four bottom corners, each the
    sole box's centre plus its rotation times (±hx, ±hy, −hz) (1e-12 m); the same tick with
    the left sole's contacts alone gives its four; with no contact, none; tick by tick."""
    import dataclasses

    world = MujocoWorld(paper, grasp=False)
    frame = world.contacts.read(world.data)
    m, d = world.model, world.data
    left, right = world.bodies["leader"].soles

    def corners(geom: int) -> np.ndarray:
        hx, hy, hz = m.geom_size[geom]
        local = np.array([(sx * hx, sy * hy, -hz) for sx in (1, -1) for sy in (1, -1)])
        return (d.geom_xpos[geom] + local @ d.geom_xmat[geom].reshape(3, 3).T)[:, :2]

    touches = (frame.geoms == left).any(axis=1)
    left_only = dataclasses.replace(frame, geoms=frame.geoms[touches])
    none = dataclasses.replace(frame, geoms=frame.geoms[:0])
    both, alone, empty = world.contacts.soles_on_floor([frame, left_only, none], "leader")
    np.testing.assert_allclose(both, np.vstack([corners(left), corners(right)]), atol=1e-12)
    np.testing.assert_allclose(alone, corners(left), atol=1e-12)
    assert empty.shape == (0, 2)
    assert world.contacts.soles_on_floor([], "leader") == []


def test_an_unmodelled_offset_moves_the_standing_bodys_zmp(paper: Scenario) -> None:
    """`[world.leader] zmp_offset_m = [0.01, -0.004]`: standing, the leader's true centre of
    pressure sits that far (its own frame) from where it sits without (1 mm: the servos give
    a little under the moved weight); the follower's does not move (0.2 mm)."""
    body = msgspec.structs.replace(paper.leader_body, zmp_offset_m=(0.01, -0.004))
    offset = paper.with_settings(world=msgspec.structs.replace(paper.world, leader=body))
    worlds = [MujocoWorld(scenario, grasp=False) for scenario in (paper, offset)]
    cops = []
    for world in worlds:
        for _ in range(150):
            _tick(world)
        cops.append({r: world.true_cop(r) for r in world.bodies})
    np.testing.assert_allclose(cops[1]["leader"] - cops[0]["leader"], [0.01, -0.004], atol=1e-3)
    np.testing.assert_allclose(cops[1]["follower"], cops[0]["follower"], atol=2e-4)


def test_a_sloped_floor_tilts_the_imu_and_moves_the_standing_zmp_downhill(
    paper: Scenario,
) -> None:
    """paper.toml's floor (1.5° up along +x, 0.5° up along +y) against a flat one, standing:
    each torso's IMU reads the floor's tilt more than on the flat (the leader roll +0.5°, pitch
    −1.5°; the follower, facing it, the opposite; 0.1°: the servos give under the tilted
    weight), and each true centre of pressure sits
    h·tan α downhill of its flat-floor place, h the CoM's height over the floor (the
    tilted-gravity line through the CoM meets the floor there; 1 mm: the servos give a little).
    The torso stands square on the floor (< 0.03 rad from its normal)."""
    assert paper.world.floor_slope_deg == (1.5, 0.5)
    flat = paper.with_settings(
        world=msgspec.structs.replace(paper.world, floor_slope_deg=(0.0, 0.0))
    )
    worlds = [MujocoWorld(s, grasp=False) for s in (flat, paper)]
    for world in worlds:
        for _ in range(150):
            _tick(world)
    flat_world, sloped = worlds
    slope = np.deg2rad(paper.world.floor_slope_deg)
    for role, sign in (("leader", 1.0), ("follower", -1.0)):
        body = sloped.bodies[role]
        read = [_sense(w, role).torso_angle for w in worlds]
        tilt_deg = np.degrees(np.subtract(read[1], read[0]))
        assert tilt_deg == pytest.approx(sign * np.array([0.5, -1.5]), abs=0.1)
        assert tilt_from_vertical(_torso_z(sloped, role), np.array([0.0, 0.0, 1.0])) < 0.03
        height = sloped.data.subtree_com[body.torso][2]
        moved = sloped.true_cop(role) - flat_world.true_cop(role)
        np.testing.assert_allclose(moved, -height * np.tan(slope), atol=1e-3)  # world frame


def test_the_arms_servos_read_the_load_the_hands_hold(paper: Scenario) -> None:
    """Arms in the carry pose, a downward force at each hand site (0.25 and 0.5 kg in all, as
    in the test above): hand_load_kg from the joint angles and the servos' targets reads
    them within 10 g, and 0 within 5 g with nothing held (MuJoCo's statics: the servos'
    torque holds the arms' links and the load)."""
    world = MujocoWorld(paper, grasp=False)
    d = world.data
    _arms_to(world, lifted(grasp_pose(paper.task.lift_height_m), paper.task.lift_height_m))
    for _ in range(150):
        _tick(world)
    body = world.bodies["leader"]

    def read() -> float:
        q = d.qpos[body.qpos]
        return hand_load_kg(q, d.ctrl[body.actuators], np.zeros(len(q)))

    assert abs(read()) < 0.005
    for load_kg in (0.25, 0.5):
        _hang(world, "leader", load_kg)
        assert read() == pytest.approx(load_kg, abs=0.01)


def test_fsr_readings_spread_a_soles_load_at_its_true_centre_of_pressure() -> None:
    """Quarter loads at the sole's corners → four FSR readings with the same total and the
    same centre of pressure (inside the FSR polygon), none negative."""
    rng = np.random.default_rng(3)
    for side in Side:
        corners = sole_corners(side)
        sites = fsr_sites_world(side, np.zeros(2))
        for _ in range(20):
            loads = rng.uniform(5.0, 15.0, 4)
            readings = np.array(fsr_readings(side, loads))
            assert readings.sum() == pytest.approx(loads.sum(), rel=1e-6)
            assert (readings >= 0).all()
            true_cop = loads @ corners / loads.sum()
            if sites[:, 0].min() < true_cop[0] < sites[:, 0].max():
                assert readings @ sites / readings.sum() == pytest.approx(true_cop, abs=1e-6)
        assert fsr_readings(side, np.zeros(4)) == (0.0, 0.0, 0.0, 0.0)


def test_the_grips_close_with_no_force_and_the_stretcher_is_measured(paper: Scenario) -> None:
    """At the grasp's tick the handles' mounts are rested at the hands (the arms reaching,
    the body as the servos hold it): the hands' force on the stretcher is its weight share at
    most (0.5 kg / 4 per hand, 5 %: it still rests on its stands) and the internal force
    ≈ 0; the world's metrics carry the stretcher's tilt, forces and lift."""
    world = MujocoWorld(paper)
    _arms_to(
        world, grasp_pose(paper.task.lift_height_m)
    )  # as the grasp leaves them: at the handles
    assert world.destination_xy is not None
    track = world.physics_track()
    while world.tick < world.grasp_tick + 20:
        world.advance()
        track.on_tick(world.snapshot(world.tick), {})
    share = 0.5 * 9.81 / 4
    forces = world.hands.forces()
    assert np.linalg.norm(forces, axis=1).max() <= share * 1.05
    assert abs(world.hands.internal_force_n(forces)) < 0.05
    stretcher = track.finish({"leader": {}, "follower": {}})["stretcher"]
    assert stretcher["held_ticks"] == 21  # the grasp tick and 20 more
    floor_deg = np.degrees(tilt_from_vertical(np.array([0.0, 0.0, 1.0]), world.up))
    assert stretcher["tilt_max_deg"] < floor_deg + 1.0  # on its stands, parallel to the floor
    assert set(stretcher) >= {"internal_force_max_n", "hand_force_max_n", "lift_max_m"}


@pytest.mark.parametrize("side", list(Side))
def test_fsr_shares_put_the_load_centre_at_the_point_inside(side: Side) -> None:
    """The shares are the point's bilinear coordinates: the FSR-weighted centre equals the
    point to 1e-12 m for points inside the FSRs' quadrilateral, the shares are in [0, 1] and
    sum to 1; a point beyond the front edge has none (fsr_readings reads it by least
    squares: at most 1 mm inside that edge, never beyond it)."""
    fsr = np.array(nao.fsr_positions(side))
    rng = np.random.default_rng(7)
    for _ in range(200):
        w = rng.dirichlet(np.ones(4))
        point = w @ fsr  # a convex combination: inside the quadrilateral
        shares = np.array(fsr_shares(side, float(point[0]), float(point[1])))
        assert shares.min() >= 0.0 and abs(shares.sum() - 1.0) < 1e-12
        np.testing.assert_allclose(shares @ fsr, point, atol=1e-12)
    front = float(fsr[:, 0].max())
    assert fsr_shares(side, front + 0.05, float(fsr[:, 1].mean())) is None
    corners = sole_corners(side)
    front_corners = corners[:, 0] > 0
    loads = np.where(front_corners, 10.0, 0.0)  # all the load on the sole's toe
    readings = np.array(fsr_readings(side, loads))
    x = float(readings @ fsr[:, 0] / readings.sum())
    assert front - 0.001 <= x <= front + 1e-9


def test_the_imu_reads_roll_and_pitch_of_the_floor_times_its_orientation() -> None:
    """imu_roll_pitch (third row of floor · R(q), on floats) equals body.roll_pitch of the
    full product with MuJoCo's quaternion-to-matrix, to 1e-12 rad, random orientations and
    floors."""
    from common.robot.body import roll_pitch
    from simhost.floor import floor_rotation
    from simhost.physics.sensing import imu_roll_pitch

    rng = np.random.default_rng(3)
    for _ in range(300):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        floor = floor_rotation(rng.uniform(-10.0, 10.0, 2))
        matrix = np.empty(9)
        mujoco.mju_quat2Mat(matrix, q)
        expected = roll_pitch(floor @ matrix.reshape(3, 3))
        np.testing.assert_allclose(imu_roll_pitch(q, floor), expected, atol=1e-12)
