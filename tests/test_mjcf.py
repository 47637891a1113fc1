"""The MuJoCo world generated from NAO's facts: structure, masses, limits, and standing."""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from common.robot import nao  # noqa: E402
from common.robot.body import centre_of_pressure, fsr_sites_world, whole_body_com  # noqa: E402
from common.robot.nao import FSR_ORDER, JOINT_ORDER, Side, joint_limit  # noqa: E402
from common.scenario import Scenario  # noqa: E402
from common.transport.config import SessionConfig  # noqa: E402
from simhost.mjcf import RobotPlacement, WorldSpec, world_xml  # noqa: E402
from simhost.mujoco_world import MujocoWorld  # noqa: E402

ROBOTS = (RobotPlacement("leader", 0.0, 0.0, 0.0), RobotPlacement("follower", 1.0, 0.0, math.pi))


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
            assert m.actuator(f"{robot}_{name}").id >= 0
        for side in Side:
            for corner in FSR_ORDER:
                assert m.sensor(f"{robot}_fsr_{side.value}_{corner}").type[0] == (
                    mujoco.mjtSensor.mjSENS_TOUCH
                )
        for kind in ("gyro", "accelerometer", "orientation"):
            assert m.sensor(f"{robot}_{kind}").id >= 0
    assert m.body_subtreemass[m.body("stretcher").id] == pytest.approx(0.5)
    assert m.opt.timestep == 0.001


def test_both_robots_stand_on_their_soles(paper: Scenario) -> None:
    """From the standing IK pose, after 2 s of physics with the servos holding it: torso
    height within 5 mm of its start, tilt < 0.03 rad, the FSRs carry the weight (±3 %), and
    the centre of pressure they measure lies inside the FSR polygon."""
    world = MujocoWorld(paper, "mjcf-test", SessionConfig())
    start = {r: world.data.xpos[robot.torso][2] for r, robot in world.robots.items()}
    for _ in range(200):
        world.advance()
    for role, robot in world.robots.items():
        assert abs(world.data.xpos[robot.torso][2] - start[role]) < 0.005
        assert robot.tilt_rad() < 0.03
        reading = world.sensors(robot, 0)
        total = sum(reading.fsr_left) + sum(reading.fsr_right)
        weight = world.model.body_subtreemass[robot.torso] * 9.81
        assert total == pytest.approx(weight, rel=0.03)
        assert robot.fell_at_tick is None
    leader = world.robots["leader"]
    ankles = {
        side: world.data.xpos[world.model.body(f"leader_{side.value}_foot").id][:2] for side in Side
    }
    reading = world.sensors(leader, 0)
    cop = centre_of_pressure({Side.LEFT: reading.fsr_left, Side.RIGHT: reading.fsr_right}, ankles)
    sites = np.vstack([fsr_sites_world(side, ankles[side]) for side in Side])
    assert sites[:, 0].min() < cop[0] < sites[:, 0].max()
    assert sites[:, 1].min() < cop[1] < sites[:, 1].max()


def test_targets_beyond_the_limits_are_clamped_and_counted(paper: Scenario) -> None:
    world = MujocoWorld(paper, "mjcf-test", SessionConfig())
    robot = world.robots["leader"]
    targets = list(world.data.ctrl[robot.actuators])
    targets[3] = 5.0  # LKneePitch far past 2.1126 rad
    robot.apply(targets)
    assert robot.clamped == 1
    assert world.data.ctrl[robot.actuators[3]] == pytest.approx(robot.high[3])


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
